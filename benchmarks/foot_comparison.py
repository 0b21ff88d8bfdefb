"""The best gait found for the toed foot and for the flat foot, at equal budget and seed, side by side.

One optimization per foot (default sao, budget 1000, seed 0) on the paper's problem; for the
best design of each (the best feasible one, else the best found): forward distance Z_f, lateral
drift X_f, yaw R_f, final CoM height Y_f, the smallest margin of the centre of pressure inside
the support polygon over the walk (mm; negative: it left the polygon), foot slip, and the
simulations it took to the first feasible gait. Run databases use the layout of
sample_efficiency.py (DIR/<foot>/<method>/seed<S>-budget<B>), so with the same --out the toed
run of that benchmark is reused, and an interrupted comparison resumes.

    python benchmarks/foot_comparison.py [--method sao] [--budget 1000] [--seed 0]
        [--workers N | --scheduler local:N] [--out DIR] [--quick] [--json]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from sample_efficiency import TARGET_MM, clean, run_one, run_stats  # noqa: E402

from gaitopt.executors import make_executor  # noqa: E402
from gaitopt.optimizers.minimize import METHODS  # noqa: E402
from gaitopt.problem.problem import GaitProblem  # noqa: E402
from gaitopt.simulation import SimSettings  # noqa: E402
from gaitopt.simulation.settings import INTEGRATORS  # noqa: E402

FEET = ("toed", "flat")
QUICK_BUDGET = 48
#: (label, metric key, unit) of each row of the table.
FIELDS = [
    ("Z_f forward", "forward_mm", "mm"),
    ("X_f lateral drift", "lateral_mm", "mm"),
    ("R_f yaw", "yaw_deg", "deg"),
    ("Y_f CoM height", "com_height_mm", "mm"),
    ("CoP margin (min)", "cop_margin_mm", "mm"),
    ("foot slip", "slip_mm", "mm"),
    ("steps", "steps", "-"),
    ("peak torque / limit", "torque_ratio", "-"),
]


def best_row(rows):
    """The best feasible row (largest Z_f), else the row with the smallest objective."""
    ok = [r for r in rows if r.status == "ok"]
    feasible = [r for r in ok if r.feasible]
    pool = feasible or ok
    return min(pool, key=lambda r: (r.objective, r.seq)) if pool else None


def compare(method: str, budget: int, seed: int, executor, out: Path, log=print, settings=None) -> dict:
    """Optimize each foot and collect the best design's metrics, by foot."""
    result = {}
    for foot in FEET:
        rows = run_one(GaitProblem(foot=foot, settings=settings or SimSettings()), method, seed, budget, executor, out, log)
        best = best_row(rows)
        stats = run_stats(rows, budget, TARGET_MM, foot)
        result[foot] = {
            "feasible": bool(best and best.feasible), "simulations": len(rows),
            "first_feasible": stats["first_feasible"], "feasible_fraction": stats["feasible_fraction"],
            "seq": best.seq if best else None, "x_deg": [float(v) for v in best.x] if best else None,
            **{key: (float(best.metrics[key]) if best and best.metrics.get(key) is not None else math.nan)
               for _, key, _ in FIELDS},
        }
    return result


def _value(v, key) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    return f"{v:.0f}" if key == "steps" else (f"{v:.3f}" if key == "torque_ratio" else f"{v:.1f}")


def main() -> None:
    """Parse the flags, optimize both feet, print the table or the JSON object."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--method", choices=METHODS, default="sao")
    parser.add_argument("--budget", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", default=None, help="N processes, 'serial' or 'threads:N' (default: the cores)")
    parser.add_argument("--scheduler", default=None, help="Dask: local:N or tcp://HOST:PORT")
    parser.add_argument("--out", default="runs/benchmarks", metavar="DIR")
    parser.add_argument("--quick", action="store_true", help=f"budget {QUICK_BUDGET}")
    parser.add_argument("--integrator", default=None, choices=tuple(INTEGRATORS),
                        help="simulation integrator (default: the project's default setting)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args()
    settings = SimSettings() if args.integrator is None else SimSettings(integrator=args.integrator)
    budget = QUICK_BUDGET if args.quick else args.budget
    log = (lambda *a: print(*a, file=sys.stderr)) if args.json else print
    executor = make_executor(args.workers, args.scheduler)
    start = time.perf_counter()
    try:
        feet = compare(args.method, budget, args.seed, executor, Path(args.out), log, settings)
    finally:
        executor.shutdown(wait=True)
    diff = {key: feet["toed"][key] - feet["flat"][key] for _, key, _ in FIELDS}
    result = {"method": args.method, "budget": budget, "seed": args.seed, "feet": feet, "toed_minus_flat": diff,
              "wall_s": time.perf_counter() - start,
              "command": " ".join(["python", "benchmarks/foot_comparison.py", *sys.argv[1:]])}
    if args.json:
        print(json.dumps(clean(result)))
        return
    print(f"\nbest gait per foot: {args.method}, budget {budget}, seed {args.seed}")
    print(f"{'':22} {'toed':>10} {'flat':>10} {'toed-flat':>10}")
    print(f"{'feasible':22} {str(feet['toed']['feasible']):>10} {str(feet['flat']['feasible']):>10}")
    for label, key, unit in FIELDS:
        print(f"{label:22} {_value(feet['toed'][key], key):>10} {_value(feet['flat'][key], key):>10} "
              f"{_value(diff[key], key):>10}  {unit}")
    first = [feet[f]["first_feasible"] for f in FEET]
    print(f"{'first feasible at sim':22} " + " ".join(f"{('>%d' % budget) if math.isinf(v) else v:>10}" for v in first))
    print(f"{'feasible simulations':22} " + " ".join(f"{100 * feet[f]['feasible_fraction']:9.1f}%" for f in FEET))


if __name__ == "__main__":
    main()
