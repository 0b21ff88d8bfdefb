"""A planned ZMP walk as a full command sequence for `WalkSimulator.simulate`.

The walk's time line (the paper's schedule, plan.py): on [0, start_s] the legs move from the
straight `home` pose to the plan's first frame by the cubic step of gait.functions (no servo is
commanded a jump); then the plan's frames; after its last frame the legs straighten again over
`plan.RISE_S`, and hold straight until the end of the walk. Arms and head hold the walk's fixed pose.

Between frames: with `SimSettings.command_period_s` = 0 (the default, continuous commands) the
commands are the frames interpolated linearly at every physics step; with a command period T > 0
every period holds the frame at its start (a servo controller sending one frame per T), as the
simulator's own trig gaits are held. The servo model's delay shifts the commands as in
`WalkSimulator.controls`.
"""

from __future__ import annotations

import numpy as np

from ..gait.functions import smooth_step
from .plan import RISE_S


def zmp_leg_commands_deg(walk, t_s: np.ndarray) -> np.ndarray:
    """The 10 leg commands (len(t), 10), deg, in gait.LEG_COMMAND_NAMES order, at walk times t_s (s)."""
    t = np.asarray(t_s, dtype=float)
    legs = walk.leg_deg
    tau = t - walk.start_s
    out = np.stack([np.interp(tau, walk.times_s, legs[:, k]) for k in range(legs.shape[1])], axis=-1)
    crouch = t < walk.start_s
    out[crouch] = legs[0] * smooth_step(t[crouch] / walk.start_s)[:, None]
    rise = tau > walk.duration_s
    out[rise] = legs[-1] * (1.0 - smooth_step((tau[rise] - walk.duration_s) / RISE_S))[:, None]
    return out


def zmp_controls(sim, walk, servo_delay_s: float = 0.0) -> np.ndarray:
    """Servo commands of the whole walk for `sim` (a WalkSimulator): (n_steps, nu), rad."""
    t = np.maximum(sim.step_times() - servo_delay_s - sim.params.servo.delay_s, 0.0)
    period = sim.settings.command_period_s
    if period > 0.0:
        t = np.floor(t / period + 1e-9) * period
    ctrl = sim.hold_controls(zmp_leg_commands_deg(walk, t))
    return np.clip(ctrl, sim.model.actuator_ctrlrange[:, 0], sim.model.actuator_ctrlrange[:, 1])
