"""The 4.8 s walk: whole control sequence first, physics in C through `mujoco.rollout`.

Protocol (paper section 3.1, DESIGN.md section 5): 3 gait cycles (3.6 s) plus 1.2 s to check
stability, sampled every 0.02 s (240 samples). The robot starts in the `home` keyframe
(standing straight, soles on the floor). Metrics compare the last sample with the first:

| paper | field            | meaning                                             |
| ----- | ---------------- | --------------------------------------------------- |
| Z_f   | forward_mm       | whole-body CoM displacement along world x, mm       |
| X_f   | lateral_mm       | CoM displacement along world y (left +), mm         |
| R_f   | yaw_deg          | torso heading change about world z (left +), deg    |
| Y_f   | com_height_mm    | whole-body CoM height above the floor at the end, mm |
| N     | samples          | samples completed before any failure (240 = all)   |

A simulation that diverges (NaN state, or any MuJoCo warning, which makes rollout stop) ends
early: `completed` is False and `samples` is the count reached. It never raises.
"""

from __future__ import annotations

import copy
import math
import time
from dataclasses import dataclass, field, fields, replace

import mujoco
import numpy as np
from mujoco import rollout

from ..gait.functions import LEG_COMMAND_NAMES, WALK_S, leg_commands
from ..robot import load_model, robot_params
from ..robot.mjcf import fixed_pose_deg
from ..robot.parameters import SERVO_TORQUE_LIMIT_NM, SIDES, RobotParams
from . import metrics as m

#: Sampling period of the walk record, s (paper: one step = 0.02 s).
SAMPLE_S = 0.02
#: Samples in a full walk (4.8 s / 0.02 s).
FULL_SAMPLES = round(WALK_S / SAMPLE_S)
#: A foot counts as touching the floor above this normal force, N (about 1 % of body weight).
CONTACT_FORCE_N = 0.15
#: A landing needs this much time in the air before it, s (debounces contact chatter).
MIN_AIR_S = 0.05

_INTEGRATORS = {
    "euler": mujoco.mjtIntegrator.mjINT_EULER,
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
    "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
    "rk4": mujoco.mjtIntegrator.mjINT_RK4,
}
_CONES = {"pyramidal": mujoco.mjtCone.mjCONE_PYRAMIDAL, "elliptic": mujoco.mjtCone.mjCONE_ELLIPTIC}


@dataclass(frozen=True)
class SimSettings:
    """Integrator and contact settings of a walk; defaults chosen by benchmarks/convergence.py.

    RK4 at 1 ms is the default because it is the setting whose metrics stay put when the step is
    halved (docs/convergence.md); Euler and implicitfast still moved yaw by degrees at 0.25 ms.
    """

    #: Integrator time step, s.
    timestep_s: float = 0.001
    integrator: str = "rk4"
    cone: str = "pyramidal"
    #: Sliding friction of sole on floor (MuJoCo takes the larger of the two geoms' values).
    floor_friction: float = 0.8
    #: Constraint solver iterations.
    iterations: int = 50
    #: Joining window of the gait schedule, s (see gait.functions).
    join_s: float = 0.1
    duration_s: float = WALK_S
    sample_s: float = SAMPLE_S

    def __post_init__(self):
        if self.integrator not in _INTEGRATORS:
            raise ValueError(f"integrator: '{self.integrator}' is not one of {', '.join(_INTEGRATORS)}")
        if self.cone not in _CONES:
            raise ValueError(f"cone: '{self.cone}' is not one of {', '.join(_CONES)}")
        if not 1e-5 <= self.timestep_s <= 0.005:
            raise ValueError(f"timestep_s: {self.timestep_s} is outside [1e-05, 0.005] s")
        ratio = self.sample_s / self.timestep_s
        if abs(ratio - round(ratio)) > 1e-6:
            raise ValueError(f"timestep_s: {self.timestep_s} s does not divide the sample period {self.sample_s} s")
        if not 0.0 < self.floor_friction <= 3.0:
            raise ValueError(f"floor_friction: {self.floor_friction} is outside (0, 3]")

    @property
    def steps_per_sample(self) -> int:
        """Physics steps between two samples."""
        return round(self.sample_s / self.timestep_s)

    @property
    def n_samples(self) -> int:
        """Samples in a walk (240 for 4.8 s at 0.02 s)."""
        return round(self.duration_s / self.sample_s)

    def halved(self) -> "SimSettings":
        """The same settings at half the time step."""
        return replace(self, timestep_s=self.timestep_s / 2)


@dataclass
class WalkResult:
    """Outcome of one walk: paper metrics (mm, deg), contact metrics, and sampled trajectories."""

    forward_mm: float
    lateral_mm: float
    yaw_deg: float
    com_height_mm: float
    samples: int
    completed: bool
    #: Horizontal sliding of both feet while in contact, mm (left + right).
    slip_mm: float = 0.0
    slip_left_mm: float = 0.0
    slip_right_mm: float = 0.0
    stance_left_s: float = 0.0
    stance_right_s: float = 0.0
    swing_left_s: float = 0.0
    swing_right_s: float = 0.0
    #: Fraction of the walk with both feet on the floor.
    double_support_fraction: float = 0.0
    #: Landings of either foot after a swing.
    steps: int = 0
    #: Largest leg-servo torque, N*m, and its ratio to the 1.373 N*m limit.
    peak_torque_nm: float = 0.0
    torque_ratio: float = 0.0
    #: Smallest distance of the CoP inside the support polygon over the walk, mm (negative: outside).
    cop_margin_mm: float = float("nan")
    #: Why the walk ended early ("" when it completed).
    failure: str = ""
    wall_s: float = 0.0
    time_s: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    com_mm: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)), repr=False)
    torso_yaw_deg: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    commanded_deg: np.ndarray = field(default_factory=lambda: np.zeros((0, 10)), repr=False)
    measured_deg: np.ndarray = field(default_factory=lambda: np.zeros((0, 10)), repr=False)
    cop_mm: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)), repr=False)
    contact: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), dtype=bool), repr=False)

    def metrics(self) -> dict:
        """Scalar metrics as a plain dict (JSON-ready)."""
        out = {}
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, np.ndarray):
                continue
            out[f.name] = bool(value) if isinstance(value, (bool, np.bool_)) else value
        return out

    def trajectories(self) -> dict[str, np.ndarray]:
        """The sampled trajectories, by name."""
        return {f.name: getattr(self, f.name) for f in fields(self) if isinstance(getattr(self, f.name), np.ndarray)}


@dataclass(frozen=True)
class Perturbation:
    """Changes to the nominal walk: servo delay (s), servo gain scale, lateral push (N for s at t)."""

    servo_delay_s: float = 0.0
    servo_gain_scale: float = 1.0
    floor_friction_scale: float = 1.0
    mass_scale: tuple = ()
    push_n: float = 0.0
    push_start_s: float = 1.5
    push_duration_s: float = 0.1
    design_noise_deg: tuple = ()


def _not_simulated(reason: str) -> WalkResult:
    """The result of a walk that could not start: no sample completed."""
    return WalkResult(forward_mm=0.0, lateral_mm=0.0, yaw_deg=0.0, com_height_mm=0.0, samples=0, completed=False,
                      failure=reason)


class WalkSimulator:
    """Builds the model once and simulates walks of design vectors (Eq. 10, deg)."""

    def __init__(self, foot: str = "toed", settings: SimSettings | None = None, params: RobotParams | None = None):
        self.foot = foot
        self.settings = settings or SimSettings()
        self.params = params or robot_params(foot)
        self.model = load_model(foot, params=params)
        self._apply_settings(self.model, self.settings)
        self.data = mujoco.MjData(self.model)
        self._state_spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        self._leg_actuators = np.array([self.model.actuator(n).id for n in LEG_COMMAND_NAMES])
        self._fixed_ctrl = self._home_ctrl()
        self._qpos_leg = np.array([self.model.jnt_qposadr[self.model.joint(n).id] for n in LEG_COMMAND_NAMES])
        self._leg_dofs = np.array([self.model.jnt_dofadr[self.model.joint(n).id] for n in LEG_COMMAND_NAMES])
        self.initial_state = self._initial_state()
        #: Whole-body CoM height of the nominal robot standing in the `home` pose, mm.
        self.standing_com_height_mm = float(self.data.subtree_com[self.model.body("torso").id, 2] * 1e3)
        self._sensor = {self.model.sensor(i).name: slice(self.model.sensor_adr[i], self.model.sensor_adr[i] + self.model.sensor_dim[i])
                        for i in range(self.model.nsensor)}
        self._leg_torque_sensors = np.concatenate(
            [np.arange(self._sensor[f"torque_{n}"].start, self._sensor[f"torque_{n}"].stop) for n in LEG_COMMAND_NAMES]
        )
        self._nominal_friction = self.model.geom_friction.copy()
        self._nominal_mass = self.model.body_mass.copy()
        self._nominal_inertia = self.model.body_inertia.copy()
        self._nominal_gain = self.model.actuator_gainprm.copy()
        self._nominal_bias = self.model.actuator_biasprm.copy()

    @staticmethod
    def _apply_settings(model: mujoco.MjModel, s: SimSettings) -> None:
        model.opt.timestep = s.timestep_s
        model.opt.integrator = _INTEGRATORS[s.integrator]
        model.opt.cone = _CONES[s.cone]
        model.opt.iterations = s.iterations
        floor = model.geom("floor").id
        model.geom_friction[floor, 0] = s.floor_friction
        for g in range(model.ngeom):
            if model.geom_priority[g] > 0:  # soles: their friction is the contact's friction
                model.geom_friction[g, 0] = s.floor_friction

    def _home_ctrl(self) -> np.ndarray:
        ctrl = np.zeros(self.model.nu)
        for joint, angle in fixed_pose_deg(self.params).items():
            ctrl[self.model.actuator(joint).id] = math.radians(angle)
        return ctrl

    def _initial_state(self) -> np.ndarray:
        mujoco.mj_resetDataKeyframe(self.model, self.data, self.model.key("home").id)
        mujoco.mj_forward(self.model, self.data)
        state = np.empty(mujoco.mj_stateSize(self.model, self._state_spec))
        mujoco.mj_getState(self.model, self.data, state, self._state_spec)
        return state

    @property
    def n_steps(self) -> int:
        """Physics steps in a walk."""
        return self.settings.n_samples * self.settings.steps_per_sample

    def step_times(self) -> np.ndarray:
        """Start time of each physics step, s."""
        return np.arange(self.n_steps) * self.settings.timestep_s

    def commanded_leg_deg(self, x: np.ndarray, t: np.ndarray | None = None) -> np.ndarray:
        """Leg joint commands (len(t), 10), deg, in gait.LEG_COMMAND_NAMES order."""
        return leg_commands(x, self.step_times() if t is None else t, self.settings.join_s)

    def controls(self, x: np.ndarray, servo_delay_s: float = 0.0) -> np.ndarray:
        """Actuator targets for every physics step (n_steps, nu), rad; clipped to the joint ranges."""
        t = self.step_times() - servo_delay_s
        ctrl = np.tile(self._fixed_ctrl, (self.n_steps, 1))
        ctrl[:, self._leg_actuators] = np.radians(self.commanded_leg_deg(x, np.maximum(t, 0.0)))
        lo, hi = self.model.actuator_ctrlrange[:, 0], self.model.actuator_ctrlrange[:, 1]
        return np.clip(ctrl, lo, hi)

    def walk(self, x: np.ndarray, perturbation: Perturbation | None = None) -> WalkResult:
        """Simulate one walk of design vector x (16 numbers, deg)."""
        return self.walk_batch([x], perturbations=None if perturbation is None else [perturbation])[0]

    def simulate(self, ctrl: np.ndarray, perturbation: Perturbation | None = None) -> WalkResult:
        """Simulate a walk from a full actuator sequence (n_steps, nu), rad (e.g. a held pose)."""
        return self._run([ctrl], [perturbation], nthread=0)[0]

    def walk_batch(self, xs, nthread: int = 0, perturbations=None) -> list[WalkResult]:
        """Simulate several walks in one rollout call; `nthread` > 1 spreads them over threads."""
        xs = [np.asarray(x, dtype=float) for x in xs]
        perturbations = perturbations or [None] * len(xs)
        ctrls = []
        for x, p in zip(xs, perturbations):
            if p is not None and p.design_noise_deg:
                x = x + np.asarray(p.design_noise_deg)
            if not np.isfinite(x).all():
                ctrls.append(np.full((self.n_steps, self.model.nu), np.nan))
                continue
            ctrls.append(self.controls(x, 0.0 if p is None else p.servo_delay_s))
        return self._run(ctrls, perturbations, nthread)

    def _run(self, ctrls, perturbations, nthread: int) -> list[WalkResult]:
        start = time.perf_counter()
        finite = [bool(np.isfinite(c).all()) for c in ctrls]
        if not all(finite):  # a non-finite design never reaches the engine
            good = [i for i, ok in enumerate(finite) if ok]
            done = self._run([ctrls[i] for i in good], [perturbations[i] for i in good], nthread) if good else []
            out = [_not_simulated("non-finite design vector") for _ in ctrls]
            for i, r in zip(good, done):
                out[i] = r
            return out
        models = [self.model if p is None else self._perturbed_model(p) for p in perturbations]
        spec = mujoco.mjtState.mjSTATE_CTRL
        if any(p is not None and p.push_n for p in perturbations):
            # Only pushes need per-step external forces: they are a large array, so send them only then.
            spec = spec | mujoco.mjtState.mjSTATE_XFRC_APPLIED
            control = np.stack([np.concatenate([c, self._push(p)], axis=1) for c, p in zip(ctrls, perturbations)])
        else:
            control = np.stack(ctrls)
        datas = [mujoco.MjData(self.model) for _ in range(max(nthread, 1))] if nthread > 1 else self.data
        if nthread > 1:
            with rollout.Rollout(nthread=nthread) as pool:
                state, sensordata = pool.rollout(models, datas, self.initial_state[None], control,
                                                 control_spec=int(spec))
        else:
            state, sensordata = rollout.rollout(models, datas, self.initial_state[None], control,
                                                control_spec=int(spec))
        elapsed = (time.perf_counter() - start) / len(ctrls)
        results = []
        for i in range(len(ctrls)):
            result = self._result(models[i], control[i, :, : self.model.nu], state[i], sensordata[i])
            result.wall_s = elapsed
            results.append(result)
        return results

    def _push(self, p: Perturbation | None) -> np.ndarray:
        """xfrc_applied per step (n_steps, 6 nbody): a lateral force on the torso, N."""
        xfrc = np.zeros((self.n_steps, 6 * self.model.nbody))
        if p is not None and p.push_n:
            t = self.step_times()
            on = (t >= p.push_start_s) & (t < p.push_start_s + p.push_duration_s)
            xfrc[on, 6 * self.model.body("torso").id + 1] = p.push_n
        return xfrc

    def _perturbed_model(self, p: Perturbation) -> mujoco.MjModel:
        model = copy.copy(self.model)
        model.geom_friction[:, 0] = self._nominal_friction[:, 0] * p.floor_friction_scale
        if p.mass_scale:
            scale = np.asarray(p.mass_scale)
            model.body_mass[:] = self._nominal_mass * scale
            model.body_inertia[:] = self._nominal_inertia * scale[:, None]
        model.actuator_gainprm[:, 0] = self._nominal_gain[:, 0] * p.servo_gain_scale
        model.actuator_biasprm[:, 1] = self._nominal_bias[:, 1] * p.servo_gain_scale
        return model

    def _result(self, model, ctrl, state, sensordata) -> WalkResult:
        s = self.settings
        nq = self.model.nq
        times = state[:, 0]
        expected = (np.arange(1, self.n_steps + 1)) * s.timestep_s
        bad = ~np.isfinite(state).all(axis=1) | (np.abs(times - expected) > 0.5 * s.timestep_s)
        first_bad = int(np.argmax(bad)) if bad.any() else self.n_steps
        valid_steps = first_bad
        samples = valid_steps // s.steps_per_sample
        failure = ""
        if first_bad < self.n_steps:
            failure = f"diverged at t = {first_bad * s.timestep_s:.3f} s"

        # Step-level arrays with the initial state prepended (index 0 = t 0).
        sens0 = self._initial_sensordata(model)
        sens = np.vstack([sens0[None], sensordata[:valid_steps]])
        qpos = np.vstack([self.initial_state[1 : 1 + nq][None], state[:valid_steps, 1 : 1 + nq]])
        idx = np.arange(samples + 1) * s.steps_per_sample
        com = sens[:, self._sensor["com"]]
        quat = sens[:, self._sensor["torso_quat"]]
        yaw = np.unwrap(np.radians(m.yaw_deg(quat)))
        end = idx[-1]
        dt = s.timestep_s
        contact = np.zeros((len(sens), 2), dtype=bool)
        forces = np.zeros((len(sens), 2))
        points = np.zeros((len(sens), 2, 2))
        slips = []
        for k, side in enumerate(SIDES):
            c = sens[:, self._sensor[f"{side}_foot_contact"]]
            forces[:, k] = np.abs(c[:, 3])
            points[:, k] = c[:, 4:6]
            contact[:, k] = (c[:, 0] > 0) & (forces[:, k] > CONTACT_FORCE_N)
            # Velocity of the sole material under the foot's centre of pressure: v_site + w x r.
            lever = np.zeros((len(sens), 3))
            lever[:, :2] = points[:, k] - sens[:, self._sensor[f"{side}_foot_pos"]][:, :2]
            lever[:, 2] = -sens[:, self._sensor[f"{side}_foot_pos"]][:, 2]
            vel = sens[:, self._sensor[f"{side}_foot_vel"]] + np.cross(sens[:, self._sensor[f"{side}_foot_angvel"]], lever)
            slips.append(m.sliding_mm(vel[1:, :2], contact[1:, k], dt))
        stance = contact[1:].sum(axis=0) * dt
        duration = valid_steps * dt
        air_steps = max(1, round(MIN_AIR_S / dt))
        steps = sum(m.touchdowns(contact[1:, k], air_steps) for k in range(2))
        torques = np.abs(sens[1:, self._leg_torque_sensors]) if valid_steps else np.zeros((1, 1))
        peak = float(torques.max()) if torques.size else 0.0

        cop = np.full((len(idx), 2), np.nan)
        margins = []
        front = self.params.foot.length_m - self.params.foot.ankle_from_heel_back_m
        for j, i in enumerate(idx):
            on = contact[i]
            if not on.any():
                continue
            cop[j] = m.centre_of_pressure(points[i][on], forces[i][on])
            corners = []
            for k, side in enumerate(SIDES):
                if on[k]:
                    xaxis = sens[i, self._sensor[f"{side}_foot_xaxis"]]
                    sole = sens[i, self._sensor[f"{side}_foot_pos"]][:2]
                    corners.append(m.foot_corners_xy(sole, math.atan2(xaxis[1], xaxis[0]),
                                                     self.params.foot.ankle_from_heel_back_m, front,
                                                     self.params.foot.width_m / 2))
            margins.append(m.support_margin_mm(cop[j], np.vstack(corners)))
        finite_margins = [v for v in margins if np.isfinite(v)]

        commanded = np.degrees(np.vstack([ctrl[:1], ctrl[: max(valid_steps, 1)]])[idx][:, self._leg_actuators])
        measured = np.degrees(qpos[idx][:, self._qpos_leg])
        return WalkResult(
            forward_mm=float((com[end, 0] - com[0, 0]) * 1e3),
            lateral_mm=float((com[end, 1] - com[0, 1]) * 1e3),
            yaw_deg=float(np.degrees(yaw[end] - yaw[0])),
            com_height_mm=float(com[end, 2] * 1e3),
            samples=int(samples),
            completed=bool(samples == s.n_samples),
            slip_mm=float(sum(slips)),
            slip_left_mm=float(slips[0]),
            slip_right_mm=float(slips[1]),
            stance_left_s=float(stance[0]),
            stance_right_s=float(stance[1]),
            swing_left_s=float(duration - stance[0]),
            swing_right_s=float(duration - stance[1]),
            double_support_fraction=float(contact[1:].all(axis=1).mean()) if valid_steps else 0.0,
            steps=int(steps),
            peak_torque_nm=peak,
            torque_ratio=peak / SERVO_TORQUE_LIMIT_NM,
            cop_margin_mm=float(min(finite_margins)) if finite_margins else float("nan"),
            failure=failure,
            time_s=idx * dt,
            com_mm=com[idx] * 1e3,
            torso_yaw_deg=np.degrees(yaw[idx]),
            commanded_deg=commanded,
            measured_deg=measured,
            cop_mm=cop * 1e3,
            contact=contact[idx],
        )

    def _initial_sensordata(self, model: mujoco.MjModel) -> np.ndarray:
        """Sensor values of the initial state under `model` (perturbed masses move the CoM)."""
        if model is self.model and hasattr(self, "_nominal_sens0"):
            return self._nominal_sens0
        mujoco.mj_setState(model, self.data, self.initial_state, self._state_spec)
        mujoco.mj_forward(model, self.data)
        sens0 = self.data.sensordata.copy()
        if model is self.model:
            self._nominal_sens0 = sens0
        return sens0
