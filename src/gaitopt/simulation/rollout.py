"""The 4.8 s walk: whole command sequence first, physics in C through `mujoco.batch.Batch`.

Protocol (paper section 3.1): 3 gait cycles (3.6 s) plus 1.2 s to check
stability, sampled every 0.02 s (240 samples). The robot starts in the `home` keyframe
(standing straight, soles on the floor).

One path simulates every walk (`WalkSimulator.run`): a batch of walks of one model, each with
its own command sequence and, when perturbed, its own model fields (friction, masses, servo gain
and torque limit, written with `Batch.expand`, so no model is rebuilt per walk). A co-designed foot
(gait.space, `codesign = "foot"`) is a walk's own model fields too: the foot's body positions,
inertias, geom sizes and toe-spring stiffness (robot.foot_fields) written into a copy of the one
compiled model, with mj_setConst and the mean inertia that the compiler derives from them, and each
walk runs on its copy (`Batch.set_models`); a perturbation's fields then go on top. The batch steps
in chunks of `CHUNK_SAMPLES` samples and records time, qpos and sensordata after every physics
step; between chunks, walks that have ended leave the batch:

- fallen: the whole-body CoM below `FALL_COM_HEIGHT_M`, or the torso tilted beyond
  `FALL_TILT_DEG` from the vertical, at a sample. N is then the samples completed before the
  fall (the paper's N counts the samples before the simulation fails), and the rest of the
  walk is not simulated.
- diverged: MuJoCo raised a warning (the batch stops that simulation) or the state is not
  finite. N is the samples completed before it.

With a gyro stabilizer (gait.space, `stabilizer = "gyro"`) the batch steps one controller period
(gait.space.STABILIZER_PERIOD_S) at a time and calls the controller (simulation.controllers,
`GyroStabilizer.apply`) before each: the torso gyro reading at the end of the period before (plus
the walk's gyro offset), times the walk's gains, is added to its hip and ankle commands for one
period, starting one servo delay later (clipped to the joint ranges). With step timing
(`stabilizer = "step"` or "gyro+step", `StepTimer.apply`) it reads the feet at the same rate and, when
a swing foot has landed early, writes the rest of the plan that much sooner (before the gyro adds
its part). Heading hold (`stabilizer = "gyro+heading"`, `HeadingHold.apply`) adds its knees' part last.
The trajectory records the commands applied.

The batch's state rows carry the solver's warm start, so a chunked walk is bit-identical to an
unchunked one, and a walk gives the same numbers alone or in a batch, on any thread count.
A gait given as joint frames (gait.frames, `FrameGait`) is a space with an empty design vector: the
same path walks it, and a perturbation's design noise (Eq. 1's coefficients) does not apply to it.

Nothing raises for a bad walk: a non-finite design is a walk of 0 samples.
"""

from __future__ import annotations

import copy
import math
import time

import mujoco
import numpy as np
from mujoco import batch as mjbatch

from ..gait.functions import CYCLE_S, LEG_COMMAND_NAMES, design_error
from ..gait.space import PAPER_SPACE, GaitSpace
from ..robot import load_model, robot_params
from ..robot.foot_fields import FootFields
from ..robot.mjcf import fixed_pose_deg
from ..robot.parameters import FootParams, RobotParams
from .controllers import GyroStabilizer, HeadingHold, StepTimer
from .metrics import tilt_deg
from .names import ModelIndex
from .perturbations import NOMINAL, Perturbation, model_fields, perturbed_controls, push_forces
from .settings import SimSettings, apply_settings, sole_floor_geoms
from .trajectory import Trajectory

#: A walk has fallen when the whole-body CoM is below this height, m (standing: about 0.22 m;
#: the lowest crouch the design bounds allow keeps it above 0.19 m; lying down: under 0.06 m).
FALL_COM_HEIGHT_M = 0.15
#: ... or when the torso leans more than this from the vertical, deg.
FALL_TILT_DEG = 60.0
#: Samples per chunk of the batched rollout (0.24 s): the granularity of early stopping.
CHUNK_SAMPLES = 12

_TIME = int(mujoco.mjtState.mjSTATE_TIME)
#: What the batch records after every physics step (time as a 1-number state vector).
_RECORD = (_TIME, "qpos", "sensordata")
_MODEL_FIELDS = ("geom_friction", "body_mass", "body_inertia", "actuator_gainprm", "actuator_biasprm",
                 "actuator_forcerange")


class WalkSimulator:
    """Builds the model once and simulates walks of design vectors (Eq. 10, deg) or command sequences."""

    def __init__(self, foot: str = "toed", settings: SimSettings | None = None, params: RobotParams | None = None,
                 stop_on_fall: bool = True, space: GaitSpace = PAPER_SPACE):
        self.foot = foot
        #: What a design vector expresses (gait.space): the paper's 16 open-loop coefficients by default.
        self.space = space
        #: Whether a walk that has fallen stops there (False: every walk runs all its steps, for benchmarks).
        self.stop_on_fall = stop_on_fall
        self.settings = settings or SimSettings()
        self.params = params or robot_params(foot)
        self.model = load_model(foot, params=params)
        apply_settings(self.model, self.settings)
        self.index = ModelIndex.of(self.model)
        self._home_key = int(self.model.key("home").id)
        self._fixed_deg = fixed_pose_deg(self.params)
        self._fixed_ctrl = np.zeros(self.model.nu)
        for joint, angle in self._fixed_deg.items():
            self._fixed_ctrl[self.model.actuator(joint).id] = math.radians(angle)
        self._actuator_names = tuple(self.model.actuator(a).name for a in range(self.model.nu))
        self._nominal = {name: getattr(self.model, name).copy() for name in _MODEL_FIELDS}
        self._nominal["sole_geoms"] = np.isin(np.arange(self.model.ngeom), sole_floor_geoms(self.model))
        data = mujoco.MjData(self.model)
        mujoco.mj_resetDataKeyframe(self.model, data, self._home_key)
        mujoco.mj_forward(self.model, data)
        #: Whole-body CoM height of the nominal robot standing in the `home` pose, mm.
        self.standing_com_height_mm = float(data.subtree_com[self.index.torso_body, 2] * 1e3)
        self.total_mass_kg = float(self.model.body_subtreemass[0])
        #: The foot's fields of this model, for the walks of a co-designed foot (None without co-design).
        self.foot_fields = None
        if space.codesign == "foot":
            if not self.params.foot.has_toes:
                raise ValueError(f"codesign: the foot design is of the toed foot, not the {foot} one")
            self.foot_fields = FootFields(self.model, self.params)
        self._foot_models: dict = {}

    def home_state(self) -> np.ndarray:
        """The `home` keyframe as an mjSTATE_FULLPHYSICS vector (the start of every walk)."""
        data = mujoco.MjData(self.model)
        mujoco.mj_resetDataKeyframe(self.model, data, self._home_key)
        spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        state = np.empty(mujoco.mj_stateSize(self.model, spec))
        mujoco.mj_getState(self.model, data, state, spec)
        return state

    @property
    def n_steps(self) -> int:
        """Physics steps in a walk."""
        return self.settings.n_steps

    def step_times(self) -> np.ndarray:
        """Start time of each physics step, s."""
        return np.arange(self.n_steps) * self.settings.timestep_s

    def hold_controls(self, leg_deg: np.ndarray | None = None) -> np.ndarray:
        """Commands that hold one pose for a whole walk (n_steps, nu), rad; legs straight by default."""
        ctrl = np.tile(self._fixed_ctrl, (self.n_steps, 1))
        if leg_deg is not None:
            ctrl[:, self.index.leg_actuators] = np.radians(leg_deg)
        return ctrl

    def controls(self, x: np.ndarray, servo_delay_s: float = 0.0, space=None, design_noise_deg=()) -> np.ndarray:
        """Servo commands for every physics step (n_steps, nu), rad; clipped to the joint ranges.

        A delay shifts the command time: the servo acts on what was sent `servo_delay_s` (plus the
        servo model's own `delay_s`) earlier. With a command period T (`SimSettings.command_period_s`),
        the command of frame k = floor(t / T) is the gait's value at k T + T / 2 (at k T for a
        gait whose `command_sample` is "start": joint frames, gait.frames), held for T s.
        `space`: the gait source of x, this simulator's own by default (a joint-frames gait walked
        by a simulator of the paper's space, as zmp.commands does). `design_noise_deg`: an error on Eq. 1's 16
        coefficients, deg, for a space that takes it on its commands (`design_noise_on`, gait.functions.design_error).
        """
        space = space or self.space
        t = np.maximum(self.step_times() - servo_delay_s - self.params.servo.delay_s, 0.0)
        period = self.settings.command_period_s
        if period > 0.0:
            t = (np.floor(t / period + 1e-9) + (0.0 if space.command_sample == "start" else 0.5)) * period
        deg = space.joint_commands_deg(np.asarray(x, dtype=float), t, self.settings.join_s, self._actuator_names,
                                       self._fixed_deg, foot=self.foot)
        if len(design_noise_deg) and space.design_noise_on == "commands":
            error = design_error(np.asarray(design_noise_deg, dtype=float), t, self.settings.join_s, space.cycle_s(x))
            legs = [self._actuator_names.index(name) for name in LEG_COMMAND_NAMES]
            deg[:, legs] += error
        return self._clip(np.radians(deg))

    def _clip(self, ctrl: np.ndarray) -> np.ndarray:
        return np.clip(ctrl, self.model.actuator_ctrlrange[:, 0], self.model.actuator_ctrlrange[:, 1])

    def walk(self, x: np.ndarray, perturbation: Perturbation | None = None) -> Trajectory:
        """Simulate one walk of design vector x (Eq. 10's 16 numbers, deg, widened by `space`)."""
        return self.walk_batch([x], perturbations=[perturbation])[0]

    def walk_batch(self, xs, nthread: int = 0, perturbations=None) -> list[Trajectory]:
        """Simulate several walks in one batch; `nthread` > 1 spreads them over threads."""
        xs = [np.asarray(x, dtype=float) for x in xs]
        perturbations = [p or NOMINAL for p in (perturbations or [None] * len(xs))]
        ctrls, feet, failures = [], [], {}
        space = self.space
        for i, (x, p) in enumerate(zip(xs, perturbations)):
            x = space.check(x)
            feet.append(None)
            if p.design_noise_deg and space.design_noise_on == "coefficients":  # the servo-angle error of Eq. 10's 16
                x = x.copy()
                x[: len(p.design_noise_deg)] += np.asarray(p.design_noise_deg)
            if not np.isfinite(x).all():
                ctrls.append(None)
                continue
            try:
                feet[-1] = space.foot_params(x)
                ctrl = self.controls(x, p.servo_delay_s, design_noise_deg=p.design_noise_deg)
            except (ValueError, RuntimeError) as exc:  # a foot outside what it can be, a walk the engine cannot plan
                ctrls.append(None)  # (errors.InputError): not simulated, like a non-finite design
                failures[i] = str(exc)
                continue
            ctrls.append(self._clip(perturbed_controls(ctrl, p)))
        if self.foot_fields is None:
            return self.run(ctrls, perturbations, nthread, xs, failures=failures)
        return self.run(ctrls, perturbations, nthread, xs, feet=feet, failures=failures)

    def foot_model(self, foot: FootParams) -> mujoco.MjModel:
        """This simulator's model with a co-designed foot of its structure: a copy with the foot's fields,
        mj_setConst run and the mean inertia set as the compiler sets it (the mean of dof_M0). Kept per foot."""
        if foot not in self._foot_models:
            if len(self._foot_models) >= 256:
                self._foot_models.clear()
            model = self.foot_fields.apply(copy.copy(self.model), foot)
            model.stat.meaninertia = float(np.mean(model.dof_M0))
            self._foot_models[foot] = model
        return self._foot_models[foot]

    def _walk_models(self, feet, perturbations) -> list[mujoco.MjModel]:
        """One model per walk: its foot's (the nominal foot where it has none), a perturbation's fields on a copy."""
        out = []
        data = None
        for foot, p in zip(feet, perturbations):
            model = self.foot_model(foot or self.params.foot)
            if p.changes_model:
                base = {**self._nominal, "body_mass": model.body_mass.copy(), "body_inertia": model.body_inertia.copy()}
                model = copy.copy(model)
                for name, value in model_fields(p, base).items():
                    getattr(model, name)[...] = value
                if data is None:
                    data = mujoco.MjData(model)
                mujoco.mj_setConst(model, data)  # as Batch.set_const does for expanded fields
            out.append(model)
        return out

    def simulate(self, ctrl: np.ndarray, perturbation: Perturbation | None = None) -> Trajectory:
        """Simulate a walk from a full command sequence (n_steps, nu), rad (e.g. a held pose)."""
        p = perturbation or NOMINAL
        return self.run([self._clip(perturbed_controls(np.asarray(ctrl, dtype=float), p))], [p], 0)[0]

    def run(self, ctrls, perturbations, nthread: int = 0, xs=None, feet=None, failures=None) -> list[Trajectory]:
        """Roll out command sequences (each (n_steps, nu) rad, or None for "not simulated").

        `feet`: a co-designed foot per walk (FootParams, or None for the model's own), when the
        simulator's space designs the foot; `failures`: why a walk at an index was not simulated.
        """
        start = time.perf_counter()
        n = len(ctrls)
        if n == 0:
            return []
        xs = xs if xs is not None else [np.zeros(0)] * n
        ok = [c is not None and c.shape == (self.n_steps, self.model.nu) and np.isfinite(c).all() for c in ctrls]
        b = mjbatch.Batch(self.model, nsim=n, nthread=max(int(nthread), 1))
        walk_feet = [self.params.foot] * n
        walk_mass = [self.total_mass_kg] * n
        if feet is not None:
            models = self._walk_models(feet, perturbations)
            b.set_models(models)
            walk_feet = [f or self.params.foot for f in feet]
            walk_mass = [float(self.foot_model(f).body_subtreemass[0]) for f in walk_feet]
        elif any(p.changes_model for p in perturbations):
            per_sim = [model_fields(p, self._nominal) for p in perturbations]
            for name in _MODEL_FIELDS:
                values = b.expand(name)
                for i in range(n):
                    values[i] = per_sim[i][name]
            b.set_const()
        # Bound before the reset, so that the reset's forward pass fills the derived fields (t = 0).
        bound = {_TIME: b.bind("time"), "qpos": b.bind("qpos"), "sensordata": b.bind("sensordata")}
        b.reset(keyframe=np.full(n, self._home_key))
        records = {name: [array.copy().reshape(n, 1, -1)] for name, array in bound.items()}
        controls = self._control_rows(ctrls, ok, perturbations)
        spec = mujoco.mjtState.mjSTATE_CTRL
        if controls.shape[2] > self.model.nu:
            spec = spec | mujoco.mjtState.mjSTATE_XFRC_APPLIED
        s = self.settings
        delay_s = self.params.servo.delay_s
        controllers = [c for c in (
            StepTimer.for_batch(self.space, xs, ok, perturbations, delay_s, s.timestep_s, self.index, self.model,
                                self._home_key, controls, self.n_steps),
            GyroStabilizer.for_batch(self.space, xs, ok, perturbations, delay_s, s.timestep_s, self.index,
                                     self.model.actuator_ctrlrange, self.n_steps),
            HeadingHold.for_batch(self.space, xs, ok, perturbations, delay_s, s.timestep_s, self.index,
                                  self.model.actuator_ctrlrange, self.n_steps)) if c is not None]
        chunk_steps = CHUNK_SAMPLES * s.steps_per_sample
        if controllers:
            chunk_steps = min(c.steps_per_period(s.timestep_s) for c in controllers)
        end_row = np.zeros(n, dtype=int)
        samples = np.zeros(n, dtype=int)
        failure = [(failures or {}).get(i, "non-finite design vector") if not good else "" for i, good in enumerate(ok)]
        alive = np.array([i for i in range(n) if ok[i]], dtype=int)
        step = 0
        while len(alive) and step < self.n_steps:
            k = min(chunk_steps, self.n_steps - step)
            for controller in controllers:  # step timing writes a period's rows, then the gyro and heading hold add
                controller.apply(controls, alive, step, k, records["sensordata"][-1][alive, -1])
            out = b.rollout(k, controls[alive, step : step + k], control_spec=int(spec), record=_RECORD, ids=alive)
            for name in _RECORD:
                full = np.zeros((n, k) + out[name].shape[2:])
                full[alive] = out[name]
                records[name].append(full)
            still = []
            for j, i in enumerate(alive):
                last, why = self._chunk_end(out[_TIME][j, :, 0], out["qpos"][j], out["sensordata"][j], step)
                if last is None:
                    still.append(i)
                    continue
                end_row[i], failure[i] = last, why
                samples[i] = last // s.steps_per_sample
            step += k
            alive = np.array(still, dtype=int)
        for i in alive:
            end_row[i], samples[i] = self.n_steps, s.n_samples
        arrays = {name: np.concatenate(parts, axis=1) for name, parts in records.items()}
        elapsed = (time.perf_counter() - start) / max(n, 1)
        out = []
        for i in range(n):
            rows = int(end_row[i]) + 1
            applied = controls[i, :, : self.model.nu]
            ctrl = np.vstack([applied, applied[-1:]])[:rows] if ok[i] else np.tile(self._fixed_ctrl, (rows, 1))
            out.append(self.trajectory(arrays[_TIME][i, :rows, 0], arrays["qpos"][i, :rows], ctrl,
                                       arrays["sensordata"][i, :rows], int(samples[i]), failure[i], xs[i],
                                       walk_mass[i], elapsed, walk_feet[i]))
        return out

    def trajectory(self, time_s, qpos, ctrl, sensordata, samples: int, failure: str, x, total_mass_kg: float,
                   wall_s: float = 0.0, foot_params: FootParams | None = None) -> Trajectory:
        """A walk of this simulator from its records (rows of time s, qpos, ctrl rad, sensordata): what `run`
        returns, and a walk kept on disk read back (storage.walk_file). `foot_params`: the walk's foot, by
        default the one x designs (gait.space.foot_params), else the model's own."""
        x = np.asarray(x, dtype=float)
        if foot_params is None:
            foot_params = self.space.foot_params(x) or self.params.foot
        return Trajectory(foot=self.foot, settings=self.settings, index=self.index, foot_params=foot_params,
                          time_s=time_s, qpos=qpos, ctrl=ctrl, sensordata=sensordata, samples=samples,
                          failure=failure, total_mass_kg=total_mass_kg, x=x, wall_s=wall_s,
                          servo_params=self.params.servo,
                          cycle_s=self.space.cycle_s(x) if len(x) == self.space.dim else CYCLE_S)

    def _control_rows(self, ctrls, ok, perturbations) -> np.ndarray:
        """(n, n_steps, ncontrol) rows for the batch: commands, and pushes when any walk has one."""
        base = np.stack([c if good else np.tile(self._fixed_ctrl, (self.n_steps, 1)) for c, good in zip(ctrls, ok)])
        if not any(p.push_n or p.push_yaw_nm for p in perturbations):
            return base
        pushes = np.stack([push_forces(p, self.step_times(), self.model.nbody, self.index.torso_body)
                           for p in perturbations])
        return np.concatenate([base, pushes], axis=2)

    def _chunk_end(self, times: np.ndarray, qpos: np.ndarray, sensordata: np.ndarray, first_step: int):
        """(last valid row, reason) if the walk ended in this chunk, else (None, "")."""
        s = self.settings
        k = len(times)
        expected = (first_step + 1 + np.arange(k)) * s.timestep_s
        bad = ~np.isfinite(qpos).all(axis=1) | (np.abs(times - expected) > 0.5 * s.timestep_s)
        if bad.any():
            j = int(np.argmax(bad))
            row = first_step + j  # rows are 1-based after t = 0: row first_step + j is the last good
            return (row // s.steps_per_sample) * s.steps_per_sample, f"diverged at t = {row * s.timestep_s:.3f} s"
        # Fall check at the samples that end inside this chunk.
        rows = np.arange(first_step + 1, first_step + k + 1)
        at_sample = rows % s.steps_per_sample == 0
        com_z = self.index.columns(sensordata, "com")[:, 2]
        tilt = tilt_deg(self.index.columns(sensordata, "torso_quat"))
        fallen = at_sample & ((com_z < FALL_COM_HEIGHT_M) | (tilt > FALL_TILT_DEG))
        if fallen.any() and self.stop_on_fall:
            row = int(rows[np.argmax(fallen)])
            why = "fell: CoM low" if com_z[np.argmax(fallen)] < FALL_COM_HEIGHT_M else "fell: torso tilted"
            return row, f"{why} at t = {row * s.timestep_s:.2f} s"
        return None, ""
