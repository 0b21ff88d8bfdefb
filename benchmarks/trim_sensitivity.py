"""How far one servo's trim turns and moves a walk: each leg servo's trim at +-1 deg alone, on the rows' results.

What breaks the walk engine's open-loop results most is yaw and slip (BENCHMARKS.md, "Which design
space holds"), and verify names trim the weakest factor in most seeds. This script asks which servo's
trim does it: it walks a result of `benchmarks/robust.py` (benchmarks/results/bench-spaces-rows.json)
at the verify setting with nothing changed, then with a trim of +1 deg and of -1 deg on one of the
ten leg servos at a time (simulation.perturbations.Perturbation.trim_deg; verify draws +-1 deg on
every servo at once), and prints the heading turned (R_f, deg), the lateral drift (X_f, mm), Z_f and
the slip of each walk, and the change from the untrimmed walk. A real robot's trims are set by hand,
so the servos that turn it most are the ones to calibrate first.

    .venv/bin/python benchmarks/trim_sensitivity.py --rows zmp-b600-s0-d50 zmp-b600-s1-d50

Each row's walks are kept in `--out` (ROW.json); benchmarks/results/trim-sensitivity.json holds those reported.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from gaitopt.config import load_config
from gaitopt.robot.parameters import servo_joint_names
from gaitopt.simulation.perturbations import Perturbation

ROWS = Path(__file__).resolve().parent / "results" / "bench-spaces-rows.json"
LEG_SERVOS = servo_joint_names()[:10]
TRIM_DEG = 1.0
METRICS = ("yaw_deg", "lateral_mm", "forward_mm", "slip_mm")


def walk_row(key: str, threads: int) -> dict:
    """The row's design walked untrimmed and with each leg servo's trim at +-TRIM_DEG: metrics per walk."""
    rows = json.loads(ROWS.read_text())
    if key not in rows:
        raise SystemExit(f"--rows: {key} is not a row of {ROWS.name} (rows: {', '.join(rows)})")
    row = rows[key]
    overrides = {"gait.family": "zmp" if row["config"].startswith("zmp") else "paper"}
    stabilizer = {"zmp-gyro": "gyro", "zmp-heading": "gyro+heading", "zmp-step": "step"}.get(row["config"])
    if stabilizer:
        overrides["gait.stabilizer"] = stabilizer
    judged = load_config(None, overrides).problem("verify").single_walk()
    sim = judged.simulator()
    names = [sim.model.actuator(i).name for i in range(sim.model.nu)]
    labels, perturbations = ["none"], [Perturbation()]
    for servo in LEG_SERVOS:
        for sign in (1.0, -1.0):
            trim = np.zeros(sim.model.nu)
            trim[names.index(servo)] = sign * TRIM_DEG
            labels.append(f"{servo} {sign * TRIM_DEG:+g}")
            perturbations.append(Perturbation(trim_deg=tuple(trim)))
    x = np.asarray(row["x"], dtype=float)
    walks = judged.score_walks(sim.walk_batch([x] * len(perturbations), nthread=threads, perturbations=perturbations))
    return {"row": key, "walks": {label: {m: float(w[m]) for m in METRICS} for label, w in zip(labels, walks)}}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rows", nargs="+", default=[f"zmp-b600-s{s}-d50" for s in range(5)])
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--out", default="runs/trim-sensitivity")
    args = p.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    results = {}
    for key in args.rows:
        cache = out / f"{key}.json"
        results[key] = json.loads(cache.read_text()) if cache.exists() else walk_row(key, args.threads)
        cache.write_text(json.dumps(results[key], indent=1))
    print(f"change from the untrimmed walk when one leg servo is trimmed by +-{TRIM_DEG:g} deg (verify setting); "
          "per row: heading R_f, deg / lateral X_f, mm")
    print("| servo | " + " | ".join(results) + " | median abs heading change, deg |")
    print("| --- |" + " --- |" * (len(results) + 1))
    for servo in LEG_SERVOS:
        for sign in ("+1", "-1"):
            label = f"{servo} {sign}"
            cells, turns = [], []
            for r in results.values():
                base, w = r["walks"]["none"], r["walks"][label]
                turns.append(abs(w["yaw_deg"] - base["yaw_deg"]))
                cells.append(f"{w['yaw_deg'] - base['yaw_deg']:+.1f} / {w['lateral_mm'] - base['lateral_mm']:+.1f}")
            print(f"| {label} | " + " | ".join(cells) + f" | {np.median(turns):.1f} |")


if __name__ == "__main__":
    main()
