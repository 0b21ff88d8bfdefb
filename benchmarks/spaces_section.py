"""Writes BENCHMARKS.md's "Which design space holds" section and docs/benchmarks/spaces.md from the rows.

The rows are `benchmarks/robust.py`'s cache of the issue-37 comparison (`--out runs/bench-spaces`),
committed as benchmarks/results/bench-spaces-rows.json after each piece. This script walks
nothing: it turns those rows into the summary (one line per config and budget, median [min - max]
over its seeds) in BENCHMARKS.md and the per-seed table in docs/benchmarks/spaces.md, so the two
pages say what the rows say and are remade in one command after each piece:

    .venv/bin/python benchmarks/spaces_section.py
"""

from __future__ import annotations

import json
import math
import statistics
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
ROWS = ROOT / "benchmarks" / "results" / "bench-spaces-rows.json"
BENCHMARKS = ROOT / "BENCHMARKS.md"
PER_SEED = ROOT / "docs" / "benchmarks" / "spaces.md"
#: The front of every run: share held against median perturbed Z_f, with the targets (spaces.md shows it).
FRONT = ROOT / "docs" / "benchmarks" / "spaces-front.png"
#: Issue 37's hand-set walk (three of placo's parameters changed by hand): its figures as the issue gives them,
#: measured on verify seed 7331 (the rows use 12345), so a reference point, not a row.
HAND_SET_HELD, HAND_SET_FORWARD_MM = 0.94, 172.8
#: benchmarks/holdout_rule.py's results: how the result is chosen among a run's top 5 candidates.
HOLDOUT_RULES = ROOT / "benchmarks" / "results" / "holdout-rule.json"
#: The same at 9600 walks, with the `met` rule's candidates (their search and hold-out shares).
HOLDOUT_RULES_LONG = ROOT / "benchmarks" / "results" / "holdout-rule-b9600.json"
#: `zmp` re-run on the host of the scoring configs' runs (robust.py --out runs/bench-spaces-night), beside them.
RERUN_ROWS = ROOT / "benchmarks" / "results" / "bench-spaces-rerun-rows.json"
#: benchmarks/without_factor.py's results: the rows' results on verify's draws with one factor taken away.
WITHOUT_FACTOR = ROOT / "benchmarks" / "results" / "without-factor.json"
HEADING = "## Which design space holds: Eq. 1's coefficients or the ZMP walk engine's parameters?"
#: Issue 37's targets for the default (median of seeds 0-4 at the demo's budget, 50 new draws).
TARGET_HELD, TARGET_SURVIVAL, TARGET_FORWARD_MM = 0.95, 0.98, 200.0
#: ... and the largest lateral push its results survive, N*s (the median of the seeds).
TARGET_PUSH_NS = 0.6
DEFAULT_BUDGET = 600
#: The default's config (benchmarks/robust.py), and the one it replaced on 2026-12-25 (a stopped candidate's
#: walks not run counted as its nominal walk), whose seeds most of the other rows were measured beside.
DEFAULT_CONFIG, BEFORE_CONFIG = "zmp-share", "zmp"
#: The budget curve: the held share still improves while its median gains at least 5 points from one budget to
#: the next, and the median perturbed Z_f still grows while it gains at least 10 mm.
HELD_GAIN, FORWARD_GAIN_MM = 0.05, 10.0
#: Where long_run_choice_bullet splits the far walkers from the rest (search median Z_f, mm).
LONG_WALK_MM = 300.0
#: Each config in the order of the tables, with what it is (benchmarks/robust.py's CONFIGS).
LABELS = {
    "zmp-default": "placo's default walk, not searched",
    "zmp-share": "the walk engine, searched (the default)",
    "zmp": "the same, a stopped candidate's walks not run counted as its nominal one (the default until 2026-12-25)",
    "zmp-gyro-share": "the default with the gyro's four gains",
    "zmp-gyro": "the walk engine with the gyro's four gains",
    "zmp-step": "the walk engine with step timing",
    "zmp-gyro-step": "the walk engine with the gyro and step timing",
    "zmp-heading": "the walk engine with the gyro and heading hold",
    "zmp-chance95": "the walk engine, chance constraint 0.95",
    "zmp-k64": "the walk engine, a new best walked 64 times (racing stages 1, 4, 16, 64)",
    "zmp-k64-share": "the walk engine, a new best walked 64 times, its walks not run failing in their share",
    "zmp-flat-share": "the default on the flat sole",
    "zmp-flat": "the walk engine on the flat sole",
    "zmp-trim05": "the walk engine, trims within +-0.5 deg (searched and judged so)",
    "zmp-gyro-trim05": "the walk engine with the gyro, trims within +-0.5 deg (searched and judged so)",
    "walking": "Eq. 1's 16 coefficients, searched (the default before)",
    "walking-share": "the same, a stopped candidate's walks not run failing in their share (the default's rule)",
    "gyro": "Eq. 1 with the gyro's four gains",
}
ENGINE_NAMES = ("step", "cycle", "CoM height", "foot lift", "ZMP margin", "double support", "trunk pitch")
ENGINE_FORMATS = ("{:.1f} mm", "{:.2f} s", "{:.1f} mm", "{:.1f} mm", "{:.1f} mm", "{:.2f}", "{:.1f} deg")


def load_rows(path: Path = ROWS) -> list[dict]:
    """Every row, with its budget (from its key, `CONFIG-bBUDGET-sSEED-dDRAWS`)."""
    rows = []
    for key, row in json.loads(path.read_text()).items():
        budget = int(key.rsplit("-b", 1)[1].split("-")[0])
        rows.append({**row, "budget": budget})
    return sorted(rows, key=lambda r: (list(LABELS).index(r["config"]), r["budget"], r["seed"]))


def spread(values, scale: float = 1.0, fmt: str = ".1f") -> str:
    v = [scale * x for x in values]
    if len(v) == 1:
        return f"{v[0]:{fmt}}"
    return f"{statistics.median(v):{fmt}} [{min(v):{fmt}} - {max(v):{fmt}}]"


def held_at(rows: list[dict], held: str = "held at") -> str:
    """Rows' verified held share and median perturbed Z_f, "70 [62 - 88] % held at 194.5 [143.5 - 207.6] mm"."""
    return (f"{spread([r['verified_feasible_rate'] for r in rows], 100, '.0f')} % {held} "
            f"{spread([r['verified_forward_median_mm'] for r in rows])} mm")


def own_share(row: dict) -> float | None:
    """The search's own time (sao's process and the walk engine's planning) over the walks' own, from the CPU
    seconds benchmarks/_runs.py records (None for a row made before it did)."""
    if "search_own_cpu_s" not in row:
        return None
    plan = row.get("search_plan_s") or 0.0
    return (row["search_own_cpu_s"] + plan) / max(row["search_walker_cpu_s"] - plan, 1e-9)


def breaks_most(row: dict) -> str:
    b = row["verified_breaks"]
    name = max(b["failed"], key=lambda c: b["failed"][c])
    return f"{name} {b['failed'][name]} (alone {b['only_cause'][name]})"


def groups(rows: list[dict]) -> list[tuple[str, int, list[dict]]]:
    out: dict[tuple[str, int], list[dict]] = {}
    for r in rows:
        out.setdefault((r["config"], r["budget"]), []).append(r)
    return [(c, b, rs) for (c, b), rs in out.items()]


def summary_table(rows: list[dict]) -> list[str]:
    lines = ["| config | walks | seeds | nominal Z_f, mm | held, walking required, % | surviving (Eq. 11-14), % | "
             "median perturbed Z_f, mm | search met its chance constraint | other contact model | push, N*s | "
             "cost of transport |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for config, budget, rs in groups(rows):
        searched = config != "zmp-default"
        seeds = ", ".join(str(r["seed"]) for r in rs) if searched else "-"
        push = sorted(r["push_ns"] for r in rs)
        lines.append(f"| `{config}`: {LABELS[config]} | {budget if searched else 0} | {seeds} | "
                     f"{spread([r['forward_mm'] for r in rs])} | {spread([r['verified_feasible_rate'] for r in rs], 100, '.0f')} | "
                     f"{spread([r['verified_survival_rate'] for r in rs], 100, '.0f')} | "
                     f"{spread([r['verified_forward_median_mm'] for r in rs])} | "
                     + (f"{sum(bool(r['search_feasible']) for r in rs)} of {len(rs)} | " if searched else "- | ") +
                     f"holds in {sum(r['contact_model_feasible'] for r in rs)} of {len(rs)} | "
                     f"{push[0]:.1f}" + (f"-{push[-1]:.1f}" if push[-1] != push[0] else "") + " | "
                     f"{spread([r['cost_of_transport'] for r in rs])} |")
    return lines


def per_seed_table(rows: list[dict]) -> list[str]:
    lines = ["| config | walks | seed | nominal Z_f, mm | steps | slip, mm | held, walking required | surviving | "
             "median perturbed Z_f, mm | breaks most (of 50) | weakest factor | other contact model | push, N*s | "
             "cost of transport | search, s | search's own CPU, % of the walks' |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        searched = r["config"] != "zmp-default"
        lines.append(f"| `{r['config']}` | {r['budget'] if searched else 0} | {r['seed'] if searched else '-'} | "
                     f"{r['forward_mm']:.1f} | {r['steps']} | {r['slip_mm']:.1f} | {100 * r['verified_feasible_rate']:.0f} % | "
                     f"{100 * r['verified_survival_rate']:.0f} % | {r['verified_forward_median_mm']:.1f} | {breaks_most(r)} | "
                     f"{r['weakest_factor']} | {'holds' if r['contact_model_feasible'] else 'fails'} | "
                     f"{r['push_ns']:.1f} | {r['cost_of_transport']:.1f} | {r.get('search_s', 0.0):.0f}"
                     + (f" (after {r['search_resumed_evaluations']})" if r.get("search_resumed_evaluations") else "") + " | "
                     + (f"{100 * own_share(r):.1f} % |" if own_share(r) is not None else "- |"))
    return lines


def most_broken(rows: list[dict]) -> list[tuple[str, int]]:
    """(constraint, in how many rows it fails most draws), most rows first."""
    names = [max(r["verified_breaks"]["failed"], key=r["verified_breaks"]["failed"].get) for r in rows]
    return sorted(((n, names.count(n)) for n in set(names)), key=lambda t: (-t[1], t[0]))


def long_run_choice_bullet(path: Path = HOLDOUT_RULES_LONG) -> list[str]:
    """Why a long run's result holds less: the search's own shares of the candidates it ranks best against their
    hold-out shares, and what choosing among every candidate that met the chance constraint gives (holdout_rule.py)."""
    if not path.exists():
        return []
    rules = {r["rule"]: r for r in json.loads(path.read_text())["rules"]}
    met, today = rules.get("met"), rules.get("score")
    if not met or not today:
        return []
    runs = met["candidates"]
    gap = [100 * (c["search_share"] - c["holdout_share"]) for run in runs for c in run]
    top_batches = [len({c["batch"] for c in run[:5]}) for run in runs]
    far = [c for run in runs for c in run if c["search_median_mm"] > LONG_WALK_MM]
    near = [c for run in runs for c in run if c["search_median_mm"] <= LONG_WALK_MM]
    seeds = ", ".join(map(str, met["seeds"]))
    top_met = sum(c["holdout_feasible"] for run in runs for c in run[:5])
    lucky = statistics.median(gap) >= 100 * HELD_GAIN
    return [f"- How a {met['budget']}-walk run chooses (seed{'s' * (len(met['seeds']) > 1)} {seeds}): the search ranks "
            f"best the candidates whose 16 walks were {'luckiest' if lucky else 'best, and its estimates hold up'}. "
            f"The {len(gap)} that met the chance constraint there held "
            f"on {spread(gap, fmt='.0f')} points less of 16 hold-out walks (those past {LONG_WALK_MM:.0f} mm on "
            f"{spread([100 * c['holdout_share'] for c in far], fmt='.0f')} %, the others on "
            f"{spread([100 * c['holdout_share'] for c in near], fmt='.0f')} %); {top_met or 'none'} of the top 5 (of "
            f"{', '.join(map(str, top_batches))} batches, sharing their draws) met it. Chosen among all {len(gap)} "
            f"(`met`), the result holds on {spread(met['feasible_rate'], 100, '.0f')} % at "
            f"{spread(met['forward_median_mm'])} mm, not {spread(today['feasible_rate'], 100, '.0f')} % at "
            f"{spread(today['forward_median_mm'])} mm (holdout_rule.py --budget 9600 --rules score met)."]


def median_of(rows: list[dict], config: str, key: str, budget: int = DEFAULT_BUDGET) -> tuple[float, int]:
    v = [r[key] for r in rows if r["config"] == config and r["budget"] == budget]
    return (statistics.median(v) if v else float("nan")), len(v)


def holdout_results() -> tuple[list[dict], list[dict]]:
    """benchmarks/holdout_rule.py's rules (each with its picks judged on the new draws) and its candidates judged
    there with their hold-out shares; an older file is the rules alone."""
    data = json.loads(HOLDOUT_RULES.read_text()) if HOLDOUT_RULES.exists() else []
    return (data["rules"], data.get("estimates", [])) if isinstance(data, dict) else (data, [])


def holdout_rule_lines(results: list[dict]) -> list[str]:
    """The table of benchmarks/holdout_rule.py: each final-choice rule's picks, judged on the 50 new draws."""
    lines = ["| config | walks | rule | seeds | held, walking required, % (each seed) | median perturbed Z_f, mm | "
             "picks today's result |", "| --- | --- | --- | --- | --- | --- | --- |"]
    for r in results:
        held = [100 * v for v in r["feasible_rate"]]
        lines.append(f"| `{r['config']}` | {r['budget']} | {r['rule']} | {', '.join(map(str, r['seeds']))} | "
                     f"{spread(held, fmt='.0f')} ({' '.join(f'{h:.0f}' for h in held)}) | "
                     f"{spread(r['forward_median_mm'])} | {r['same_as_today']} of {len(r['seeds'])} |")
    return lines


def budget_curve_bullet(rows: list[dict], config: str, curve_seeds=(0, 1, 2),
                        budgets_asked=(150, 600, 2400, 9600)) -> list[str]:
    """Issue 37's budget curve: the config's held share and perturbed Z_f by budget, on the curve's seeds every
    finished budget has; a budget that has some of them so far, beside the largest finished one on the same seeds;
    and which of the curve's seeds and budgets are still to run."""
    runs = [r for r in rows if r["config"] == config and r["seed"] in curve_seeds]
    seeds_at = {b: {r["seed"] for r in runs if r["budget"] == b} for b in sorted({r["budget"] for r in runs})}
    full = [b for b, have in seeds_at.items() if have == set(curve_seeds)]
    if len(full) < 2:
        return []

    def at(budget, seeds):
        return [r for r in runs if r["budget"] == budget and r["seed"] in seeds]

    def point(budget, seeds, named=True):
        return (f"{budget} walks " if named else "") + held_at(at(budget, seeds))

    held = {b: statistics.median(r["verified_feasible_rate"] for r in at(b, curve_seeds)) for b in full}
    far = {b: statistics.median(r["verified_forward_median_mm"] for r in at(b, curve_seeds)) for b in full}
    # Where the curve stops improving: the first budget past which the median held share gains less than
    # HELD_GAIN (a share of 50 draws moves in steps of 2 points, and seeds spread by 10-30).
    flat = next((a for a, b in zip(full, full[1:]) if held[b] - held[a] < HELD_GAIN), None)
    # A larger budget is asked for only while the last step still improved the held share (issue 37: 9600 walks
    # if 2400 still improves).
    needed = [b for b in budgets_asked if b <= full[-1] or held[full[-1]] - held[full[-2]] >= HELD_GAIN]
    partial = [b for b in seeds_at if b > full[-1]]
    if flat is not None:
        later = any(b > full[-1] for b in needed)  # larger budgets still to run: the verdict is provisional
        verdict = (f" {'So far the held share gains little past' if later else 'The held share stops improving at'} "
                   f"{flat} walks ({100 * held[flat]:.0f} %, then "
                   + ", ".join(f"{100 * held[b]:.0f} % at {b}" for b in full if b > flat) + "), while the median "
                   "perturbed Z_f " + ("is still larger later" if far[full[-1]] - far[flat] >= FORWARD_GAIN_MM else
                                       "does not grow") + f" ({far[flat]:.1f} mm at {flat}, {far[full[-1]]:.1f} mm at "
                   f"{full[-1]}).")
    elif full[-1] >= max(budgets_asked):
        verdict = f" The held share still improves up to {full[-1]} walks, the largest budget measured."
    elif not partial:
        verdict = (f" The held share still improves up to {full[-1]} walks, so {4 * full[-1]} walks is next (about "
                   f"{4 * min(r['search_s'] for r in at(full[-1], curve_seeds)) / 3600:.1f} h a seed on the host of "
                   f"the {full[-1]}-walk runs).")
    else:
        verdict = f" The held share still improves up to {full[-1]} walks."
    for b in partial:
        seeds = sorted(seeds_at[b])
        label = f"seed{'s' * (len(seeds) > 1)} {', '.join(map(str, seeds))}"
        hours = ", ".join(f"{r['search_s'] / 3600:.1f}" for r in at(b, seeds))
        verdict += (f" So far at {b} walks, {label}: {point(b, seeds, named=False)}, against "
                    f"{point(full[-1], seeds, named=False)} at {full[-1]} walks (the search took {hours} h).")
    missing = [f"{b} walks seed{'s' * (len(left) > 1)} {', '.join(map(str, left))}" for b in needed
               if (left := sorted(set(curve_seeds) - seeds_at.get(b, set())))]
    if not partial and any(b not in needed for b in budgets_asked):
        verdict += (f" {', '.join(str(b) for b in budgets_asked if b not in needed)} walks not run: "
                    f"{full[-1]} did not improve on {full[-2]}.")
    which = ", the default" if config == DEFAULT_CONFIG else ", the default before" if config == BEFORE_CONFIG else ""
    return [f"- The budget curve (`{config}`{which}, seeds {', '.join(map(str, curve_seeds))}): "
            + "; ".join(point(b, curve_seeds) for b in full) + "." + verdict
            + (f" Still to run: {'; '.join(missing)}." if missing else "")]


#: The configs that change how racing's stopped candidates are scored or how far racing goes, against `zmp` (the
#: rule before): scoring_bullet, and the summary table only for the default among them.
SCORING_CONFIGS = ("zmp-share", "zmp-k64-share", "zmp-k64")


def scoring_bullet(rows: list[dict]) -> list[str]:
    """How a candidate stopped by racing is scored, and a fourth stage: each config against `zmp` (the rule before)
    on the seeds it has, at the default's budget (benchmarks/robust.py's `zmp-share`, `zmp-k64-share`, `zmp-k64`)."""
    base = {r["seed"]: r for r in rows if r["config"] == BEFORE_CONFIG and r["budget"] == DEFAULT_BUDGET}
    parts = []
    for config in SCORING_CONFIGS:
        runs = [r for r in rows if r["config"] == config and r["budget"] == DEFAULT_BUDGET and r["seed"] in base]
        if not runs:
            continue
        seeds = [r["seed"] for r in runs]
        ref = [base[s] for s in seeds]
        both = sum(r["verified_feasible_rate"] >= b["verified_feasible_rate"] and
                   r["verified_forward_median_mm"] >= b["verified_forward_median_mm"] for r, b in zip(runs, ref))
        parts.append(f"`{config}` (seed{'s' * (len(seeds) > 1)} {', '.join(map(str, seeds))}) {held_at(runs)} "
                     f"against `zmp`'s {held_at(ref, 'at')}, at least as good on both in {both} of {len(runs)}")
    if not parts:
        return []
    rerun = [r for r in load_rows(RERUN_ROWS) if r["budget"] == DEFAULT_BUDGET] if RERUN_ROWS.exists() else []
    same = sum(r["x"] == base[r["seed"]]["x"] for r in rerun)
    if rerun:
        seeds = [r["seed"] for r in rerun]
        parts.append(f"`zmp` re-run on their host (seed{'s' * (len(seeds) > 1)} {', '.join(map(str, seeds))}) "
                     f"{held_at(rerun, 'at')}, the slower hosts' result bit for bit in {same} of {len(rerun)}")
    return ["- How a candidate stopped by racing is scored (until 2026-12-25, `zmp`: its walks not run counted as its "
            "nominal walk, so one stopped after 4 walks with up to 3 failures, or with K = 64 after 16 with up to 12, "
            "carried no chance penalty; `share`, the default since: they fail in the share its walks run failed), at "
            f"{DEFAULT_BUDGET} walks: " + "; ".join(parts)
            + ". The `zmp` rows are from the slower hosts, these from the 0.9-1.1 s one (another draw of sao's "
              "BLAS kernels)" + (", but the re-run says the host did not move them" if rerun and same == len(rerun)
                                 else "" if rerun else ", so a new default waits for `zmp` re-run beside them") + "."]


def own_time_bullet(rows: list[dict]) -> list[str]:
    """Issue 37's target for the search's own time (at most 20 % of the walks'), from the rows that record CPU,
    by budget (a refit's cost grows with the rows, so the share grows with the budget)."""
    timed = [(r, own_share(r)) for r in rows if own_share(r) is not None]
    if not timed:
        return []

    def spread_text(shares):
        return f"{shares[0]:.1f} %" if len(shares) == 1 else f"{min(shares):.1f}-{max(shares):.1f} %"

    parts = []
    for budget in sorted({r["budget"] for r, _ in timed}):
        shares = [100 * v for r, v in timed if r["budget"] == budget]
        parts.append(f"{spread_text(shares)} at {budget} walks ({len(shares)} run{'s' * (len(shares) > 1)})")
    return [f"- The search's own CPU (sao and the planning), as a share of the walks': " + "; ".join(parts)
            + " (the target: at most 20 % at the default's 600 walks; CPU, so the host's load does not count)."]


def holdout_rule_bullet(results: list[dict], estimates: list[dict]) -> list[str]:
    """How the result is chosen, and whether that limits it: how far the hold-out's share sits from the new draws'
    for the candidates walked on both (on the 16 walks a run chooses on), what the other rules among the top 5
    change, and the ceiling of any choice (benchmarks/holdout_rule.py)."""
    today = next((r for r in results if r["rule"] == "score"), None)
    if today is None:
        return []
    base = statistics.median(today["feasible_rate"])
    others = [(r["rule"], statistics.median(r["feasible_rate"]) - base) for r in results
              if r["rule"] not in ("score", "oracle")]
    oracle = next((r for r in results if r["rule"] == "oracle"), None)
    text = ("- At 600 walks the choice of the result is not what limits it. A run keeps the best of its top 5 on 16 "
            "hold-out walks, which flatter")
    if estimates:
        short = [100 * (e["holdout_share"] - e["verified_share"]) for e in estimates]
        text += (f": the {len(short)} top-5 candidates of {len({(e['config'], e['seed']) for e in estimates})} `zmp` runs, "
                 f"all walked on the new draws, had a 16-walk share {spread(short, fmt='+.0f')} points above their share "
                 "of the new draws")
    text += (". But " + ", ".join(f"`{rule}`" for rule, _ in others) + " move the median held share by "
             + ", ".join(f"{100 * d:+.0f}" for _, d in others) + " points")
    if oracle:
        text += (f", and the best of the 5 on the new draws themselves (`oracle`, which no run can do) holds on "
                 f"{spread(oracle['feasible_rate'], 100, '.0f')} %, short of {TARGET_HELD * 100:.0f} % too")
    return [text + " (benchmarks/holdout_rule.py)."]


def choice_pointer() -> list[str]:
    """BENCHMARKS.md's pointer to how a run's result is chosen (the findings themselves are on spaces.md)."""
    if not holdout_results()[0]:  # spaces.md has the section only with these rules (per_seed_page)
        return []
    return ["- How a run chooses its result, whether that limits it at 600 walks, and why a 9600-walk run holds less "
            "(its search ranks best the candidates whose 16 walks were luckiest): "
            "[spaces.md](docs/benchmarks/spaces.md#how-the-result-is-chosen)."]


#: benchmarks/without_factor.py's variants, as the pages name them.
VARIANT_NAMES = {"without-trim": "no trim error", "without-backlash": "no backlash",
                 "without-friction": "nominal friction", "without-design": "no command error",
                 "trim-x0.5": "trims within +-0.5 deg"}
#: The configs whose results were walked with a factor taken away, the default's first.
WITHOUT_FACTOR_CONFIGS = (DEFAULT_CONFIG, BEFORE_CONFIG, "zmp-gyro")


def without_factor_results(rows: list[dict], path: Path = WITHOUT_FACTOR) -> tuple[dict, dict]:
    """benchmarks/without_factor.py's results (row key -> variant -> figures) of the rows here, and those rows by key."""
    if not path.exists():
        return {}, {}
    results = json.loads(path.read_text())
    by_key = {f"{r['config']}-b{r['budget']}-s{r['seed']}-d50": r for r in rows}
    return {k: v for k, v in results.items() if k in by_key}, by_key


def without_factor_medians(results: dict, by_key: dict, config: str) -> tuple[int, dict]:
    """A config's seeds walked with a factor taken away (`without_factor_results`), and its median held share as
    drawn ("as drawn") and in each variant that every one of those seeds was walked in."""
    keys = [k for k in results if by_key[k]["config"] == config]
    if not keys:
        return 0, {}
    variants = [v for v in results[keys[0]] if all(v in results[k] for k in keys)]
    held = {"as drawn": statistics.median(by_key[k]["verified_feasible_rate"] for k in keys)}
    held.update({v: statistics.median(results[k][v]["feasible_rate"] for k in keys) for v in variants})
    return len(keys), held


def without_factor_bullet(rows: list[dict]) -> list[str]:
    """What limits the held share: each config's median held share on verify's draws as drawn and with one factor
    taken away (each seed: spaces.md), the default's first, and the factor whose absence gains it most."""
    results, by_key = without_factor_results(rows)
    measured = [(config, *without_factor_medians(results, by_key, config)) for config in WITHOUT_FACTOR_CONFIGS]
    measured = [(config, n, held) for config, n, held in measured if n]
    if not measured:
        return []
    config, _, held = measured[0]
    variants = [v for v in held if v.startswith("without-")]
    limit = max(variants, key=lambda v: held[v]) if variants else None
    names = lambda h: " / ".join(VARIANT_NAMES.get(v, v) for v in h)  # noqa: E731
    shares = lambda h: " / ".join(f"{100 * v:.0f}" for v in h.values())  # noqa: E731
    parts = [f"`{c}`'s {n} seeds ({names(h)}): {shares(h)} %" for c, n, h in measured]
    lead = (f"- What limits the held share most is {limit.removeprefix('without-')}: taken away alone, it raises "
            f"the median of `{config}` from {100 * held['as drawn']:.0f} to {100 * held[limit]:.0f} %, and no other "
            f"factor taken away alone raises it further. " if limit else "- ")
    return [lead + "The same results on the same 50 draws, with one factor put back to nominal, hold in the median "
            "of " + "; of ".join(parts) + " (benchmarks/without_factor.py; each seed: spaces.md). A 1 deg trim of one "
            "servo turns a walk by up to 6.6 deg (benchmarks/trim_sensitivity.py), which an open loop cannot sense "
            "([real-robot.md](docs/real-robot.md): which trims to set first)."]


def without_factor_table(rows: list[dict]) -> list[str]:
    """Each row's held share on verify's 50 draws as drawn and with each factor taken away (spaces.md), with the
    command of each config's rows."""
    results, by_key = without_factor_results(rows)
    if not results:
        return []
    variants = list(dict.fromkeys(v for figures in results.values() for v in figures))
    lines = ["## What limits the held share: one factor taken away", "",
             "Each result walked again on the same 50 draws with one factor of error put back to nominal, or the "
             "drawn trims halved, the rest as drawn (held with walking required; surviving in brackets; - not "
             "walked).", "",
             "| row | as drawn | " + " | ".join(VARIANT_NAMES.get(v, v) for v in variants) + " |",
             "| --- | --- | " + " | ".join("---" for _ in variants) + " |"]
    commands = {}
    for k, figures in sorted(results.items(), key=lambda kv: (list(LABELS).index(by_key[kv[0]]["config"]), kv[0])):
        r = by_key[k]
        cells = [f"{100 * r['verified_feasible_rate']:.0f} % ({100 * r['verified_survival_rate']:.0f} %)"]
        cells += [f"{100 * figures[v]['feasible_rate']:.0f} % ({100 * figures[v]['survival_rate']:.0f} %)"
                  if v in figures else "-" for v in variants]
        lines.append(f"| `{r['config']}` seed {r['seed']} | " + " | ".join(cells) + " |")
        walked = tuple(figures)
        commands.setdefault(walked, []).append(k)
    lines += ["", "```sh"]
    for walked, keys in commands.items():
        without = [v.removeprefix("without-") for v in walked if v.startswith("without-")]
        scales = [v.removeprefix("trim-x") for v in walked if v.startswith("trim-x")]
        lines.append(".venv/bin/python benchmarks/without_factor.py --rows " + " ".join(keys)
                     + " --without " + " ".join(without) + (" --trim-scales " + " ".join(scales) if scales else "")
                     + " --save benchmarks/results/without-factor.json")
    return lines + ["```", ""]


def held_text(rows: list[dict], config: str) -> tuple[str, int]:
    """A config's median held share and median perturbed Z_f at the demo's budget, "86 % at 238.7 mm" ("" for a
    config with no rows), and its number of seeds."""
    held, n = median_of(rows, config, "verified_feasible_rate")
    forward, _ = median_of(rows, config, "verified_forward_median_mm")
    return (f"{held * 100:.0f} % at {forward:.1f} mm" if n else ""), n


def seeds_text(n: int) -> str:
    return f"{n} seed{'s' * (n > 1)}"


def section(rows: list[dict]) -> list[str]:
    held, n = median_of(rows, DEFAULT_CONFIG, "verified_feasible_rate")
    survival, _ = median_of(rows, DEFAULT_CONFIG, "verified_survival_rate")
    forward, _ = median_of(rows, DEFAULT_CONFIG, "verified_forward_median_mm")
    before, n_before = held_text(rows, BEFORE_CONFIG)
    eq1, n_eq1 = held_text(rows, "walking")
    eq1_share, n_eq1_share = held_text(rows, "walking-share")
    eq1_gyro, n_eq1_gyro = held_text(rows, "gyro")
    eq1_text = (f"on Eq. 1's 16 coefficients ({seeds_text(n_eq1)}) {eq1}"
                + (f" (under today's rule, `walking-share`, {seeds_text(n_eq1_share)}: {eq1_share})" if n_eq1_share else "")
                + (f", with the gyro (`gyro`, {seeds_text(n_eq1_gyro)}) {eq1_gyro}" if n_eq1_gyro else ""))
    push, _ = median_of(rows, DEFAULT_CONFIG, "push_ns")
    stock, n_stock = median_of(rows, "zmp-default", "verified_feasible_rate")
    stock_forward, _ = median_of(rows, "zmp-default", "verified_forward_median_mm")
    targets = [
        (f"{TARGET_HELD * 100:.0f} % held", held >= TARGET_HELD, f"median {held * 100:.0f} %"),
        (f"{TARGET_SURVIVAL * 100:.0f} % surviving", survival >= TARGET_SURVIVAL, f"median {survival * 100:.0f} %"),
        (f"{TARGET_FORWARD_MM:.0f} mm median perturbed Z_f", forward >= TARGET_FORWARD_MM, f"median {forward:.1f} mm"),
        (f"a {TARGET_PUSH_NS:.1f} N*s push", push >= TARGET_PUSH_NS, f"median {push:.1f} N*s"),
        (f"both axes past the hand-set walk's {HAND_SET_HELD * 100:.0f} % at {HAND_SET_FORWARD_MM:.1f} mm",
         held > HAND_SET_HELD and forward > HAND_SET_FORWARD_MM, f"{held * 100:.0f} % at {forward:.1f} mm")]
    if n_stock:
        targets.append((f"both axes past placo's default walk's {stock * 100:.0f} % at {stock_forward:.1f} mm",
                        held > stock and forward > stock_forward, f"{held * 100:.0f} % at {forward:.1f} mm"))
    unmet = [f"{what} ({got})" for what, ok, got in targets if not ok]
    met = [f"{what} ({got})" for what, ok, got in targets if ok]
    engine = [r for r in rows if r["config"] == DEFAULT_CONFIG and r["budget"] == DEFAULT_BUDGET]
    gyro_nominal, n_gyro = held_text(rows, "zmp-gyro")
    gyro_share, n_share = held_text(rows, "zmp-gyro-share")
    heading, n_heading = held_text(rows, "zmp-heading")
    gyro = ((f" On a robot with a gyro (`zmp-gyro`, {n_gyro} seeds, the rule before) the walk engine's results hold "
             f"on {gyro_nominal}" + (f"; under today's rule (`zmp-gyro-share`, {n_share} seeds) on {gyro_share}"
                                     if n_share else "") + ".") if n_gyro else "")
    gyro += (f" With heading hold as well (`zmp-heading`, {seeds_text(n_heading)}) on {heading}." if n_heading else "")
    out = [HEADING, "",
           f"The walk engine's, so it is the default since 2026-12-23: over {n} seeds at {DEFAULT_BUDGET} walks, sao on "
           f"its seven parameters found gaits that hold on {held * 100:.0f} % of 50 new draws with walking "
           f"required, at a median perturbed Z_f of {forward:.1f} mm (`{DEFAULT_CONFIG}`, the default since 2026-12-25; "
           f"`{BEFORE_CONFIG}`, the rule for a stopped candidate before, {n_before} seeds: {before}); "
           f"{eq1_text}.{gyro} Toed foot, sao, searched at RK4 2.5 ms, chosen among the "
           "top 5 on 15 hold-out draws, judged on 50 new draws (seed 12345) at RK4 1 ms; 2026-12-23..25 (a verify walk "
           "2.4-2.6 s; the 9600-walk runs and the `zmp-k64`, `zmp-flat` and `-share` runs: 0.9-1.1 s). Median [min - max] over the seeds; each seed: "
           "[spaces.md](docs/benchmarks/spaces.md). Every row but the `-share` ones scored a candidate stopped by "
           "racing as if its walks not run were its nominal walk, the rule before 2026-12-25.", ""]
    out += summary_table([r for r in rows if r["config"] == DEFAULT_CONFIG or r["config"] not in SCORING_CONFIGS])
    out += ["",
            "- **Not met** (issue 37's targets for the default): " + ("; ".join(unmet) if unmet else "none") + ". "
            "**Met:** " + ("; ".join(met) if met else "none") + ".",
            "- What breaks the walk engine's results most (the constraint most of the 50 draws fail): "
            + ", ".join(f"{name} in {count} seeds" for name, count in most_broken(engine)) + "; "
            f"{min(100 - 100 * r['verified_survival_rate'] for r in engine):.0f}-"
            f"{max(100 - 100 * r['verified_survival_rate'] for r in engine):.0f} % of the draws fail the paper's "
            "own constraints (no fall, straight, upright).",
            *without_factor_bullet(rows),
            *budget_curve_bullet(rows, DEFAULT_CONFIG),
            *budget_curve_bullet(rows, BEFORE_CONFIG),
            *scoring_bullet(rows),
            *own_time_bullet(rows),
            *choice_pointer(),
            "",
            "```sh",
            f".venv/bin/python benchmarks/robust.py --configs {DEFAULT_CONFIG} --seeds 0 --budget 600 --draws 50 --workers 2 "
            "--out runs/bench-spaces   # one call per config, seed and budget",
            ".venv/bin/python benchmarks/spaces_section.py   # this section and spaces.md from the rows",
            "```",
            "",
            "Results: `benchmarks/results/bench-spaces-rows.json` (copy it to `runs/bench-spaces/rows.json` to print "
            "the tables without walking). History: [zmp.md](docs/benchmarks/zmp.md).", ""]
    return out


def per_seed_page(rows: list[dict]) -> list[str]:
    out = ["# Which design space holds: every seed", "",
           "Every run of the issue-37 comparison, one row a run, from `benchmarks/results/bench-spaces-rows.json` "
           "(written by `benchmarks/spaces_section.py`; the summary and the commands are in "
           "[BENCHMARKS.md](../../BENCHMARKS.md), \"Which design space holds\"). \"breaks most\" is the constraint "
           "failed by most of the 50 new draws, and in how many it was the only one; the search's wall time depends "
           "on the host's load, the rest does not. Of a run resumed after a stop, both search columns are the last "
           "part's: \"(after N)\" says N evaluations were stored before it (recorded from 2026-12-24 on). The search's own CPU is sao's process plus the walk engine's planning "
           "(its wall time inside the walkers), over the walkers' CPU less that planning (benchmarks/_runs.py; rows "
           "from 2026-12-24 on).", ""]
    out += per_seed_table(rows)
    out += ["", f"![held against distance, every run]({FRONT.name})", "",
            "The front: no run reaches the targets' corner (green, past both dashed lines). Among these runs, those that "
            "walk further do not hold less often, so the held share is not being traded for distance; the configs sit "
            "apart, the seeds of one config spread along both axes. Runs judged under another error than a stock "
            "robot's (" + ", ".join(f"`{c}`" for c in dict.fromkeys(r["config"] for r in rows if not is_stock(r)))
            + ") are not drawn.", ""]
    out += without_factor_table(rows)
    out += ["", "The walk engine's results (" + ", ".join(ENGINE_NAMES) + "):", ""]
    for r in rows:
        if r["config"].startswith("zmp") and r["config"] != "zmp-default":
            values = ", ".join(f.format(v) for f, v in zip(ENGINE_FORMATS, r["x"]))
            gains = (f"; gyro gains {', '.join(f'{g:.3f}' for g in r['x'][len(ENGINE_NAMES):])} s"
                     if len(r["x"]) > len(ENGINE_NAMES) else "")
            out.append(f"- `{r['config']}` {r['budget']} walks, seed {r['seed']}: {values}{gains}")
    out.append("")
    results, estimates = holdout_results()
    if results:
        out += ["## How the result is chosen", "",
                "A run ends by walking its 5 best candidates on the nominal walk and 15 hold-out draws and keeping "
                "the best robust score among those that meet the chance constraint (`score`). `share` keeps the "
                "highest share of those 16 walks feasible (ties by the score); `chance95` the best score among those "
                "with all 16 feasible (today's pick when none is); `holdout45` today's rule on 46 walks, the nominal one and "
                "the first 45 draws of the same hold-out stream. Each pick is judged on the 50 new draws, as a "
                "run's result is above; no rule sees them, except `oracle`, which walks all 5 on them and keeps the "
                "one that holds most often there: not a rule a run can use, but the ceiling of any choice among the "
                "top 5.", ""]
        out += holdout_rule_lines(results)
        out += ["", "```sh", ".venv/bin/python benchmarks/holdout_rule.py --configs zmp --seeds 0 1 2 3 4 "
                "--rules score share chance95 oracle --holdout-draws 45 --results benchmarks/results/holdout-rule.json", "```", "",
                *holdout_rule_bullet(results, estimates), *long_run_choice_bullet(), ""]
    return out


def is_stock(row: dict) -> bool:
    """Whether a run was judged under a stock robot's error (its verify settings name no `[perturbations]`): the
    targets' footing, which the front draws."""
    return "perturbations " not in row.get("verify_settings", "")


def front_figure(rows: list[dict], path: Path = FRONT) -> None:
    """Every run as a point, median perturbed Z_f (mm) against the share held with walking required, a marker per
    config and budget, the targets' corner shaded: the front the issue asks to see where a target is not met."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9.0, 4.8), dpi=110)
    stock = [r for r in rows if is_stock(r)]
    right_mm = max([320.0] + [20.0 * math.ceil((r["verified_forward_median_mm"] or 0.0) / 20.0 + 1) for r in stock])
    ax.axvline(TARGET_FORWARD_MM, color="0.5", ls="--", lw=0.8, zorder=1)
    ax.axhline(100 * TARGET_HELD, color="0.5", ls="--", lw=0.8, zorder=1)
    ax.fill_between([TARGET_FORWARD_MM, right_mm], 100 * TARGET_HELD, 101, color="#c9e8c9", zorder=0,
                    label=f"issue 37's target: >= {TARGET_HELD * 100:.0f} % held, >= {TARGET_FORWARD_MM:.0f} mm")
    markers = "osD^vP*Xh"
    for k, (config, budget, rs) in enumerate(groups(stock)):
        ax.scatter([r["verified_forward_median_mm"] or 0.0 for r in rs], [100 * r["verified_feasible_rate"] for r in rs],
                   marker=markers[k % len(markers)], s=36, alpha=0.8, zorder=3,
                   label=f"{config}" + (f", {budget} walks" if config != "zmp-default" else "") + f" ({len(rs)})")
    ax.scatter([HAND_SET_FORWARD_MM], [100 * HAND_SET_HELD], marker="*", s=140, facecolors="none", edgecolors="k",
               zorder=4, label="the issue's hand-set walk (verify seed 7331)")
    ax.set_xlim(0, right_mm)
    ax.set_ylim(-3, 101)
    ax.set_xlabel("median perturbed Z_f over 50 new draws, mm")
    ax.set_ylabel("share held with walking required, %")
    ax.set_title("Every run of the comparison: held against distance (one point a seed)", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def wrap(lines: list[str], width: int = 115) -> str:
    out = []
    for line in lines:
        if line.startswith(("|", "```", ".venv")) or len(line) <= width:
            out.append(line)
        else:
            indent = "  " if line.startswith("- ") else ""
            keep = line.replace(" - ", "\u00a0-\u00a0")  # never break a range: a line starting "- " is a list item
            out.extend(part.replace("\u00a0", " ") for part in textwrap.wrap(
                keep, width, subsequent_indent=indent, break_on_hyphens=False, break_long_words=False))
    return "\n".join(out) + "\n"


def replace_section(text: str, heading: str, body: str) -> str:
    """`text` (a page) with its section under `heading` (to the next "## " heading, or the end) replaced by `body`."""
    start = text.index(heading + "\n")
    end = text.find("\n## ", start)
    return text[:start] + body + (text[end + 1:] if end >= 0 else "")


def main() -> None:
    rows = load_rows()
    BENCHMARKS.write_text(replace_section(BENCHMARKS.read_text(), HEADING, wrap(section(rows))))
    PER_SEED.write_text(wrap(per_seed_page(rows)))
    front_figure(rows)
    print(wrap(section(rows)))


if __name__ == "__main__":
    main()
