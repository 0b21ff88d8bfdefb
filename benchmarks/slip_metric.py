"""Is `slip_mm` a property of the floor or of the metric? Two measures of one walk, on three feet.

Issue 21: the walking default's gaits hold more often on a shorter foot, with less `slip_mm`
(BENCHMARKS.md, "The other foot variables, walked"). `slip_mm` (simulation.metrics) moves the heel
plate's velocity to the foot's centre of pressure as a rigid body and adds the twist over the
outline's radius of gyration, both of which grow with the foot's length. This script walks the same
gait on the paper's foot, on a 100 mm foot (heel ratio 0.72) and on an 88 mm foot (toes 20 mm), and
measures each walk twice: `slip_mm` from its trajectory, and the contact points' own slip, the
normal-force-weighted horizontal speed of the material point of each foot body at each of its sole
geoms' floor contacts (simulation.settings.sole_floor_geoms), integrated over the walk (a physics
step at a time, MuJoCo's mj_contactForce and mj_objectVelocity). A difference between feet that
both measures show is the floor's.

    python benchmarks/slip_metric.py [--rows runs/bench-robust/rows.json] [--seeds 1 2]
"""

from __future__ import annotations

import argparse
import dataclasses
import json

import mujoco
import numpy as np

from gaitopt.config import load_config
from gaitopt.robot.foot_design import FOOT_NEUTRAL, FOOT_VARIABLE_NAMES, foot_params
from gaitopt.robot.model import robot_params
from gaitopt.robot.parameters import SIDES
from gaitopt.simulation.metrics import walk_metrics
from gaitopt.simulation.rollout import WalkSimulator
from gaitopt.simulation.settings import sole_floor_geoms

#: The feet compared: the paper's, and the two shorter ones of the sweep (one variable each).
FEET = {"paper": {}, "heel ratio 0.72": {"heel_ratio": 0.72}, "toes 20 mm": {"toe_length_m": 0.020}}
#: A foot's contacts count in a step when their normal forces sum above this, N.
MIN_FORCE_N = 0.5


def sole_sides(model: mujoco.MjModel) -> dict[int, int]:
    """Each sole geom (simulation.settings.sole_floor_geoms, the floor left out) -> 0 on the left foot,
    1 on the right (robot.parameters.SIDES, the prefix of the geom's name)."""
    sides = {}
    for g in sole_floor_geoms(model)[1:]:
        name = model.geom(g).name
        side = [i for i, s in enumerate(SIDES) if name.startswith(f"{s}_")]
        if len(side) != 1:
            raise SystemExit(f"sole geom '{name}': its name names no side of {SIDES}")
        sides[g] = side[0]
    return sides


def contact_point_slip_mm(sim: WalkSimulator, x: np.ndarray) -> float:
    """Both feet's contact-point slip over the nominal walk of x, mm (see the module docstring)."""
    model = sim.model
    data = mujoco.MjData(model)
    mujoco.mj_setState(model, data, sim.home_state(), mujoco.mjtState.mjSTATE_FULLPHYSICS)
    mujoco.mj_forward(model, data)
    floor = model.geom("floor").id
    sole = sole_sides(model)
    force6, vel6 = np.zeros(6), np.zeros(6)
    slip_m = 0.0
    for ctrl in sim.controls(x):
        data.ctrl[:] = ctrl
        mujoco.mj_step(model, data)
        speed_force, force = np.zeros(2), np.zeros(2)
        for c in range(data.ncon):
            contact = data.contact[c]
            geom = contact.geom2 if contact.geom1 == floor else contact.geom1 if contact.geom2 == floor else -1
            if geom not in sole:
                continue
            body, side = model.geom_bodyid[geom], sole[geom]
            mujoco.mj_contactForce(model, data, c, force6)
            mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_BODY, body, vel6, 0)
            point_vel = vel6[3:] + np.cross(vel6[:3], contact.pos - data.xpos[body])
            speed_force[side] += abs(force6[0]) * np.hypot(point_vel[0], point_vel[1])
            force[side] += abs(force6[0])
        touching = force > MIN_FORCE_N
        slip_m += float(np.sum(speed_force[touching] / force[touching])) * model.opt.timestep
        if not np.isfinite(data.qpos).all():
            break
    return slip_m * 1e3


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rows", default="runs/bench-robust/rows.json", help="benchmarks/robust.py's cache")
    p.add_argument("--seeds", type=int, nargs="+", default=[1, 2])
    args = p.parse_args()
    rows = json.loads(open(args.rows).read())
    settings = load_config(None, {}).problem("verify").settings
    print("| seed | foot | length, mm | nominal Z_f, mm | slip_mm | contact-point slip, mm |")
    print("| --- | --- | --- | --- | --- | --- |")
    for seed in args.seeds:
        x = np.asarray(rows[f"walking-b600-s{seed}-d50"]["x"], dtype=float)
        for name, change in FEET.items():
            values = {**dict(zip(FOOT_VARIABLE_NAMES, FOOT_NEUTRAL)), **change}
            params = dataclasses.replace(robot_params("toed"), foot=foot_params([values[n] for n in FOOT_VARIABLE_NAMES]))
            sim = WalkSimulator("toed", settings=settings, params=params)
            m = walk_metrics(sim.walk(x))
            print(f"| {seed} | {name} | {params.foot.length_m * 1e3:.0f} | {m['forward_mm']:.1f} | {m['slip_mm']:.1f} "
                  f"| {contact_point_slip_mm(sim, x):.1f} |", flush=True)


if __name__ == "__main__":
    main()
