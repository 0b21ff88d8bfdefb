"""How a run's result is chosen from its top candidates, judged on the draws verify uses.

`gaitopt optimize` ends by walking its `holdout_top` (5) best candidates on the nominal walk and
`holdout_draws` (15) hold-out draws at the verify setting, and keeps the best by the robust score:
the 20 % quantile of Z_f over those 16 walks, subject to the chance constraint (at least 80 % of
them feasible). Once a candidate meets it, a higher share counts for nothing. This script asks
whether another rule over the same 16 walks would have picked results that hold more often:

- `score` (today's): the best robust score at chance 0.8;
- `share`: the highest hold-out share, ties by the robust score;
- `chance95`: the best robust score among those with at least 95 % of the 16 walks feasible (all of
  them); if none, today's choice;
- `holdoutN` (with `--holdout-draws N`): today's rule on more walks, the best robust score over the
  nominal walk and the first N draws of the same hold-out stream (`verify.holdout_choice`, as
  `robust.holdout_draws = N` would choose): what a larger hold-out buys against the best of 5 noisy
  estimates;
- `met`: today's rule over more candidates, every one that met the chance constraint on its own search
  walks (the top 5 among them), each walked on the nominal walk and the same 15 hold-out draws: whether
  the top 5 are the luckiest of many noisy estimates, which a long run (thousands of candidates, the
  top ones often of one batch whose draws were easy) makes likely;
- `oracle`: the candidate that holds most often on verify's 50 draws themselves (ties by its median
  Z_f there). No run can use it, since it sees the draws it is judged on; it is the ceiling of any
  choice among the top 5, and it walks every candidate.

Each rule's pick is judged as `benchmarks/robust.py` judges a run's result: its share feasible with
walking required and its median Z_f on verify's 50 draws (seed 12345, the verify setting). Today's
pick is the run's row (robust.py walked it on those draws); any other pick is walked here. The
rules see only the hold-out walks, never these draws.

    python benchmarks/holdout_rule.py --configs zmp --seeds 0 1 2 3 4 --rules score share chance95 oracle --holdout-draws 45 \
        --results benchmarks/results/holdout-rule.json

It reads the runs and rows `benchmarks/robust.py` made (`--out`, `--budget`). Each candidate walked
here is kept in its run's directory (holdout-rule-SEQ-d50.json): an interrupted call loses at most
one candidate's walks.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

from _runs import spread, verify_draw_walks
from robust import CONFIGS

#: What each rule asks of the hold-out walks (nominal + 15 draws) beyond today's chance 0.8.
STRICT_CHANCE = 0.95


def verified(directory: Path, config: str, seed: int, budget: int, draws: int, threads: int, candidate: dict,
             row: dict | None) -> dict:
    """A candidate's share feasible and median Z_f on verify's draws: its run's row when it is the run's
    result (robust.py verified it there, on the same draws), else walked here (kept in the run's directory)."""
    if row is not None and row["x"] == candidate["x"]:
        return {"feasible_rate": row["verified_feasible_rate"], "forward_median_mm": row["verified_forward_median_mm"]}
    from gaitopt.config import load_config

    cache = directory / f"holdout-rule-{candidate['seq']}-d{draws}.json"
    if cache.exists():
        return json.loads(cache.read_text())
    judged = load_config(None, {**CONFIGS[config], "budget": budget, "seed": seed}).problem("verify")
    walks = verify_draw_walks(judged, candidate["x"], draws, threads)
    out = {"feasible_rate": float(np.mean([w["feasible"] for w in walks])),
           "forward_median_mm": float(np.median([w["forward_mm"] for w in walks]))}
    cache.write_text(json.dumps(out))
    return out


def holdout_pick(directory: Path, config: str, seed: int, budget: int, n_draws: int, threads: int,
                 candidates: list[dict]) -> dict:
    """The candidate today's rule keeps over the nominal walk and `n_draws` hold-out draws (the product's own
    choice, verify.holdout_choice, at the verify setting); the choice is kept in the run's directory."""
    cache = directory / f"holdout-rule-holdout{n_draws}.json"
    if not cache.exists():
        from types import SimpleNamespace

        from gaitopt.config import load_config
        from gaitopt.verify import holdout_choice

        judged = load_config(None, {**CONFIGS[config], "budget": budget, "seed": seed}).problem("verify")
        rows = [SimpleNamespace(seq=c["seq"], x=np.asarray(c["x"], dtype=float)) for c in candidates]
        cache.write_text(json.dumps(holdout_choice(judged, rows, n_draws, nthread=threads)))
    return json.loads(cache.read_text())["chosen"]


def met_pick(directory: Path, config: str, seed: int, budget: int, threads: int, holdout: dict) -> dict:
    """Today's rule over every candidate of the run that met the chance constraint on its search walks: the top 5's
    hold-out walks as the run made them, the others' walked here on the same draws (verify.holdout_choice); the
    choice, with every candidate's score, is kept in the run's directory."""
    cache = directory / "holdout-rule-met.json"
    if not cache.exists():
        from gaitopt.config import load_config
        from gaitopt.problem import ranking
        from gaitopt.storage import RunDatabase
        from gaitopt.verify import holdout_choice

        judged = load_config(None, {**CONFIGS[config], "budget": budget, "seed": seed}).problem("verify")
        with RunDatabase.in_directory(directory, readonly=True) as db:
            met = [r for r in ranking.ranked(db.rows("ok")) if r.feasible]
        seen = {c["seq"] for c in holdout["candidates"]}
        more = holdout_choice(judged, [r for r in met if r.seq not in seen], holdout["draws"], nthread=threads)
        table = holdout["candidates"] + more["candidates"]
        chosen = min(table, key=lambda t: ranking.rank_key(t["score"]["feasible"], t["score"]["objective"], t["seq"]))
        cache.write_text(json.dumps({"draws": holdout["draws"], "candidates": table, "chosen": chosen}))
    return json.loads(cache.read_text())["chosen"]


def met_estimates(directory: Path) -> list[dict]:
    """`met`'s candidates, each with its share feasible and median Z_f on its own search walks, its batch, and its
    share on the hold-out walks: how far the search's estimates of the candidates it ranks best sit from new walks."""
    from gaitopt.storage import RunDatabase

    table = json.loads((directory / "holdout-rule-met.json").read_text())["candidates"]
    with RunDatabase.in_directory(directory, readonly=True) as db:
        rows = {r.seq: r for r in db.rows("ok")}
    return [{"seq": c["seq"], "batch": rows[c["seq"]].batch,
             "search_share": float(np.mean(rows[c["seq"]].metrics["walk_feasible"])),
             "search_median_mm": float(np.median(rows[c["seq"]].metrics["walk_forward_mm"])),
             "holdout_share": c["score"]["walks_feasible_share"], "holdout_feasible": c["score"]["feasible"]}
            for c in table]


def pick(candidates: list[dict], rule: str) -> dict:
    """The candidate a rule keeps, from its hold-out walks alone (the run's hold-out table's entries)."""
    def score(c):
        return (not c["score"]["feasible"], c["score"]["objective"], c["seq"])

    if rule == "score":
        return min(candidates, key=score)
    if rule == "share":
        return min(candidates, key=lambda c: (-c["score"]["walks_feasible_share"], *score(c)))
    if rule == "chance95":
        strict = [c for c in candidates if c["score"]["walks_feasible_share"]
                  >= math.ceil(STRICT_CHANCE * c["score"]["n_walks"]) / c["score"]["n_walks"]]
        return min(strict or candidates, key=score)
    raise ValueError(f"rule: {rule!r} is not one of {RULES}")


RULES = ("score", "share", "chance95")
#: Today's rule over every candidate that met the chance constraint in the search, not only the top 5.
MET = "met"
#: The rule that sees the judging draws (every candidate walked on them): the ceiling of the rules above.
ORACLE = "oracle"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--configs", nargs="+", default=["zmp"], choices=list(CONFIGS))
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    p.add_argument("--budget", type=int, default=600)
    p.add_argument("--draws", type=int, default=50)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--out", default="runs/bench-spaces")
    p.add_argument("--rules", nargs="+", default=list(RULES), choices=[*RULES, MET, ORACLE],
                   help=f"the rules to judge ({ORACLE!r} walks every candidate of the top 5 on the draws)")
    p.add_argument("--holdout-draws", type=int, default=None, metavar="N",
                   help="also judge today's rule on the nominal walk and N hold-out draws (rule holdoutN)")
    p.add_argument("--results", default=None, help="also write each rule's picks here, JSON "
                   "(benchmarks/results/holdout-rule.json: benchmarks/spaces_section.py shows them)")
    args = p.parse_args()
    from gaitopt.storage import RunDatabase

    rows_path = Path(args.out) / "rows.json"
    rows = json.loads(rows_path.read_text()) if rows_path.exists() else {}
    print("| config | rule | seeds | held on 50 new draws, walking required, % | median perturbed Z_f, mm | "
          "picks today's result |")
    print("| --- | --- | --- | --- | --- | --- |")
    results, estimates = [], []
    for config in args.configs:
        runs = []
        for seed in args.seeds:
            directory = Path(args.out) / f"{config}-b{args.budget}-s{seed}"
            with RunDatabase.in_directory(directory, readonly=True) as db:
                holdout = db.info()["holdout"]
            runs.append((seed, directory, holdout, rows.get(f"{config}-b{args.budget}-s{seed}-d{args.draws}")))

        def judge(c, seed, d, row):
            return verified(d, config, seed, args.budget, args.draws, args.threads, c, row)

        def held_most(seed, d, h, row):
            """The candidate that holds most often on the new draws (every one judged there)."""
            def on_draws(c):
                j = judge(c, seed, d, row)
                return j["feasible_rate"], j["forward_median_mm"], -c["seq"]
            return max(h["candidates"], key=on_draws)

        rules = list(args.rules) + ([f"holdout{args.holdout_draws}"] if args.holdout_draws else [])
        for rule in rules:
            if rule == ORACLE:
                chosen = [held_most(*run) for run in runs]
            elif rule == MET:
                chosen = [met_pick(d, config, seed, args.budget, args.threads, h) for seed, d, h, row in runs]
            elif rule.startswith("holdout"):
                chosen = [holdout_pick(d, config, seed, args.budget, args.holdout_draws, args.threads, h["candidates"])
                          for seed, d, h, row in runs]
            else:
                chosen = [pick(h["candidates"], rule) for seed, d, h, row in runs]
            picks = [(c, h, seed, d, row) for c, (seed, d, h, row) in zip(chosen, runs)]
            judged = [judge(c, seed, d, row) for c, h, seed, d, row in picks]
            held = [100 * j["feasible_rate"] for j in judged]
            same = sum(c["seq"] == h["chosen"]["seq"] for c, h, *_ in picks)
            if rule == MET:
                extra = {"candidates": [met_estimates(d) for seed, d, h, row in runs]}
            else:
                extra = {}
            results.append({**extra, "config": config, "budget": args.budget, "rule": rule, "seeds": args.seeds,
                            "seqs": [c["seq"] for c, *_ in picks], "same_as_today": same,
                            "feasible_rate": [j["feasible_rate"] for j in judged],
                            "forward_median_mm": [j["forward_median_mm"] for j in judged]})
            print(f"| `{config}` | {rule} | {', '.join(map(str, args.seeds))} | {spread(held)} "
                  f"({' '.join(f'{h:.0f}' for h in held)}) | {spread([j['forward_median_mm'] for j in judged])} | "
                  f"{same} of {len(runs)} |", flush=True)
        estimates += candidate_estimates(config, runs, args.draws, args.holdout_draws)
    if estimates:
        print("\nEach candidate walked on the new draws: its hold-out share on the 16 walks it was chosen on"
              + (f", on the nominal walk and {args.holdout_draws} hold-out draws" if args.holdout_draws else "")
              + f", and on the {args.draws} new draws (%):")
        for e in estimates:
            print(f"  {e['config']} seed {e['seed']} candidate {e['seq']}: {100 * e['holdout_share']:.0f}"
                  + (f", {100 * e['holdout_n_share']:.0f}" if e.get("holdout_n_share") is not None else "")
                  + f", {100 * e['verified_share']:.0f}")
    if args.results:
        Path(args.results).write_text(json.dumps({"rules": results, "estimates": estimates}, indent=1) + "\n")


def candidate_estimates(config: str, runs: list, draws: int, holdout_draws: int | None) -> list[dict]:
    """Every top-5 candidate already judged on the new draws (its row, or this script's cache; nothing is walked):
    its share feasible on the 16 hold-out walks, on the nominal walk and `holdout_draws` hold-out draws (when
    that choice was made), and on the new draws. How far each estimate sits from the new draws' share."""
    out = []
    for seed, directory, holdout, row in runs:
        longer = directory / f"holdout-rule-holdout{holdout_draws}.json"
        longer = ({c["seq"]: c for c in json.loads(longer.read_text())["candidates"]}
                  if holdout_draws and longer.exists() else {})
        for c in holdout["candidates"]:
            cache = directory / f"holdout-rule-{c['seq']}-d{draws}.json"
            if row is not None and row["x"] == c["x"]:
                share = row["verified_feasible_rate"]
            elif cache.exists():
                share = json.loads(cache.read_text())["feasible_rate"]
            else:
                continue
            n = longer.get(c["seq"])
            out.append({"config": config, "seed": seed, "seq": c["seq"],
                        "holdout_share": c["score"]["walks_feasible_share"],
                        "holdout_n_share": n["score"]["walks_feasible_share"] if n else None,
                        "holdout_n_walks": n["score"]["n_walks"] if n else None, "verified_share": share})
    return out


if __name__ == "__main__":
    main()
