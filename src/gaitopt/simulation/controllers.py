"""Feedback controllers the rollout calls once per controller period (simulation.rollout).

`GyroStabilizer` is the gyro stabilizer of a widened gait (gait.space, `stabilizer = "gyro"`):
every `STABILIZER_PERIOD_S` (10 ms) it reads the torso gyro at the end of the period before (plus
each walk's gyro offset), multiplies the roll and pitch rates by the walk's four gains (s, i.e.
deg of joint per deg/s of rate) and adds the result to the hip and ankle commands of one period,
starting one servo delay later (the walk's perturbation delay plus the servo model's `delay_s`),
clipped to the joint ranges.

A controller holds what it needs for a batch of walks, built once per batch (`for_batch`), and
has one method the rollout calls before each period: `apply(controls, alive, step, k, sensordata)`,
which writes its correction into the command rows in place.
"""

from __future__ import annotations

import numpy as np

from ..gait.space import STABILIZER_PERIOD_S, GaitSpace
from .names import ModelIndex


class GyroStabilizer:
    """Torso pitch rate to the hip and ankle pitches, roll rate to the hip and ankle rolls, per walk.

    `gains` (n, 4), s: per walk, pitch -> hip pitch, pitch -> ankle pitch, roll -> hip roll,
    roll -> ankle roll. `delay_steps` (n,): physics steps from a reading to the first command row
    its correction reaches. `bias_deg_s`: per walk, the gyro's (roll, pitch, yaw) offset, deg/s,
    or an empty tuple for none.
    """

    #: Controller period, s.
    period_s = STABILIZER_PERIOD_S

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
        if space.stabilizer != "gyro" or xs is None or not any(len(x) == space.dim for x in xs):
            return None
        gains = np.array([space.gyro_gains_s(x) if good and len(x) == space.dim else np.zeros(4)
                          for x, good in zip(xs, ok)])
        delays = [round((p.servo_delay_s + servo_delay_s) / timestep_s) for p in perturbations]
        biases = [p.gyro_bias_deg_s for p in perturbations]
        return cls(index, gains, delays, biases, ctrl_range[:, 0], ctrl_range[:, 1], n_steps)

    def steps_per_period(self, timestep_s: float) -> int:
        """Physics steps in one controller period (at least one)."""
        return max(1, round(self.period_s / timestep_s))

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
