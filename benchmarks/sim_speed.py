"""Per-walk time of gaitopt's walk against bare `mujoco.rollout` of the same model and controls.

Both are measured side by side in one run, on one core, for both feet. The bare figure is the
engine's limit: one rollout call with the precomputed command sequence and nothing else.
gaitopt's figure adds building the commands, the chunked batch with its fall checks, and every
metric of `walk_metrics`. `--profile` adds MuJoCo's own per-stage timers, contacts and
constraint rows per step, at the default setting and at each candidate of the fidelity study.
`--gyro` prices the gyro stabilizer (gait.space): the same gait open loop and closed loop, where
the batch steps one 10 ms controller period at a time.

    python benchmarks/sim_speed.py [--repeats N] [--json] [--profile] [--gyro]
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace

import mujoco
import numpy as np
from mujoco import rollout

from gaitopt.config import SEARCH_SETTINGS
from gaitopt.gait.space import GaitSpace
from gaitopt.problem.defaults import DEFAULT_GAIT
from gaitopt.simulation import SimSettings, WalkSimulator, walk_metrics

STAGES = ("STEP", "POSITION", "POS_COLLISION", "POS_MAKE", "VELOCITY", "ACTUATION", "CONSTRAINT", "ADVANCE")
PROFILE_SETTINGS = {
    "default": SimSettings(),
    "default, dense Jacobian": replace(SimSettings(), jacobian="dense"),
    "rk4 1 ms pyramidal (before)": replace(SimSettings(), integrator="rk4", timestep_s=0.001, cone="pyramidal",
                                           impratio=1.0, jacobian="dense"),
    "implicitfast 1 ms elliptic": replace(SimSettings(), timestep_s=0.001),
    "pyramidal cone": replace(SimSettings(), cone="pyramidal", impratio=1.0),
}


def best_of(fn, repeats: int) -> float:
    """Smallest wall time of `repeats` calls, s."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def measure(foot: str, repeats: int, settings: SimSettings | None = None) -> dict:
    """eval_ms, bare_ms, their ratio and the real-time factor of a walk on `foot` (at `settings`,
    default the verify setting)."""
    sim = WalkSimulator(foot, settings)
    ctrl = sim.controls(DEFAULT_GAIT)
    data = mujoco.MjData(sim.model)
    state0 = sim.home_state()
    walk_metrics(sim.walk(DEFAULT_GAIT))  # warm-up
    bare = best_of(lambda: rollout.rollout(sim.model, data, state0[None], ctrl[None]), repeats)
    full = best_of(lambda: walk_metrics(sim.walk(DEFAULT_GAIT)), repeats)
    return {"foot": foot, "eval_ms": full * 1e3, "bare_ms": bare * 1e3, "ratio": full / bare,
            "real_time_factor": sim.settings.duration_s / full, "settings": sim.settings.describe()}


def measure_gyro(repeats: int) -> dict:
    """ms per toed walk of DEFAULT_GAIT open loop and with a gyro stabilizer (gains of the benchmark's gait)."""
    space = GaitSpace(stabilizer="gyro")
    open_loop, closed = WalkSimulator("toed"), WalkSimulator("toed", space=space)
    x = space.widen(DEFAULT_GAIT)
    x[16:] = (-0.015, -0.015, 0.0065, 0.0128)
    walk_metrics(closed.walk(x))  # warm-up
    a = best_of(lambda: walk_metrics(open_loop.walk(DEFAULT_GAIT)), repeats)
    b = best_of(lambda: walk_metrics(closed.walk(x)), repeats)
    return {"open_loop_ms": a * 1e3, "gyro_ms": b * 1e3, "ratio": b / a}


def profile(foot: str, settings: SimSettings) -> dict:
    """Per-step stage times (us), contacts and constraint rows of the default gait under `settings`."""
    sim = WalkSimulator(foot, settings)
    m = sim.model
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
    ctrl = sim.controls(DEFAULT_GAIT)
    ncon, nefc, niter = [], [], []
    start = time.perf_counter()
    for k in range(len(ctrl)):
        d.ctrl[:] = ctrl[k]
        mujoco.mj_step(m, d)
        ncon.append(d.ncon)
        nefc.append(d.nefc)
        niter.append(d.solver_niter[0])
    wall = time.perf_counter() - start
    timers = {}
    for stage in STAGES:
        t = d.timer[getattr(mujoco.mjtTimer, f"mjTIMER_{stage}")]
        timers[stage] = t.duration / max(t.number, 1) * 1e6
    return {"ms_per_walk": wall * 1e3, "contacts": float(np.mean(ncon)), "contacts_max": int(max(ncon)),
            "constraint_rows": float(np.mean(nefc)), "solver_iterations": float(np.mean(niter)), "us_per_step": timers}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--json", action="store_true", help="print one JSON object (toed foot)")
    parser.add_argument("--profile", action="store_true", help="MuJoCo's stage timers per setting and foot")
    parser.add_argument("--gyro", action="store_true", help="open loop against the gyro stabilizer (toed)")
    args = parser.parse_args()
    if args.gyro:
        g = measure_gyro(args.repeats)
        print(f"toed walk: open loop {g['open_loop_ms']:.1f} ms, gyro stabilizer {g['gyro_ms']:.1f} ms, "
              f"ratio {g['ratio']:.3f}")
        return
    if args.profile:
        print(f"{'setting':32} {'foot':5} {'ms/walk':>8} {'contacts':>9} {'rows':>6} {'iters':>6}  us per step: "
              + " ".join(STAGES))
        for name, settings in PROFILE_SETTINGS.items():
            for foot in ("toed", "flat"):
                p = profile(foot, settings)
                stages = " ".join(f"{p['us_per_step'][s]:.1f}" for s in STAGES)
                print(f"{name:32} {foot:5} {p['ms_per_walk']:8.0f} {p['contacts']:5.1f}/{p['contacts_max']:<3} "
                      f"{p['constraint_rows']:6.1f} {p['solver_iterations']:6.2f}  {stages}")
        return
    rows = [measure(foot, args.repeats) for foot in ("toed", "flat")]
    if args.json:
        toed = rows[0]
        print(json.dumps({k: toed[k] for k in ("eval_ms", "bare_ms", "ratio", "real_time_factor", "settings")}))
        return
    print(f"{'foot':6} {'gaitopt walk ms':>16} {'bare rollout ms':>16} {'ratio':>7} {'x real time':>12}")
    for r in rows:
        print(f"{r['foot']:6} {r['eval_ms']:16.1f} {r['bare_ms']:16.1f} {r['ratio']:7.3f} {r['real_time_factor']:12.1f}")
    print(f"setting: {rows[0]['settings']}")
    print("targets: ratio <= 1.1, toed walk >= 20x real time (<= 240 ms) on one core")
    search = measure("toed", args.repeats, SEARCH_SETTINGS)
    print(f"toed walk at the search setting ({search['settings']}): {search['eval_ms']:.1f} ms "
          f"(issue 20: an optimizer's own time per walk at most 20 %, {0.2 * search['eval_ms']:.0f} ms, of this)")


if __name__ == "__main__":
    main()
