"""A planned ZMP walk as a full command sequence for `WalkSimulator.simulate`.

The plan's frames are a joint-frames gait (gait.frames, `FrameGait`): the one map from frames to
servo commands, which `gaitopt walk --frames DIR/zmp_walk.json` walks too. Its time line (the
paper's schedule, plan.py): on [0, start_s] the joints move from the straight `home` pose to the
plan's first frame by the cubic step of gait.functions (no servo is commanded a jump); then the
plan's frames, interpolated linearly between them; after its last frame the legs straighten again
over `gait.frames.RISE_S`, and hold straight until the end of the walk. Arms and head hold the
walk's fixed pose (the plan holds them there).

With a command period T > 0 every period holds the frame at its start (a servo controller sending
one frame per T). The servo model's delay shifts the commands as in `WalkSimulator.controls`.
"""

from __future__ import annotations

import numpy as np

from ..gait.frames import FrameGait


def frame_gait(walk) -> FrameGait:
    """The planned walk's frames as a joint-frames gait (every servo joint, from the plan's start)."""
    return FrameGait(walk.joint_names, float(walk.times_s[1] - walk.times_s[0]), walk.joints_deg,
                     start_s=walk.start_s, cycle_s=walk.params.cycle_s, foot=walk.foot, source="placo ZMP plan")


def zmp_leg_commands_deg(walk, t_s: np.ndarray) -> np.ndarray:
    """The 10 leg commands (len(t), 10), deg, in gait.LEG_COMMAND_NAMES order, at walk times t_s (s)."""
    return frame_gait(walk).leg_commands_deg(np.zeros(0), t_s)


def zmp_controls(sim, walk, servo_delay_s: float = 0.0) -> np.ndarray:
    """Servo commands of the whole walk for `sim` (a WalkSimulator): (n_steps, nu), rad."""
    return sim.controls(np.zeros(0), servo_delay_s, space=frame_gait(walk))
