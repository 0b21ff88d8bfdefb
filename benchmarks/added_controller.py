"""A controller added to gaits found without it: the same designs walked with and without it, on verify's draws.

A controller can help a gait it was not searched with, or only one searched with it. This script
asks the first, for two controllers (simulation.controllers):

- `--controller step`: step timing (`StepTimer`) on the walk engine's open-loop results
  (`benchmarks/robust.py --configs zmp`), walked with stabilizer "none" and "step";
- `--controller heading`: heading hold (`HeadingHold`) on the gyro's results (`--configs zmp-gyro`),
  walked with stabilizer "gyro" and with "gyro+heading" at each `--gains` value (deg/deg).

Each design comes from benchmarks/results/bench-spaces-rows.json; it is walked on the nominal walk and
verify's 50 draws (seed 12345, the verify setting), and the script prints the share feasible with
walking required, the median Z_f and slip, and what broke. The second question is `robust.py
--configs zmp-step` or `zmp-heading` (searched with it).

    .venv/bin/python benchmarks/added_controller.py --controller step --seeds 0 2
    .venv/bin/python benchmarks/added_controller.py --controller heading --seeds 0 --gains -0.5 -1

Each walk set is kept in `--out` (a JSON file per seed, stabilizer and gain), so a stopped call loses one;
benchmarks/results/step-timing.json and heading-hold.json hold those of the runs reported (docs/spaces.md).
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
#: Each controller: the rows it is added to, the stabilizer they were found with, and the one it adds.
CONTROLLERS = {"step": ("zmp", "none", "step"), "heading": ("zmp-gyro", "gyro", "gyro+heading")}


def walk(config: str, seed: int, stabilizer: str, gain: float | None, draws: int, threads: int) -> dict:
    """The `config` row's design of `seed` (heading hold's `gain` after it, if given), walked with `stabilizer`
    on verify's draws: a JSON-ready summary."""
    x = np.asarray(json.loads(ROWS.read_text())[f"{config}-b600-s{seed}-d50"]["x"])
    if gain is not None:
        x = np.append(x, gain)
    judged = load_config(None, {"gait.family": "zmp", "gait.stabilizer": stabilizer}).problem("verify").single_walk()
    nominal = judged.score_walks([judged.simulator().walk(x)])[0]
    walks = verify_draw_walks(judged, x, draws, threads)
    return {"seed": seed, "stabilizer": stabilizer, "gain": gain, "nominal_forward_mm": nominal["forward_mm"],
            "nominal_slip_mm": nominal["slip_mm"], "nominal_feasible": bool(nominal["feasible"]),
            "nominal_breaks": violated(judged, [nominal])[0],
            "feasible_rate": float(np.mean([w["feasible"] for w in walks])),
            "forward_median_mm": float(np.median([w["forward_mm"] for w in walks])),
            "slip_median_mm": float(np.median([w["slip_mm"] for w in walks])),
            "yaw_abs_median_deg": float(np.median([abs(w["yaw_deg"]) for w in walks])),
            "breaks": dict(Counter(name for failed in violated(judged, walks) for name in failed))}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--controller", choices=list(CONTROLLERS), default="step")
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    p.add_argument("--gains", type=float, nargs="+", default=[-0.5], help="heading hold's gains, deg/deg")
    p.add_argument("--draws", type=int, default=50)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--out", default="runs/bench-step")
    args = p.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    config, without, added = CONTROLLERS[args.controller]
    variants = [(without, None)] + ([(added, None)] if args.controller == "step" else [(added, g) for g in args.gains])
    print(f"the `{config}` rows' results, found with stabilizer {without!r}:")
    print(f"| seed | stabilizer | nominal Z_f, mm | nominal slip, mm | held, walking required | "
          "median perturbed Z_f, mm | median slip, mm | median abs yaw, deg | what broke (of 50) |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for seed in args.seeds:
        for stabilizer, gain in variants:
            name = f"{args.controller}-{seed}-{stabilizer}" if gain is None else f"heading{gain:+g}-{seed}-{stabilizer}"
            cache = out / f"{name}-d{args.draws}.json"
            r = (json.loads(cache.read_text()) if cache.exists()
                 else walk(config, seed, stabilizer, gain, args.draws, args.threads))
            cache.write_text(json.dumps(r))
            broke = ", ".join(f"{k} {v}" for k, v in sorted(r["breaks"].items(), key=lambda kv: -kv[1]))
            yaw = f"{r['yaw_abs_median_deg']:.2f}" if "yaw_abs_median_deg" in r else "-"
            label = stabilizer + ("" if gain is None else f" ({gain:+g} deg/deg)")
            print(f"| {seed} | {label} | {r['nominal_forward_mm']:.1f} | {r['nominal_slip_mm']:.1f} | "
                  f"{100 * r['feasible_rate']:.0f} % | {r['forward_median_mm']:.1f} | {r['slip_median_mm']:.1f} | "
                  f"{yaw} | {broke} |", flush=True)


if __name__ == "__main__":
    main()
