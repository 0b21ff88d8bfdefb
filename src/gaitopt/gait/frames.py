"""A gait given as joint frames: servo joint angles every `frame_s`, in walk time (a ZMP walk, a recording).

The other gait source beside the trig functions (gait.space): `FrameGait` plays the part of a
`GaitSpace` with no design variables (its design vector is empty), so the simulator, `verify`,
the report, the video and the export walk it through the same `joint_commands_deg` map.

Frames file (JSON; `gaitopt zmp -o DIR` writes DIR/zmp_walk.json in it)::

    {"joint_names": ["left_hip_roll", ...],     # servo joints (robot.servo_joint_names), each once,
                                                #   the 10 leg joints at least
     "frame_s": 0.02,                           # frame period, s (0.002..0.1)
     "joints_deg": [[...], ...],                # one row per frame, one angle per joint, deg
     "times_s": [0.3, 0.32, ...],               # optional: walk time of every frame, uniform at frame_s
     "start_s": 0.3,                            # optional: walk time of frame 0 (else times_s[0], else 0)
     "foot": "toed",                            # optional: the foot the frames were made for
     "params": {"cycle_s": 1.2}}                # optional: the gait cycle, s (the CoM-sine metric's)

Time line of the 4.8 s walk (the paper's schedule, as the ZMP plan's): on [0, start_s] every
named joint moves from its `home` command (legs straight, 0 deg; arms and head at the walk's fixed
pose) to frame 0 by the cubic step of gait.functions, so no servo is commanded a jump; then the
frames, linearly interpolated between frame times; after the last frame each joint returns to its
home command over `RISE_S`, and holds it to the end of the walk. Joints the file does not name hold
their home command throughout.

Held commands (`SimSettings.command_period_s` = T > 0): every period holds the frames' value at
its start (`command_sample = "start"`), as a servo controller sending these frames one per period
does; the trig gaits' value is taken at the period's middle (gait.space). The export sends the
frames the same way (hardware.krs, `sample = "start"`).

Design noise (simulation.perturbations' `design` factor: +-0.5 deg on each of Eq. 1's 16
coefficients) reaches frames, which have no coefficients, as the command error those coefficient
errors make (gait.functions.design_error: an error of Eq. 1's form on each leg command), added to
the frames' commands (`design_noise_on = "commands"`), so frames and the trig gaits are perturbed alike.
"""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path

import numpy as np

from ..errors import InputError, check_choice, check_number, read_user_file
from ..robot.parameters import FOOT_NAMES, servo_joint_names
from .functions import CYCLE_S, LEG_COMMAND_NAMES, WALK_S, smooth_step

#: Time to return to the home pose after the last frame, s (then the robot stands still until 4.8 s).
RISE_S = 0.3
#: Allowed frame periods, s.
FRAME_S_RANGE = (0.002, 0.1)
#: How far a frame time in `times_s` may sit from start_s + k frame_s, s.
TIME_TOLERANCE_S = 1e-6
#: Largest |angle| a frame may hold, deg (the servos' span).
MAX_ABS_DEG = 135.0


class FrameGait:
    """Joint frames as a gait source: the `GaitSpace` interface with no design variables (x is empty)."""

    #: No Eq. 1 options: open loop, no co-designed foot, nothing widened.
    clearance = False
    free_cycle = False
    stabilizer = "none"
    codesign = "none"
    #: Where a held command period samples the frames (see the module docstring).
    command_sample = "start"
    #: Design noise acts on the commands (gait.functions.design_error): frames have no coefficients.
    design_noise_on = "commands"
    family = "frames"
    n_coefficients = 0
    #: What `GaitProblem.describe` calls it.
    label = "gait source"
    names: tuple = ()
    units: tuple = ()
    dim = 0
    is_paper = False

    def __init__(self, joint_names, frame_s: float, joints_deg, start_s: float = 0.0, cycle_s: float = CYCLE_S,
                 foot: str | None = None, source: str = "frames"):
        self.joint_names = tuple(joint_names)
        self.frame_s = float(frame_s)
        self.joints_deg = np.array(joints_deg, dtype=float)
        self.joints_deg.setflags(write=False)
        self.start_s = float(start_s)
        self.cycle = float(cycle_s)
        self.foot = foot
        self.source = str(source)
        self.times_s = np.arange(len(self.joints_deg)) * self.frame_s  # from frame 0
        digest = hashlib.sha256()
        digest.update(json.dumps([self.joint_names, self.frame_s, self.start_s, self.cycle]).encode())
        digest.update(np.ascontiguousarray(self.joints_deg).tobytes())
        self.digest = digest.hexdigest()[:16]

    @classmethod
    def from_mapping(cls, data: dict, source: str = "frames") -> "FrameGait":
        """A frames gait from a frames file's mapping; one-line InputError naming the field otherwise."""
        return cls(**_checked(data, source), source=source)

    # -- equality and hashing by content (the problem and the simulator cache are keyed by it) ----------

    def __eq__(self, other) -> bool:
        return isinstance(other, FrameGait) and self.digest == other.digest

    def __hash__(self) -> int:
        return hash(("FrameGait", self.digest))

    def __repr__(self) -> str:
        return f"FrameGait({self.describe()})"

    # -- facts ---------------------------------------------------------------------------------------------

    @property
    def n_frames(self) -> int:
        return len(self.joints_deg)

    @property
    def duration_s(self) -> float:
        """From frame 0 to the last frame, s."""
        return float(self.times_s[-1])

    @property
    def end_s(self) -> float:
        """Walk time of the last frame, s."""
        return self.start_s + self.duration_s

    def describe(self) -> str:
        """One line naming the source, e.g. 'joint frames of zmp_walk.json (151 every 20 ms, 0.30-3.30 s)'."""
        return (f"joint frames of {self.source} ({self.n_frames} every {self.frame_s * 1e3:g} ms, "
                f"{self.start_s:.2f}-{self.end_s:.2f} s)")

    def as_dict(self) -> dict:
        """What identifies the frames (problem key, reports)."""
        return {"frames": self.source, "digest": self.digest, "frame_s": self.frame_s, "n_frames": self.n_frames,
                "start_s": self.start_s, "joint_names": list(self.joint_names)}

    # -- the GaitSpace interface ------------------------------------------------------------------------------

    def check(self, x, field: str = "x") -> np.ndarray:
        """The (empty) design vector; ValueError naming the field when it is not empty."""
        x = np.asarray(x, dtype=float).reshape(-1)
        if x.size:
            raise ValueError(f"{field}: a joint-frames gait has no design variables, not {x.size}")
        return x

    def extra_bounds(self) -> np.ndarray:
        return np.zeros((0, 2))

    def foot_params(self, x):
        return None

    def gyro_gains_s(self, x):
        return None

    def heading_gain(self, x):
        return None

    def cycle_s(self, x=None) -> float:
        """The gait cycle the frames were made with, s (the CoM-sine metric's step frequency)."""
        return self.cycle

    def joint_deg(self, name: str, t_s, home_deg: float = 0.0) -> np.ndarray:
        """One joint's command at walk times t_s (s), deg: the time line of the module docstring."""
        t = np.asarray(t_s, dtype=float)
        if name not in self.joint_names:
            return np.full(t.shape, float(home_deg))
        column = self.joints_deg[:, self.joint_names.index(name)]
        tau = t - self.start_s
        out = np.interp(tau, self.times_s, column)
        if self.start_s > 0.0:
            crouch = t < self.start_s
            out[crouch] = home_deg + (column[0] - home_deg) * smooth_step(t[crouch] / self.start_s)
        rise = tau > self.duration_s
        out[rise] = column[-1] + (home_deg - column[-1]) * smooth_step((tau[rise] - self.duration_s) / RISE_S)
        return out

    def leg_commands_deg(self, x, t, join_s: float | None = None) -> np.ndarray:
        """The 10 leg commands at walk times t (len(t), 10), deg, in gait.LEG_COMMAND_NAMES order."""
        return np.stack([self.joint_deg(name, t) for name in LEG_COMMAND_NAMES], axis=-1)

    def joint_commands_deg(self, x, t, join_s, joints, fixed_deg: dict[str, float], foot: str = "toed") -> np.ndarray:
        """Every joint's command at walk times t (len(t), len(joints)), deg, in the order of `joints`;
        a joint's home is 0 for the legs, its angle in `fixed_deg` for the others (arms, head)."""
        t = np.asarray(t, dtype=float)
        return np.stack([self.joint_deg(name, t, 0.0 if name in LEG_COMMAND_NAMES else fixed_deg[name])
                         for name in joints], axis=-1)


def load_frames(path) -> FrameGait:
    """A frames file (JSON, see the module docstring) as a FrameGait; one-line InputError naming the field."""
    text = read_user_file(path, "frames")
    try:
        data = json.loads(text)
    except ValueError as exc:
        raise InputError(f"frames: '{path}' is not valid JSON ({exc})") from None
    if not isinstance(data, dict):
        raise InputError(f"frames: '{path}' holds no JSON object (keys joint_names, frame_s, joints_deg)")
    return FrameGait.from_mapping(data, source=Path(path).name)


def _checked(data: dict, source: str) -> dict:
    """The constructor's arguments from a frames mapping, every field checked."""
    names = data.get("joint_names")
    servo = servo_joint_names()
    if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
        raise InputError(f"joint_names: {source} needs a list of servo joint names")
    for name in names:
        if name not in servo:
            raise InputError(f"joint_names: '{name}' is not a servo joint of the KHR-3HV (one of {', '.join(servo)})")
    if len(set(names)) != len(names):
        twice = next(n for n in names if names.count(n) > 1)
        raise InputError(f"joint_names: '{twice}' is named twice")
    missing = [n for n in LEG_COMMAND_NAMES if n not in names]
    if missing:
        raise InputError(f"joint_names: the leg joint{'s' if len(missing) > 1 else ''} {', '.join(missing)} "
                         f"{'are' if len(missing) > 1 else 'is'} missing (a gait drives all 10)")
    frame_s = check_number("frame_s", data.get("frame_s"), *FRAME_S_RANGE, unit="s")
    rows = data.get("joints_deg")
    if not isinstance(rows, list) or len(rows) < 2:
        raise InputError("joints_deg: needs a list of at least 2 frames, one list of angles (deg) each")
    deg = np.full((len(rows), len(names)), np.nan)
    for k, row in enumerate(rows):
        if not isinstance(row, list) or len(row) != len(names):
            raise InputError(f"joints_deg: frame {k} has {len(row) if isinstance(row, list) else 'no list of'} "
                             f"angles, not one for each of the {len(names)} joint_names")
        for j, v in enumerate(row):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise InputError(f"joints_deg: frame {k}, joint {names[j]}: {v!r} is not a finite number")
            if abs(v) > MAX_ABS_DEG:
                raise InputError(f"joints_deg: frame {k}, joint {names[j]}: {v:g} deg is outside the servo's "
                                 f"-{MAX_ABS_DEG:g}..{MAX_ABS_DEG:g} deg")
            deg[k, j] = v
    times = data.get("times_s")
    start = data.get("start_s")
    if start is not None:
        start = check_number("start_s", start, 0.0, WALK_S, unit="s")
    if times is not None:
        if not isinstance(times, list) or len(times) != len(rows):
            raise InputError(f"times_s: needs one time per frame ({len(rows)}), "
                             f"not {len(times) if isinstance(times, list) else repr(times)}")
        for k, v in enumerate(times):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise InputError(f"times_s: frame {k}: {v!r} is not a finite number")
        first = float(times[0])
        if start is not None and abs(start - first) > TIME_TOLERANCE_S:
            raise InputError(f"start_s: {start:g} s, but times_s starts at {first:g} s")
        start = check_number("times_s[0]", first, 0.0, WALK_S, unit="s")
        expected = start + np.arange(len(times)) * frame_s
        off = np.abs(np.asarray(times, dtype=float) - expected)
        if off.max() > TIME_TOLERANCE_S:
            k = int(np.argmax(off))
            raise InputError(f"times_s: frame {k} is at {times[k]:.6g} s, not {expected[k]:.6g} s "
                             f"(frames must be uniform at frame_s = {frame_s:g} s)")
    foot = data.get("foot")
    if foot is not None:
        check_choice("foot", foot, FOOT_NAMES)
    params = data.get("params") or {}
    if not isinstance(params, dict):
        raise InputError("params: expected a table (the plan's parameters, e.g. cycle_s)")
    cycle = params.get("cycle_s", data.get("cycle_s", CYCLE_S))
    cycle = check_number("params.cycle_s", cycle, 0.1, 10.0, unit="s")
    return {"joint_names": names, "frame_s": frame_s, "joints_deg": deg, "start_s": start or 0.0,
            "cycle_s": cycle, "foot": foot}


