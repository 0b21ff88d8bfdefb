"""Step timing on gaits found open loop: the same designs walked with and without it, on verify's draws.

A controller can help a gait it was not searched with, or only one searched with it. This script
asks the first: it takes the walk engine's results of `benchmarks/robust.py --configs zmp` (the
rows in benchmarks/results/bench-spaces-rows.json), walks each on the nominal walk and verify's 50
draws (seed 12345, the verify setting) open loop and with step timing (`stabilizer = "step"`:
simulation.controllers.StepTimer), and prints the share feasible with walking required, the median
Z_f and slip, and what broke. The second question is `robust.py --configs zmp-step` (searched with it).

    .venv/bin/python benchmarks/step_timing.py --seeds 0 2

Each (seed, stabilizer) is kept in `--out` (step-SEED-STABILIZER-dDRAWS.json), so a stopped call loses
one; benchmarks/results/step-timing.json holds those of the runs reported (docs/spaces.md).
"""

from __future__ import annotations

import argparse
import json
from collections import Counter
from pathlib import Path

import numpy as np

from _runs import verify_draw_walks
from gaitopt.config import load_config
from gaitopt.verify import violated

ROWS = Path(__file__).resolve().parent / "results" / "bench-spaces-rows.json"


def walk(seed: int, stabilizer: str, draws: int, threads: int) -> dict:
    """The `zmp` row's design of `seed`, walked with `stabilizer` on verify's draws: a JSON-ready summary."""
    x = np.asarray(json.loads(ROWS.read_text())[f"zmp-b600-s{seed}-d50"]["x"])
    judged = load_config(None, {"gait.family": "zmp", "gait.stabilizer": stabilizer}).problem("verify").single_walk()
    nominal = judged.score_walks([judged.simulator().walk(x)])[0]
    walks = verify_draw_walks(judged, x, draws, threads)
    return {"seed": seed, "stabilizer": stabilizer, "nominal_forward_mm": nominal["forward_mm"],
            "nominal_slip_mm": nominal["slip_mm"], "nominal_feasible": bool(nominal["feasible"]),
            "feasible_rate": float(np.mean([w["feasible"] for w in walks])),
            "forward_median_mm": float(np.median([w["forward_mm"] for w in walks])),
            "slip_median_mm": float(np.median([w["slip_mm"] for w in walks])),
            "breaks": dict(Counter(name for failed in violated(judged, walks) for name in failed))}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    p.add_argument("--draws", type=int, default=50)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--out", default="runs/bench-step")
    args = p.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    print("| seed | stabilizer | nominal Z_f, mm | nominal slip, mm | held, walking required | median perturbed Z_f, "
          "mm | median slip, mm | what broke (of 50) |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for seed in args.seeds:
        for stabilizer in ("none", "step"):
            cache = out / f"step-{seed}-{stabilizer}-d{args.draws}.json"
            r = json.loads(cache.read_text()) if cache.exists() else walk(seed, stabilizer, args.draws, args.threads)
            cache.write_text(json.dumps(r))
            broke = ", ".join(f"{k} {v}" for k, v in sorted(r["breaks"].items(), key=lambda kv: -kv[1]))
            print(f"| {seed} | {stabilizer} | {r['nominal_forward_mm']:.1f} | {r['nominal_slip_mm']:.1f} | "
                  f"{100 * r['feasible_rate']:.0f} % | {r['forward_median_mm']:.1f} | {r['slip_median_mm']:.1f} | "
                  f"{broke} |", flush=True)


if __name__ == "__main__":
    main()
