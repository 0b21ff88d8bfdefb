"""Per-walk time of gaitopt's walk against bare `mujoco.rollout` of the same model and controls.

Both are measured side by side in one run, on one core, for both feet. The bare figure is
the engine's limit: one rollout call with the precomputed control sequence and nothing else.
gaitopt's figure adds building the controls and computing every metric from the record.

    python benchmarks/sim_speed.py [--repeats N] [--json]
"""

from __future__ import annotations

import argparse
import json
import time

from mujoco import rollout

from gaitopt.problem.defaults import DEFAULT_GAIT
from gaitopt.simulation import WalkSimulator


def best_of(fn, repeats: int) -> float:
    """Smallest wall time of `repeats` calls, s."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def measure(foot: str, repeats: int) -> dict:
    """eval_ms, bare_ms, their ratio and the real-time factor of a walk on `foot`."""
    sim = WalkSimulator(foot)
    ctrl = sim.controls(DEFAULT_GAIT)
    control = ctrl[None]
    sim.walk(DEFAULT_GAIT)  # warm-up
    bare = best_of(lambda: rollout.rollout(sim.model, sim.data, sim.initial_state[None], control), repeats)
    full = best_of(lambda: sim.walk(DEFAULT_GAIT), repeats)
    return {
        "foot": foot,
        "eval_ms": full * 1e3,
        "bare_ms": bare * 1e3,
        "ratio": full / bare,
        "real_time_factor": sim.settings.duration_s / full,
        "timestep_s": sim.settings.timestep_s,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--json", action="store_true", help="print one JSON object (toed foot)")
    args = parser.parse_args()
    rows = [measure(foot, args.repeats) for foot in ("toed", "flat")]
    if args.json:
        toed = rows[0]
        print(json.dumps({k: toed[k] for k in ("eval_ms", "bare_ms", "ratio", "real_time_factor")}))
        return
    print(f"{'foot':6} {'gaitopt walk ms':>16} {'bare rollout ms':>16} {'ratio':>7} {'x real time':>12}")
    for r in rows:
        print(f"{r['foot']:6} {r['eval_ms']:16.1f} {r['bare_ms']:16.1f} {r['ratio']:7.3f} {r['real_time_factor']:12.1f}")
    print("targets: ratio <= 1.15, toed walk >= 20x real time on one core")


if __name__ == "__main__":
    main()
