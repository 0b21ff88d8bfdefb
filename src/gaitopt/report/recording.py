"""A walk recorded at every physics step, for figures, video and replay (m, s, N).

`record_walk` replays a design with plain `mujoco.mj_step` from the simulator's initial state and
its control sequence, the same model and the same steps `WalkSimulator.walk` sends to
`mujoco.rollout`, so the motion is the one the optimizer scored. Besides the joint positions it
keeps what the sampled `WalkResult` does not: contact forces and the centre of pressure at every
step, each foot's sole position and heading (for the support polygon).

Centre of pressure: CoP = sum(f_n * p) / sum(f_n) over the floor contacts of both feet, f_n the
normal force from `mujoco.mj_contactForce`, p the contact point. On flat ground it is the ZMP.
After `mj_step`, contacts, forces and positions-derived quantities belong to the state at the
start of that step, so each row pairs them with the joint positions of that same state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from ..gait import LEG_COMMAND_NAMES
from ..robot.parameters import SIDES
from ..simulation import SimSettings, WalkResult, WalkSimulator
from ..simulation import metrics as walk_metrics
from ..simulation.walk import CONTACT_FORCE_N


@dataclass
class Recording:
    """One walk, a row per physics step including t = 0: positions in m, forces in N, angles in rad."""

    foot: str
    x: np.ndarray
    #: Physics time step, s.
    dt_s: float
    #: Time of each row, s (n_steps + 1 rows when the walk completed).
    time_s: np.ndarray
    #: Generalized positions (rows, nq).
    qpos: np.ndarray
    #: Whole-body CoM, world m (rows, 3).
    com_m: np.ndarray
    #: Normal force of the floor on each foot (rows, 2: left, right), N.
    foot_force_n: np.ndarray
    #: Whether each foot touches the floor (force above CONTACT_FORCE_N) (rows, 2).
    contact: np.ndarray
    #: Centre of pressure of both feet together, world xy m (rows, 2); NaN when no foot touches.
    cop_m: np.ndarray
    #: Sole point of each foot, world xy m (rows, 2 feet, 2).
    sole_xy_m: np.ndarray
    #: Heading of each foot about world z (rows, 2), rad.
    foot_heading_rad: np.ndarray
    #: Signed distance of the CoP inside the support polygon (rows,), mm; NaN when no foot touches.
    cop_margin_mm: np.ndarray
    #: Foot outline around the sole point: back, front, half width, m.
    foot_outline_m: tuple
    #: Leg joint targets sent to the servos (rows, 10), deg, columns in gait.LEG_COMMAND_NAMES order.
    leg_commanded_deg: np.ndarray
    #: Leg joint angles reached (rows, 10), deg, same columns.
    leg_measured_deg: np.ndarray
    #: Mass of the whole robot, kg.
    total_mass_kg: float
    #: The same walk as `WalkSimulator.walk` measures it (sampled every 0.02 s).
    result: WalkResult
    #: Physics steps recorded after t = 0 (the walk's steps unless it diverged).
    valid_steps: int = 0
    settings: SimSettings = field(default_factory=SimSettings)

    @property
    def duration_s(self) -> float:
        """Length of the recorded motion, s."""
        return float(self.time_s[-1])

    def index_at(self, t_s: float) -> int:
        """Row nearest to time t, s (clamped to the recording)."""
        return int(min(max(round(t_s / self.dt_s), 0), len(self.time_s) - 1))

    def support_polygons(self, row: int) -> list[np.ndarray]:
        """Outline corners (4, 2) world xy m of each foot touching the floor at a row."""
        back, front, half = self.foot_outline_m
        return [walk_metrics.foot_corners_xy(self.sole_xy_m[row, k], self.foot_heading_rad[row, k], back, front, half)
                for k in range(2) if self.contact[row, k]]


def _foot_of_geom(model: mujoco.MjModel) -> np.ndarray:
    """Per geom: 0 for the left foot's subtree, 1 for the right, -1 otherwise."""
    roots = {model.body(f"{side}_foot").id: k for k, side in enumerate(SIDES)}
    out = np.full(model.ngeom, -1, dtype=int)
    for g in range(model.ngeom):
        b = int(model.geom_bodyid[g])
        while b > 0:
            if b in roots:
                out[g] = roots[b]
                break
            b = int(model.body_parentid[b])
    return out


def record_walk(x, foot: str = "toed", settings: SimSettings | None = None,
                simulator: WalkSimulator | None = None) -> Recording:
    """Simulate design x (16 numbers, deg) step by step and keep every step's pose and contacts."""
    sim = simulator or WalkSimulator(foot, settings)
    x = np.asarray(x, dtype=float)
    result = sim.walk(x)
    model = sim.model
    data = mujoco.MjData(model)
    mujoco.mj_setState(model, data, sim.initial_state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    ctrl = sim.controls(x)
    n = len(ctrl)
    floor = model.geom("floor").id
    geom_foot = _foot_of_geom(model)
    torso = model.body("torso").id
    sole_sites = [model.site(f"{side}_sole").id for side in SIDES]
    rows = n + 1
    qpos = np.full((rows, model.nq), np.nan)
    com = np.full((rows, 3), np.nan)
    force = np.zeros((rows, 2))
    cop = np.full((rows, 2), np.nan)
    sole = np.full((rows, 2, 2), np.nan)
    heading = np.full((rows, 2), np.nan)
    f6 = np.zeros(6)

    def measure(row: int) -> None:
        com[row] = data.subtree_com[torso]
        for k, site in enumerate(sole_sites):
            sole[row, k] = data.site_xpos[site, :2]
            xaxis = data.site_xmat[site].reshape(3, 3)[:, 0]
            heading[row, k] = math.atan2(xaxis[1], xaxis[0])
        total = 0.0
        moment = np.zeros(2)
        for i in range(data.ncon):
            c = data.contact[i]
            g1, g2 = int(c.geom[0]), int(c.geom[1])
            if floor not in (g1, g2):
                continue
            side = geom_foot[g2 if g1 == floor else g1]
            if side < 0:
                continue
            mujoco.mj_contactForce(model, data, i, f6)
            fn = abs(f6[0])
            force[row, side] += fn
            total += fn
            moment += fn * c.pos[:2]
        if total > 0.0:
            cop[row] = moment / total

    dt = float(model.opt.timestep)
    rows = n + 1
    for k in range(n):
        qpos[k] = data.qpos
        data.ctrl[:] = ctrl[k]
        mujoco.mj_step(model, data)
        # A diverging step makes MuJoCo warn and reset the state (time back to 0), as rollout stops there.
        if not (np.isfinite(data.qpos).all() and abs(data.time - (k + 1) * dt) < 0.5 * dt):
            rows = k
            break
        measure(k)  # contacts, forces and kinematics of the state at the start of step k
    if rows == n + 1:
        qpos[n] = data.qpos
        mujoco.mj_forward(model, data)
        measure(n)
    rows = max(rows, 1)
    qpos, com, force, cop, sole, heading = (a[:rows] for a in (qpos, com, force, cop, sole, heading))
    contact = force > CONTACT_FORCE_N
    cop[~contact.any(axis=1)] = np.nan
    p = sim.params.foot
    outline = (p.ankle_from_heel_back_m, p.length_m - p.ankle_from_heel_back_m, p.width_m / 2)
    leg_qpos = [model.jnt_qposadr[model.joint(name).id] for name in LEG_COMMAND_NAMES]
    leg_act = [model.actuator(name).id for name in LEG_COMMAND_NAMES]
    commanded = np.degrees(ctrl[np.minimum(np.arange(rows), n - 1)][:, leg_act])
    rec = Recording(foot=sim.foot, x=x, dt_s=dt, time_s=np.arange(rows) * dt,
                    qpos=qpos, com_m=com, foot_force_n=force, contact=contact, cop_m=cop, sole_xy_m=sole,
                    foot_heading_rad=heading, cop_margin_mm=np.full(rows, np.nan), foot_outline_m=outline,
                    leg_commanded_deg=commanded, leg_measured_deg=np.degrees(qpos[:, leg_qpos]),
                    total_mass_kg=float(model.body_subtreemass[0]),
                    result=result, valid_steps=rows - 1, settings=sim.settings)
    for row in np.flatnonzero(contact.any(axis=1)):
        rec.cop_margin_mm[row] = walk_metrics.support_margin_mm(cop[row], np.vstack(rec.support_polygons(row)))
    return rec
