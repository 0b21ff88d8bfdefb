"""Robust scoring against the plain objective at an equal simulation budget.

For each seed, `sao` with the paper's objective and with the robust default (K walks per
candidate under common random numbers, the 20th percentile of Z_f under an 80 % chance
constraint, racing; every walk run counts in the budget) spend the same number of simulations; the
best gait of each is then verified (`gaitopt verify`: dt/2 and N perturbations with a fixed
seed). Prints the verified feasibility rate and the median forward distance per seed and their
medians, and with --json one JSON object. Each run's database is kept under --out.

    python benchmarks/robust.py [--budget 1000] [--k 4] [--seeds 0 1 2] [--samples 20] [--quick] [--json]
"""

from __future__ import annotations

import argparse
import json
import statistics
from pathlib import Path

from _runs import optimize_and_verify


def one_run(out: Path, seed: int, budget: int, robust: int, workers, samples: int) -> dict:
    """Optimize (resuming from `out` if present), then verify the best gait."""
    overrides = {"objective": "robust" if robust else "paper"}
    if robust:
        overrides["robust.walks_per_evaluation"] = robust
    return {"robust": robust, **optimize_and_verify(out, overrides, seed, budget, workers, samples)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--budget", type=int, default=1000)
    parser.add_argument("--k", type=int, default=4)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--samples", type=int, default=20)
    parser.add_argument("--workers", default=None)
    parser.add_argument("--out", default="runs/bench-robust")
    parser.add_argument("--quick", action="store_true", help="budget 96, one seed, 8 verification samples")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    if args.quick:
        args.budget, args.seeds, args.samples = 96, [0], 8
    rows = []
    for seed in args.seeds:
        for robust in (0, args.k):
            label = "plain" if robust == 0 else f"robust{robust}"
            rows.append(one_run(Path(args.out) / f"{label}-b{args.budget}-s{seed}", seed, args.budget, robust,
                                args.workers, args.samples))

    def med(values):
        values = [v for v in values if v is not None]
        return statistics.median(values) if values else None

    summary = {}
    for robust in (0, args.k):
        mine = [r for r in rows if r["robust"] == robust]
        summary["plain" if robust == 0 else f"robust{robust}"] = {
            "median_verified_feasible_rate": med([r["verified_feasible_rate"] for r in mine]),
            "median_verified_forward_mm": med([r["verified_forward_median_mm"] for r in mine]),
            "median_nominal_forward_mm": med([r["forward_mm"] for r in mine if r["feasible"]]),
        }
    if args.json:
        print(json.dumps({"budget": args.budget, "k": args.k, "samples": args.samples, "runs": rows,
                          "summary": summary}, default=float))
        return
    print(f"sao, budget {args.budget} simulations, robust K = {args.k}, verification with {args.samples} perturbations")
    print(f"{'seed':>4} {'scoring':>9} {'feasible':>8} {'Z_f mm':>8} {'verified rate':>13} {'verified Z_f mm':>15} {'dt/2 ok':>7}")
    for r in rows:
        fwd = r["forward_mm"] if r["forward_mm"] is not None else float("nan")
        vf = r["verified_forward_median_mm"] if r["verified_forward_median_mm"] is not None else float("nan")
        print(f"{r['seed']:>4} {'plain' if r['robust'] == 0 else 'robust':>9} {str(r['feasible']):>8} {fwd:8.1f} "
              f"{r['verified_feasible_rate']:13.2f} {vf:15.1f} {str(r['dt_half_ok']):>7}")
    for label, s in summary.items():
        print(f"{label:>9}: median verified feasible rate {s['median_verified_feasible_rate']}, "
              f"median verified Z_f {s['median_verified_forward_mm']} mm")


if __name__ == "__main__":
    main()
