"""How a run's result is chosen from its top candidates, judged on the draws verify uses.

`gaitopt optimize` ends by walking its `holdout_top` (5) best candidates on the nominal walk and
`holdout_draws` (15) hold-out draws at the verify setting, and keeps the best by the robust score:
the 20 % quantile of Z_f over those 16 walks, subject to the chance constraint (at least 80 % of
them feasible). Once a candidate meets it, a higher share counts for nothing. This script asks
whether another rule over the same 16 walks would have picked results that hold more often:

- `score` (today's): the best robust score at chance 0.8;
- `share`: the highest hold-out share, ties by the robust score;
- `chance95`: the best robust score among those with at least 95 % of the 16 walks feasible (all of
  them); if none, today's choice.

Every candidate of every run is walked on verify's 50 draws (seed 12345, the verify setting), so
each rule's pick is judged exactly as `benchmarks/robust.py` judges a run's result (its verified
share with walking required). The rules see only the hold-out walks, never these draws; `best of
top` is the candidate that held most on them: what no rule over 16 walks can beat.

    python benchmarks/holdout_rule.py --configs zmp --seeds 0 1 2 3 4

Each run's walks are kept in its directory (holdout-rule-d50.json), so an interrupted call loses
at most one run's candidates. It reads the runs `benchmarks/robust.py` made (`--out`, `--budget`).
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

from _runs import spread
from robust import CONFIGS

#: What each rule asks of the hold-out walks (nominal + 15 draws) beyond today's chance 0.8.
STRICT_CHANCE = 0.95


def candidate_walks(directory: Path, config: str, seed: int, budget: int, draws: int, threads: int) -> dict:
    """The run's hold-out table and, per candidate, its feasible flags and Z_f on verify's draws (cached)."""
    from gaitopt.config import load_config
    from gaitopt.simulation.perturbations import draw_perturbations
    from gaitopt.storage import RunDatabase
    from gaitopt.verify import VERIFY_SEED

    cache = directory / f"holdout-rule-d{draws}.json"
    if cache.exists():
        return json.loads(cache.read_text())
    with RunDatabase.in_directory(directory, readonly=True) as db:
        holdout = db.info()["holdout"]
    judged = load_config(None, {**CONFIGS[config], "budget": budget, "seed": seed}).problem("verify").single_walk()
    sim = judged.simulator()
    perturbations = draw_perturbations(draws, sim.model.nbody, sim.model.nu, VERIFY_SEED)
    out = {"chosen": holdout["chosen"]["seq"], "candidates": []}
    for c in holdout["candidates"]:
        walks = judged.score_walks(sim.walk_batch([np.asarray(c["x"])] * draws, nthread=threads,
                                                  perturbations=perturbations))
        out["candidates"].append({"seq": c["seq"], "holdout": c["score"],
                                  "verified_feasible": [bool(w["feasible"]) for w in walks],
                                  "verified_forward_mm": [float(w["forward_mm"]) for w in walks]})
    cache.write_text(json.dumps(out))
    return out


def pick(candidates: list[dict], rule: str) -> dict:
    """The candidate a rule keeps, from the hold-out walks alone."""
    def score(c):
        h = c["holdout"]
        return (not h["feasible"], h["objective"], c["seq"])

    if rule == "score":
        return min(candidates, key=score)
    if rule == "share":
        return min(candidates, key=lambda c: (-c["holdout"]["walks_feasible_share"], *score(c)))
    if rule == "chance95":
        strict = [c for c in candidates if c["holdout"]["walks_feasible_share"]
                  >= math.ceil(STRICT_CHANCE * c["holdout"]["n_walks"]) / c["holdout"]["n_walks"]]
        return min(strict or candidates, key=score)
    if rule == "best of top":
        return max(candidates, key=lambda c: (np.mean(c["verified_feasible"]), -c["seq"]))
    raise ValueError(rule)


RULES = ("score", "share", "chance95", "best of top")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--configs", nargs="+", default=["zmp"], choices=list(CONFIGS))
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    p.add_argument("--budget", type=int, default=600)
    p.add_argument("--draws", type=int, default=50)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--out", default="runs/bench-spaces")
    args = p.parse_args()
    print("| config | rule | seeds | held on 50 new draws, walking required | median perturbed Z_f, mm | "
          "picks today's result |")
    print("| --- | --- | --- | --- | --- | --- |")
    for config in args.configs:
        runs = [candidate_walks(Path(args.out) / f"{config}-b{args.budget}-s{s}", config, s, args.budget,
                                args.draws, args.threads) for s in args.seeds]
        for rule in RULES:
            picks = [pick(r["candidates"], rule) for r in runs]
            held = [100 * float(np.mean(c["verified_feasible"])) for c in picks]
            z = [float(np.median(c["verified_forward_mm"])) for c in picks]
            same = sum(c["seq"] == r["chosen"] for c, r in zip(picks, runs))
            print(f"| `{config}` | {rule} | {', '.join(map(str, args.seeds))} | {spread(held)} % "
                  f"({' '.join(f'{h:.0f}' for h in held)}) | {spread(z)} | {same} of {len(runs)} |", flush=True)


if __name__ == "__main__":
    main()
