"""Widening what the search can express (issue 11, item 4), measured against the paper's open-loop gait.

For each gait space (gait.space) and seed, `sao` on the robust default objective spends the same
simulation budget; the best gait is then verified (`gaitopt verify`: dt/2, the other contact
model, N new perturbations, one factor at a time, pushes). Spaces:

    paper       the 16 coefficients of Eq. 10, open loop (the default)
    clearance   + e3, e4: sin(2wt) of knee and ankle pitch
    cycle       + cycle_s: the gait cycle as a design variable
    gyro        + four gyro gains: torso pitch/roll rate fed back to hips and ankles (10 ms loop)
    all         all three

Prints one row per (space, seed) and the medians per space; --json prints one JSON object. Runs
are kept (and resumed) under --out.

    python benchmarks/gait_space.py [--budget 600] [--seeds 0] [--spaces paper gyro ...] [--samples 50]
"""

from __future__ import annotations

import argparse
import json
import statistics
from pathlib import Path

from _runs import optimize_and_verify

#: Eq. 1's space and its widenings, each named as Eq. 1's (the walk engine is the package default now).
SPACES = {
    "paper": {"gait.family": "paper"},
    "clearance": {"gait.family": "paper", "gait.clearance": True},
    "cycle": {"gait.family": "paper", "gait.free_cycle": True},
    "gyro": {"gait.family": "paper", "gait.stabilizer": "gyro"},
    "all": {"gait.family": "paper", "gait.clearance": True, "gait.free_cycle": True,
            "gait.stabilizer": "gyro"},
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--budget", type=int, default=600, help="walks per run (default: the demo's 600)")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--spaces", nargs="+", choices=tuple(SPACES), default=list(SPACES))
    parser.add_argument("--samples", type=int, default=50, help="verification draws")
    parser.add_argument("--workers", default=None)
    parser.add_argument("--out", default="runs/bench-gait-space")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    rows = []
    for seed in args.seeds:
        for name in args.spaces:
            row = optimize_and_verify(Path(args.out) / f"{name}-b{args.budget}-s{seed}", SPACES[name], seed,
                                      args.budget, args.workers, args.samples)
            rows.append({"name": name, **row})
            if not args.json:
                print(_line(rows[-1]), flush=True)

    def med(values):
        values = [v for v in values if v is not None]
        return statistics.median(values) if values else None

    summary = {name: {key: med([r[key] for r in rows if r["name"] == name])
                      for key in ("verified_feasible_rate", "verified_forward_median_mm", "forward_mm", "forward_q_mm")}
               for name in args.spaces}
    if args.json:
        print(json.dumps({"budget": args.budget, "samples": args.samples, "runs": rows, "summary": summary},
                         default=float))
        return
    for name, s in summary.items():
        print(f"{name:>9}: median verified feasible rate {s['verified_feasible_rate']}, median verified Z_f "
              f"{s['verified_forward_median_mm']} mm, median nominal Z_f {s['forward_mm']} mm")


def _line(r: dict) -> str:
    def f(v, digits=1):
        return "-" if v is None else f"{v:.{digits}f}"

    return (f"{r['name']:>9} seed {r['seed']}: nominal Z_f {f(r['forward_mm'])} mm, p20 {f(r['forward_q_mm'])} mm, "
            f"K-walk feasible {f(r['walks_feasible_share'], 2)}, verified {f(r['verified_feasible_rate'], 2)} "
            f"(median Z_f {f(r['verified_forward_median_mm'])} mm), contact model feasible "
            f"{r['contact_model_feasible']}, weakest {r['weakest_factor'] or '-'}, push {f(r['push_ns'], 2)} N*s, "
            f"slip {f(r['slip_mm'])} mm, {r['n_walks']} walks")


if __name__ == "__main__":
    main()
