"""Feedback controllers the rollout calls once per controller period (simulation.rollout).

`GyroStabilizer` is the gyro stabilizer of a widened gait (gait.space, `stabilizer = "gyro"`):
every `STABILIZER_PERIOD_S` (10 ms) it reads the torso gyro at the end of the period before (plus
each walk's gyro offset), multiplies the roll and pitch rates by the walk's four gains (s, i.e.
deg of joint per deg/s of rate) and adds the result to the hip and ankle commands of one period,
starting one servo delay later (the walk's perturbation delay plus the servo model's `delay_s`),
clipped to the joint ranges.

`StepTimer` is step timing (`stabilizer = "step"`, or "gyro+step" with the gyro): the walk's plan of
steps is read from its commands (each sole's height by forward kinematics, the torso held at home),
and when a swing foot touches the floor in the second half of its planned swing, the commands skip
ahead to that step's planned touchdown: the robot goes on with the next step instead of driving the
landed foot on through the rest of its swing (the phase reset of CPG and walk-engine controllers,
here on a fixed plan). A late foot is not waited for. It reads the feet every `STABILIZER_PERIOD_S`
and its change reaches the servos one servo delay later, as the gyro's does; it needs a contact
switch or force sensor under each foot, which a stock KHR-3HV lacks.

`HeadingHold` is heading hold (`stabilizer = "gyro+heading"`): a robot without a hip yaw joint cannot
turn its feet, but it turns when one knee bends more than the other (a 1 deg trim on one knee turns
a walk engine's walk by 4-6 deg), so heading hold integrates the gyro's yaw rate into the heading
turned since the walk began and moves the knees apart by the walk's gain times it. The gyro's offset
is taken out as a robot does before it walks: the readings of the first `CALIBRATION_S` (the robot
crouching in place, hardly turning) are averaged and that average is subtracted from every later one.

A controller holds what it needs for a batch of walks, built once per batch (`for_batch`), and
has one method the rollout calls before each period: `apply(controls, alive, step, k, sensordata)`,
which writes its correction into the command rows in place. With both, step timing writes a
period's rows first and the gyro adds its correction to them.
"""

from __future__ import annotations

import mujoco
import numpy as np

from ..gait.space import STABILIZER_PERIOD_S, GaitSpace, has_gyro, has_heading, has_step_timing
from ..robot.parameters import SIDES
from .names import ModelIndex

#: A foot is planned in its swing while its sole is at least this much higher than the other's, m.
SWING_LIFT_M = 0.003
#: A swing foot touches down when the floor pushes it with more than this, N (the robot weighs about 15 N).
TOUCHDOWN_FORCE_N = 1.0
#: The share of a planned swing after which a contact counts as its touchdown (before it: the lift-off).
EARLY_TOUCHDOWN_SHARE = 0.5
#: Heading hold averages the gyro's yaw rate over the walk's first this many seconds as its offset, s
#: (within the crouch from `home`: the walk engine's default walk turned by 0.00 deg in it, and by at most
#: 0.07 deg on four of verify's draws, at the search setting).
CALIBRATION_S = 0.2


def delay_steps(perturbations, servo_delay_s: float, timestep_s: float) -> list[int]:
    """Physics steps from a reading to the first command row it reaches, per walk: its perturbation's
    `servo_delay_s` plus the servo model's `servo_delay_s`, s, over the timestep."""
    return [round((p.servo_delay_s + servo_delay_s) / timestep_s) for p in perturbations]


class PeriodicController:
    """What the three controllers share: they run every `period_s` (gait.space.STABILIZER_PERIOD_S)."""

    period_s = STABILIZER_PERIOD_S

    @classmethod
    def steps_per_period(cls, timestep_s: float) -> int:
        """Physics steps in one controller period (at least one)."""
        return max(1, round(cls.period_s / timestep_s))


def planned_swings(model: mujoco.MjModel, home_key: int, index: ModelIndex, commands_rad: np.ndarray,
                   every: int) -> list[tuple[int, int, int]]:
    """The swings a command sequence (n_steps, nu) rad plans: (side, first row, touchdown row), side 0
    left and 1 right (robot.parameters.SIDES), in order. Each sole's height comes from the forward
    kinematics of the commands every `every` rows, the torso held at the `home` keyframe's pose."""
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, home_key)
    soles = [model.site(f"{side}_sole").id for side in SIDES]
    rows = np.arange(0, len(commands_rad), max(int(every), 1))
    lift = np.empty(len(rows))
    for j, row in enumerate(rows):
        data.qpos[index.actuator_qpos] = commands_rad[row]
        mujoco.mj_kinematics(model, data)
        lift[j] = data.site_xpos[soles[0], 2] - data.site_xpos[soles[1], 2]  # left above right, m
    swings = []
    for side, swinging in ((0, lift > SWING_LIFT_M), (1, lift < -SWING_LIFT_M)):
        edges = np.flatnonzero(np.diff(np.concatenate([[0], swinging.astype(int), [0]])))
        for first, end in zip(edges[::2], edges[1::2]):
            swings.append((side, int(rows[first]), int(min(rows[end - 1] + every, len(commands_rad)))))
    return sorted(swings, key=lambda s: s[1])


class StepTimer(PeriodicController):
    """Step timing: a swing foot that lands in the second half of its planned swing moves the walk on to
    that step's planned touchdown (see the module docstring).

    `nominal` (n, n_steps, nu) rad: each walk's commands as planned; `swings`: each walk's planned swings
    (planned_swings); `delay_steps` (n,): physics steps from a reading to the first command row it
    reaches. `shift_steps` (n,): how far ahead of the clock each walk's plan runs now, physics steps;
    `resets` (n,): how many touchdowns moved it.
    """

    def __init__(self, index: ModelIndex, nominal: np.ndarray, swings: list, delay_steps, n_steps: int):
        self.index = index
        self.nominal = nominal
        self.swings = swings
        self.delay_steps = [int(d) for d in delay_steps]
        self.n_steps = int(n_steps)
        self.nu = nominal.shape[2]
        self.shift_steps = np.zeros(len(swings), dtype=int)
        self.resets = np.zeros(len(swings), dtype=int)

    @classmethod
    def for_batch(cls, space: GaitSpace, xs, ok, perturbations, servo_delay_s: float, timestep_s: float,
                  index: ModelIndex, model: mujoco.MjModel, home_key: int, controls: np.ndarray,
                  n_steps: int) -> "StepTimer | None":
        """The step timer of a batch (`controls` its command rows, before any controller wrote them), or None
        when the space does not time its steps or no walk has a design of its size. A walk without a
        design (a command sequence walked directly) plans no swings and is left as it is."""
        if not has_step_timing(space.stabilizer) or xs is None or not any(len(x) == space.dim for x in xs):
            return None
        nu = model.nu
        nominal = controls[:, :, :nu].copy()
        every = cls.steps_per_period(timestep_s)
        swings = [planned_swings(model, home_key, index, nominal[i], every) if good and len(x) == space.dim else []
                  for i, (x, good) in enumerate(zip(xs, ok))]
        delays = delay_steps(perturbations, servo_delay_s, timestep_s)
        return cls(index, nominal, swings, delays, n_steps)

    def apply(self, controls: np.ndarray, alive: np.ndarray, step: int, k: int, sensordata_now: np.ndarray) -> None:
        """Read the feet at `step`; move a walk's plan on when its swing foot has landed early, and write the
        plan's rows, as far ahead as it now runs, into the k command rows that the reading reaches."""
        force_n = np.abs(np.stack([self.index.columns(sensordata_now, f"{side}_foot_contact")[:, 3] for side in SIDES],
                                  axis=1))
        for j, i in enumerate(alive):
            now = step + self.shift_steps[i]  # the plan's row the servos follow now
            for side, first, touchdown in self.swings[i]:
                if first <= now < touchdown:
                    if now >= first + EARLY_TOUCHDOWN_SHARE * (touchdown - first) and force_n[j, side] > TOUCHDOWN_FORCE_N:
                        self.shift_steps[i] += touchdown - now
                        self.resets[i] += 1
                    break
            start = step + self.delay_steps[i]
            if not self.shift_steps[i] or start >= self.n_steps:
                continue
            rows = np.arange(start, min(start + k, self.n_steps))
            controls[i, rows, : self.nu] = self.nominal[i, np.minimum(rows + self.shift_steps[i], self.n_steps - 1)]


class GyroStabilizer(PeriodicController):
    """Torso pitch rate to the hip and ankle pitches, roll rate to the hip and ankle rolls, per walk.

    `gains` (n, 4), s: per walk, pitch -> hip pitch, pitch -> ankle pitch, roll -> hip roll,
    roll -> ankle roll. `delay_steps` (n,): physics steps from a reading to the first command row
    its correction reaches. `bias_deg_s`: per walk, the gyro's (roll, pitch, yaw) offset, deg/s,
    or an empty tuple for none.
    """

    def __init__(self, index: ModelIndex, gains: np.ndarray, delay_steps, bias_deg_s, ctrl_low: np.ndarray,
                 ctrl_high: np.ndarray, n_steps: int):
        self.index = index
        self.gains = np.asarray(gains, dtype=float)
        self.delay_steps = [int(d) for d in delay_steps]
        self.bias_deg_s = list(bias_deg_s)
        self.ctrl_low, self.ctrl_high = ctrl_low, ctrl_high
        self.n_steps = int(n_steps)
        self.nu = len(ctrl_low)

    @classmethod
    def for_batch(cls, space: GaitSpace, xs, ok, perturbations, servo_delay_s: float, timestep_s: float,
                  index: ModelIndex, ctrl_range: np.ndarray, n_steps: int) -> "GyroStabilizer | None":
        """The stabilizer of a batch of walks (designs `xs`, `ok` the walks that have one), or None
        when the batch is open loop (a space without the gyro, or no walk with a design of its size).

        A walk without a design (or a command sequence walked directly) gets zero gains. The delay of
        walk i is its perturbation's `servo_delay_s` plus `servo_delay_s` (the servo model's), s.
        """
        if not has_gyro(space.stabilizer) or xs is None or not any(len(x) == space.dim for x in xs):
            return None
        gains = np.array([space.gyro_gains_s(x) if good and len(x) == space.dim else np.zeros(4)
                          for x, good in zip(xs, ok)])
        delays = delay_steps(perturbations, servo_delay_s, timestep_s)
        biases = [p.gyro_bias_deg_s for p in perturbations]
        return cls(index, gains, delays, biases, ctrl_range[:, 0], ctrl_range[:, 1], n_steps)

    def apply(self, controls: np.ndarray, alive: np.ndarray, step: int, k: int, sensordata_now: np.ndarray) -> None:
        """Write the gyro feedback of the reading at `step` into the command rows it will act on (in place).

        `controls` (n, n_steps, ncontrol) rad, the batch's command rows; `alive` the walks still
        running; `sensordata_now` (len(alive), nsensordata) their readings at `step`. Rates in the
        torso (IMU site) frame, deg/s, plus each walk's gyro offset: roll about x (forward), pitch
        about y (left). The correction reaches the servos after the walk's servo delay, for the k
        steps of one controller period; the steps before the first correction arrives get none.
        Each gain moves both legs' joints of its group by the same angle (the legs share the
        direction of a hip or ankle joint, gait.functions' convention). Every row gets one
        correction, clipped to the joint range.
        """
        rate_deg_s = np.degrees(self.index.columns(sensordata_now, "torso_gyro"))
        for j, i in enumerate(alive):
            if self.bias_deg_s[i]:
                rate_deg_s[j] = rate_deg_s[j] + np.asarray(self.bias_deg_s[i])
        roll, pitch = rate_deg_s[:, 0], rate_deg_s[:, 1]
        g = self.gains[alive]
        delta_deg = np.zeros((len(alive), self.nu))
        legs = self.index.leg_actuators.reshape(2, 5)  # per leg: hip roll, hip pitch, knee, ankle pitch, ankle roll
        for column, value in ((1, g[:, 0] * pitch), (3, g[:, 1] * pitch), (0, g[:, 2] * roll), (4, g[:, 3] * roll)):
            delta_deg[:, legs[:, column]] = value[:, None]
        for j, i in enumerate(alive):
            first = step + self.delay_steps[i]
            if first >= self.n_steps:
                continue
            rows = slice(first, min(first + k, self.n_steps))
            controls[i, rows, : self.nu] = np.clip(controls[i, rows, : self.nu] + np.radians(delta_deg[j]),
                                                   self.ctrl_low, self.ctrl_high)


class HeadingHold(PeriodicController):
    """Heading hold: the gyro's yaw rate, less its offset as calibrated, integrated into the heading (deg,
    left positive) and fed to the knees apart, per walk (see the module docstring).

    `gain` (n,): deg of knee per deg of heading (the left knee gets + half of gain x heading, the right
    knee - half). `delay_steps`, `bias_deg_s` as GyroStabilizer's. `heading_deg` (n,): each walk's
    heading as the controller reckons it now; `offset_deg_s` (n,): its calibrated yaw-rate offset.
    """

    def __init__(self, index: ModelIndex, gain, delay_steps, bias_deg_s, ctrl_low: np.ndarray, ctrl_high: np.ndarray,
                 n_steps: int):
        self.index = index
        self.gain = np.asarray(gain, dtype=float)
        self.delay_steps = [int(d) for d in delay_steps]
        self.bias_deg_s = list(bias_deg_s)
        self.ctrl_low, self.ctrl_high = ctrl_low, ctrl_high
        self.n_steps = int(n_steps)
        self.nu = len(ctrl_low)
        n = len(self.gain)
        self.heading_deg = np.zeros(n)
        self.offset_deg_s = np.zeros(n)
        self._calibrated = np.zeros(n, dtype=int)  # readings averaged so far

    @classmethod
    def for_batch(cls, space: GaitSpace, xs, ok, perturbations, servo_delay_s: float, timestep_s: float,
                  index: ModelIndex, ctrl_range: np.ndarray, n_steps: int) -> "HeadingHold | None":
        """Heading hold of a batch, or None when the space does not hold its heading or no walk has a design
        of its size (a walk without one gets gain 0)."""
        if not has_heading(space.stabilizer) or xs is None or not any(len(x) == space.dim for x in xs):
            return None
        gain = [space.heading_gain(x) if good and len(x) == space.dim else 0.0 for x, good in zip(xs, ok)]
        delays = delay_steps(perturbations, servo_delay_s, timestep_s)
        return cls(index, gain, delays, [p.gyro_bias_deg_s for p in perturbations], ctrl_range[:, 0],
                   ctrl_range[:, 1], n_steps)

    def apply(self, controls: np.ndarray, alive: np.ndarray, step: int, k: int, sensordata_now: np.ndarray) -> None:
        """Take the yaw rate at `step` into each walk's calibration or heading, and add the knees' correction
        to the command rows it reaches (in place, one servo delay later, clipped to the joint ranges)."""
        yaw_deg_s = np.degrees(self.index.columns(sensordata_now, "torso_gyro")[:, 2])
        calibration = max(1, round(CALIBRATION_S / self.period_s))
        knees = self.index.leg_actuators.reshape(2, 5)[:, 2]  # left, right knee pitch
        for j, i in enumerate(alive):
            rate = yaw_deg_s[j] + (self.bias_deg_s[i][2] if self.bias_deg_s[i] else 0.0)
            if self._calibrated[i] < calibration:
                self.offset_deg_s[i] += (rate - self.offset_deg_s[i]) / (self._calibrated[i] + 1)
                self._calibrated[i] += 1
                continue
            self.heading_deg[i] += (rate - self.offset_deg_s[i]) * self.period_s
            first = step + self.delay_steps[i]
            if first >= self.n_steps or not self.gain[i]:
                continue
            half_rad = np.radians(0.5 * self.gain[i] * self.heading_deg[i])
            rows = slice(first, min(first + k, self.n_steps))
            delta = np.zeros(self.nu)
            delta[knees] = (half_rad, -half_rad)
            controls[i, rows, : self.nu] = np.clip(controls[i, rows, : self.nu] + delta, self.ctrl_low, self.ctrl_high)
