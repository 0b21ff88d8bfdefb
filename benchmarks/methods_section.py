"""Writes BENCHMARKS.md's "Which optimizer on the default?" section from the rows.

sao's rows are the default's runs of the design-space comparison (`zmp-share` in
benchmarks/results/bench-spaces-rows.json); the other methods' are `benchmarks/robust.py`'s peer configs
(`zmp-share-METHOD`: today's default problem searched by METHOD, robust.PEERS) run into
`--out runs/bench-methods` and committed as benchmarks/results/bench-methods-rows.json after each piece.
Every method has the same prior designs offered first, the same 600 walks, and its result chosen among its
top 5 on 15 hold-out draws and judged on the same 50 new draws. This script walks nothing:

    .venv/bin/python benchmarks/methods_section.py
"""

from __future__ import annotations

import json
import statistics

from spaces_section import (BENCHMARKS, DEFAULT_BUDGET, DEFAULT_CONFIG, ROWS, breaks_most, load_rows, own_share,
                            replace_section, spread, wrap)

METHOD_ROWS = ROWS.parent / "bench-methods-rows.json"
HEADING = "## Which optimizer on the default?"
#: Where and when the rows were made: sao's with the comparison of the spaces, the others on 2026-12-25, one CPU.
HOSTS = ("sao's rows on 2026-12-24/25 and 2026-12-25, the others' on 2026-12-25, all on one CPU model (AMD EPYC "
         "with AVX-512; a verify walk 1063-1088 ms, a search walk 488-493 ms, `benchmarks/sim_speed.py`)")


def method_of(row: dict) -> str:
    """The method a row's config searched with: sao for the default's own config, else its `zmp-share-` suffix."""
    return "sao" if row["config"] == DEFAULT_CONFIG else row["config"].removeprefix(DEFAULT_CONFIG + "-")


def load_method_rows() -> dict[str, list[dict]]:
    """Each method's rows at the demo's budget, by method, sao first, each method's by seed."""
    rows = [r for r in load_rows(ROWS) if r["config"] == DEFAULT_CONFIG]
    if METHOD_ROWS.exists():
        for key, row in json.loads(METHOD_ROWS.read_text()).items():
            if row["config"] != DEFAULT_CONFIG:
                rows.append({**row, "budget": int(key.rsplit("-b", 1)[1].split("-")[0])})
    out: dict[str, list[dict]] = {}
    for r in sorted(rows, key=lambda r: (method_of(r) != "sao", r["seed"])):
        if r["budget"] == DEFAULT_BUDGET:
            out.setdefault(method_of(r), []).append(r)
    return out


def most_held_in(by_method: dict[str, list[dict]]) -> dict[str, list[int]]:
    """For each method, the seeds (run by every method) in which its result held most often of all (ties: each)."""
    common = set.intersection(*({r["seed"] for r in rs} for rs in by_method.values()))
    out: dict[str, list[int]] = {m: [] for m in by_method}
    for seed in sorted(common):
        held = {m: next(r["verified_feasible_rate"] for r in rs if r["seed"] == seed) for m, rs in by_method.items()}
        for m, h in held.items():
            if h == max(held.values()):
                out[m].append(seed)
    return out


def table(by_method: dict[str, list[dict]]) -> list[str]:
    best = most_held_in(by_method)
    lines = ["| method | seeds | nominal Z_f, mm | held, walking required, % | surviving (Eq. 11-14), % | "
             "median perturbed Z_f, mm | held most often of all in seeds | breaks most (of 50), each seed | "
             "search met its chance constraint | search, s | own CPU, % of the walks' |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for method, rs in by_method.items():
        shares = [own_share(r) for r in rs if own_share(r) is not None]
        lines.append(f"| {method} | {', '.join(str(r['seed']) for r in rs)} | {spread([r['forward_mm'] for r in rs])} | "
                     f"{spread([r['verified_feasible_rate'] for r in rs], 100, '.0f')} | "
                     f"{spread([r['verified_survival_rate'] for r in rs], 100, '.0f')} | "
                     f"{spread([r['verified_forward_median_mm'] for r in rs])} | "
                     f"{', '.join(map(str, best[method])) or '-'} | {'; '.join(breaks_most(r) for r in rs)} | "
                     f"{sum(bool(r['search_feasible']) for r in rs)} of {len(rs)} | "
                     f"{spread([r['search_s'] for r in rs], fmt='.0f')} | "
                     + (f"{spread(shares, 100)} |" if shares else "- |"))
    return lines


def section(by_method: dict[str, list[dict]]) -> list[str]:
    seeds = sorted(set.intersection(*({r["seed"] for r in rs} for rs in by_method.values())))

    def median(method, key):
        """The method's median over the seeds every method ran."""
        return statistics.median(r[key] for r in by_method[method] if r["seed"] in seeds)

    def first(key):
        """The methods with the highest median of `key` (ties: each), and that median."""
        top = max(median(m, key) for m in by_method)
        return " and ".join(m for m in by_method if median(m, key) == top), top

    held, held_share = first("verified_feasible_rate")
    far, far_mm = first("verified_forward_median_mm")
    def held_range(method):
        shares = [r["verified_feasible_rate"] for r in by_method[method] if r["seed"] in seeds]
        return min(shares), max(shares)

    leaders = held.split(" and ")
    overlap = any(held_range(m)[1] >= min(held_range(t)[0] for t in leaders) for m in by_method if m not in leaders)
    lead = (f"over the seeds every method ran ({', '.join(map(str, seeds))}), {held} "
            f"hold{'s' * (len(leaders) == 1)} most often in the median ({100 * held_share:.0f} %)"
            + (", but not clearly: the other methods' ranges reach into its own" if overlap else "")
            + (f" and walk{'s' * (' and ' not in far)} furthest ({far_mm:.1f} mm)" if far == held else
               f"; {far} walk{'s' * (' and ' not in far)} furthest ({far_mm:.1f} mm)"))
    lead += (" (the medians over those seeds, held: " + ", ".join(
        f"{m} {100 * median(m, 'verified_feasible_rate'):.0f} %" for m in by_method) + "; perturbed Z_f: " + ", ".join(
        f"{m} {median(m, 'verified_forward_median_mm'):.1f} mm" for m in by_method) + ")")
    peers = [m for m in by_method if m != "sao"]
    commands = [f".venv/bin/python benchmarks/robust.py --configs {DEFAULT_CONFIG}-{m} --seeds 0 --budget "
                f"{DEFAULT_BUDGET} --draws 50 --workers 2 --out runs/bench-methods   # one call per method and seed"
                for m in peers[:1]]
    return [HEADING, "",
            f"On today's default problem (`{DEFAULT_CONFIG}`: the walk engine's seven parameters, toed, walking "
            f"required, the robust score over up to 16 walks with racing), every method offered the same prior "
            f"designs first and given the same {DEFAULT_BUDGET} walks, its result chosen among its top 5 on 15 "
            f"hold-out draws and judged on the same 50 new draws: {lead}. The table: median [min - max] over the "
            f"seeds each method ran; \"held most often of all\" compares the seeds every method ran. "
            f"{HOSTS}. sao's rows are the default's of \"Which design space holds\".", "",
            *table(by_method), "",
            "```sh", *commands, ".venv/bin/python benchmarks/methods_section.py   # this section from the rows", "```",
            "",
            "Results: `benchmarks/results/bench-methods-rows.json` (copy it to `runs/bench-methods/rows.json` to "
            "resume). The same question on Eq. 1's space under an earlier default: [eq1.md](docs/benchmarks/eq1.md), "
            "\"Which optimizer on Eq. 1's robust problem?\".", ""]


def main() -> None:
    lines = wrap(section(load_method_rows()))
    BENCHMARKS.write_text(replace_section(BENCHMARKS.read_text(), HEADING, lines))
    print(lines)


if __name__ == "__main__":
    main()
