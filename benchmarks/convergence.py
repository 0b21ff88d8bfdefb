"""Convergence study of the walk: time step, integrator, friction cone and sole friction.

For a fixed set of gaits (the default gait, gaits that stood up in a fixed random sample, and
any optimized gaits given with --params), the metrics at dt, dt/2 and dt/4 with each of
MuJoCo's integrators (Euler, implicitfast, RK4), then the default setting against the other
cone and against sole friction 0.6 / 1.0. The reference for each gait is implicitfast at the
smallest step. Prints one table and, with --json, one JSON object.

    python benchmarks/convergence.py [--quick] [--params best.json ...] [--json]
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace

import numpy as np
from scipy.stats import qmc

from gaitopt.gait.params_io import load_params
from gaitopt.problem.defaults import DEFAULT_BOUNDS, DEFAULT_GAIT
from gaitopt.simulation import SimSettings, WalkSimulator

KEYS = ("forward_mm", "lateral_mm", "yaw_deg", "com_height_mm", "slip_mm")


def standing_gaits(n: int, seed: int = 0, tries: int = 60) -> list[np.ndarray]:
    """Up to n gaits from a fixed LHS of the default box (sole kept flat) that stay upright."""
    sim = WalkSimulator("toed")
    box = DEFAULT_BOUNDS
    U = qmc.LatinHypercube(d=16, seed=np.random.default_rng(seed)).random(tries)
    out = []
    for u in U:
        x = box[:, 0] + u * (box[:, 1] - box[:, 0])
        x[12:] = x[8:12] - x[4:8]  # ankle = knee - hip: the sole stays flat
        r = sim.walk(x)
        if r.completed and r.com_height_mm > 243 and abs(r.yaw_deg) < 30:
            out.append(x)
        if len(out) == n:
            break
    return out


def run(settings: SimSettings, gaits, foot: str = "toed") -> list[dict]:
    """Metrics of each gait under `settings`, plus wall time per walk (ms)."""
    sim = WalkSimulator(foot, settings)
    rows = []
    for x in gaits:
        start = time.perf_counter()
        r = sim.walk(x)
        rows.append({**{k: getattr(r, k) for k in KEYS}, "completed": r.completed,
                     "wall_ms": (time.perf_counter() - start) * 1e3})
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="1 ms and 0.5 ms only, two gaits")
    parser.add_argument("--params", nargs="*", default=[], help="optimized gaits (params files) to include")
    parser.add_argument("--foot", default="toed")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()

    gaits = {"default": DEFAULT_GAIT}
    for i, x in enumerate(standing_gaits(1 if args.quick else 3)):
        gaits[f"lhs{i}"] = x
    for path in args.params:
        gaits[path] = load_params(path)[0]
    names = list(gaits)
    base = SimSettings()
    steps = [0.002, 0.001, 0.0005] if args.quick else [0.002, 0.001, 0.0005, 0.00025]
    integrators = ["implicitfast"] if args.quick else ["euler", "implicitfast", "rk4"]
    table = {}
    for integrator in integrators:
        for dt in steps:
            label = f"{integrator} dt={dt * 1e3:g}ms"
            try:
                table[label] = run(replace(base, integrator=integrator, timestep_s=dt), gaits.values(), args.foot)
            except ValueError as exc:  # a setting the walk refuses
                table[label] = str(exc)
    variants = {
        "elliptic cone": replace(base, cone="elliptic"),
        "sole friction 0.6": replace(base, floor_friction=0.6),
        "sole friction 1.0": replace(base, floor_friction=1.0),
    }
    if not args.quick:
        for label, settings in variants.items():
            table[label] = run(settings, gaits.values(), args.foot)
    reference = table[f"implicitfast dt={steps[-1] * 1e3:g}ms"]

    summary = {}
    for label, rows in table.items():
        if isinstance(rows, str):
            summary[label] = {"error": rows}
            continue
        worst = {k: max(abs(r[k] - ref[k]) for r, ref in zip(rows, reference)) for k in KEYS}
        summary[label] = {**{f"max_d_{k}": v for k, v in worst.items()},
                          "wall_ms": float(np.mean([r["wall_ms"] for r in rows]))}
    halving = {}
    for integrator in integrators:
        for dt in steps[:-1]:
            a, b = table[f"{integrator} dt={dt * 1e3:g}ms"], table[f"{integrator} dt={dt * 0.5e3:g}ms"]
            if isinstance(a, str) or isinstance(b, str):
                continue
            halving[f"{integrator} {dt * 1e3:g}->{dt * 0.5e3:g}ms"] = {
                k: max(abs(x[k] - y[k]) for x, y in zip(a, b)) for k in ("forward_mm", "lateral_mm", "yaw_deg")}

    if args.json:
        print(json.dumps({"gaits": names, "summary": summary, "halving": halving,
                          "table": {k: v for k, v in table.items()}}, default=float))
        return
    print(f"gaits: {', '.join(names)}; reference: implicitfast at {steps[-1] * 1e3:g} ms")
    print(f"{'setting':28} {'|dZ_f| mm':>10} {'|dX_f| mm':>10} {'|dR_f| deg':>10} {'|dY_f| mm':>10} {'|dslip| mm':>10} {'ms/walk':>8}")
    for label, s in summary.items():
        if "error" in s:
            print(f"{label:28} {s['error']}")
            continue
        print(f"{label:28} {s['max_d_forward_mm']:10.2f} {s['max_d_lateral_mm']:10.2f} {s['max_d_yaw_deg']:10.2f} "
              f"{s['max_d_com_height_mm']:10.2f} {s['max_d_slip_mm']:10.2f} {s['wall_ms']:8.0f}")
    print("\nhalving the time step (worst over the gaits; tolerance 5 mm, 5 mm, 1 deg):")
    for label, d in halving.items():
        ok = d["forward_mm"] <= 5 and d["lateral_mm"] <= 5 and d["yaw_deg"] <= 1
        print(f"  {label:30} dZ_f {d['forward_mm']:6.2f}  dX_f {d['lateral_mm']:6.2f}  dR_f {d['yaw_deg']:5.2f}  "
              f"{'ok' if ok else 'NOT CONVERGED'}")
    print("\nper gait, default setting:")
    default_rows = table[f"implicitfast dt={base.timestep_s * 1e3:g}ms"]
    for name, r in zip(names, default_rows):
        print(f"  {name:12} Z_f {r['forward_mm']:7.1f}  X_f {r['lateral_mm']:6.1f}  R_f {r['yaw_deg']:6.2f}  "
              f"Y_f {r['com_height_mm']:6.1f}  slip {r['slip_mm']:6.1f}")
    print("\ngaits (deg, Eq. 10 order):")
    for name, x in gaits.items():
        print(f"  {name}: {json.dumps([round(float(v), 6) for v in x])}")


if __name__ == "__main__":
    main()
