"""Robot files, degrees <-> KRS position units, and the export of a walk as servo frames.

KRS position units (Kondo ICS servos, KRS-2552RHV): 7500 is the servo's neutral, 3500..11500 its
-135..+135 deg, so 4000 units per 135 deg (about 29.63 units per deg). A robot file (TOML) maps
each model joint to one servo and says how the servo's angle relates to the joint's:

    servo_deg   = direction * joint_deg + trim_deg
    servo_units = 7500 + round(servo_deg * 4000 / 135)

- `joint_deg` is the model's joint angle (src/gaitopt/robot/mjcf.py, positive = flexion);
- `direction` (+1 or -1) says whether the servo turns the same way as the model's joint axis;
- `trim_deg` is the servo angle at which the joint sits at the model's zero (the standing pose);
- `min_deg`, `max_deg` are the joint's allowed range, in joint degrees.

Robot file format::

    [robot]
    name = "KHR-3HV"
    buses = ["left", "right"]     # the ICS lines (each a serial port when playing)

    [servo.left_knee_pitch]       # a joint of gaitopt.robot.servo_joint_names()
    bus = "left"                  # one of robot.buses
    id = 8                        # ICS servo ID, 0..31, unique on its bus
    direction = 1                 # +1 or -1
    trim_deg = 0.0                # -30..30
    min_deg = -5.0                # joint limits, deg, inside -135..135
    max_deg = 135.0

The default for the KHR-3HV ships as `khr3hv.toml` next to this module (its header says where
each number comes from). A user's robot file is read over it: any table or field it gives
replaces the default's, so a file holding only `[servo.X] trim_deg = ...` lines is a trim file.

Export frames: one frame per servo period (default 20 ms) over the whole walk (start, cycles,
stop and the 1.2 s stand, 0..4.8 s): frame k is sent at `time_s = k * period_s` and the servos
hold it until the next one (a zero-order hold). By default (`sample="middle"`) frame k carries
the gait command at the middle of its hold interval, `time_s + period_s / 2`, so the staircase
the servos see has no mean lag behind the gait; `sample="start"` takes the command at `time_s`
(a staircase that lags by half a period on average). Arms and head are held at the model's
fixed pose (`gaitopt.robot.mjcf.fixed_pose_deg`). A position outside a servo's limits is an
error naming the servo and the frame, never clipped.

Frames files: CSV (one row per frame and servo) or JSON; both carry the KRS IDs, the units and
the joint degrees they come from. CSV columns::

    frame,time_s,joint,bus,id,units,deg

JSON: {"format": "gaitopt-krs-frames", "version": 1, "period_s", "sample", "robot", "foot",
"servos": [{"joint", "bus", "id"}, ...], "frames": [{"frame", "time_s", "units": [...],
"deg": [...]}, ...]} with `units` and `deg` in the order of `servos`.
"""

from __future__ import annotations

import csv
import io
import json
import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from ..errors import InputError, check_choice, check_number, read_user_file, read_user_toml
from ..gait.functions import JOIN_S, WALK_S
from ..gait.space import PAPER_SPACE, GaitSpace
from ..robot.mjcf import fixed_pose_deg
from ..robot.model import robot_params
from ..robot.parameters import SERVO_SPEED_LIMIT_RAD_S, servo_joint_names

#: KRS position at the servo's neutral (the model's zero with zero trim), units.
KRS_NEUTRAL_UNITS = 7500
#: KRS position range, units: -135..+135 deg.
KRS_MIN_UNITS = 3500
KRS_MAX_UNITS = 11500
#: Half the servo's span, deg.
KRS_SPAN_DEG = 135.0
#: KRS position units per degree of servo rotation (4000 / 135, about 29.63).
UNITS_PER_DEG = (KRS_MAX_UNITS - KRS_NEUTRAL_UNITS) / KRS_SPAN_DEG
#: ICS servo IDs are 0..31.
MAX_SERVO_ID = 31
#: Largest |trim_deg| a robot file may give, deg.
MAX_TRIM_DEG = 30.0
#: Default servo period, s.
DEFAULT_PERIOD_S = 0.020
#: Allowed servo periods, s.
PERIOD_RANGE_S = (0.002, 0.100)
SAMPLE_MODES = ("middle", "start")
#: The file formats frames are written in (`write_frames`).
FILE_FORMATS = ("csv", "json")
FRAMES_FORMAT = "gaitopt-krs-frames"
CSV_COLUMNS = ("frame", "time_s", "joint", "bus", "id", "units", "deg")
#: The servo's no-load speed, deg/s (KRS-2552RHV: 60 deg in 0.14 s): no frame may ask for more.
MAX_SERVO_SPEED_DEG_S = math.degrees(SERVO_SPEED_LIMIT_RAD_S)

_ROBOT_KEYS = {"name", "buses", "source"}
_SERVO_KEYS = {"bus", "id", "direction", "trim_deg", "min_deg", "max_deg"}


def deg_to_units(servo_deg) -> np.ndarray:
    """Servo angle(s), deg -> KRS position units (int), without any range check."""
    return np.rint(KRS_NEUTRAL_UNITS + np.asarray(servo_deg, dtype=float) * UNITS_PER_DEG).astype(int)


def units_to_deg(units) -> np.ndarray:
    """KRS position units -> servo angle(s), deg."""
    return (np.asarray(units, dtype=float) - KRS_NEUTRAL_UNITS) / UNITS_PER_DEG


@dataclass(frozen=True)
class ServoMap:
    """One model joint on one servo: where it is (bus, ICS ID) and how its angle maps (see module doc)."""

    joint: str
    bus: str
    id: int
    direction: int = 1
    trim_deg: float = 0.0
    min_deg: float = -KRS_SPAN_DEG
    max_deg: float = KRS_SPAN_DEG

    def units(self, joint_deg) -> np.ndarray:
        """Joint angle(s), deg -> this servo's KRS position units (int)."""
        return deg_to_units(self.direction * np.asarray(joint_deg, dtype=float) + self.trim_deg)

    def joint_deg(self, units) -> np.ndarray:
        """This servo's KRS position units -> joint angle(s), deg."""
        return self.direction * (units_to_deg(units) - self.trim_deg)

    @property
    def label(self) -> str:
        """How messages name the servo: joint, bus and ID."""
        return f"{self.joint} (bus {self.bus}, ID {self.id})"


@dataclass(frozen=True)
class RobotFile:
    """A robot file: the servo of every joint, in `servo_joint_names()` order."""

    name: str
    buses: tuple[str, ...]
    servos: tuple[ServoMap, ...]
    #: Where it was read from (the packaged default and, if any, the user's file).
    source: str = ""

    def servo(self, joint: str) -> ServoMap:
        """The servo of a joint by name."""
        for s in self.servos:
            if s.joint == joint:
                return s
        raise InputError(f"joint: '{joint}' is not one of {', '.join(s.joint for s in self.servos)}")

    @property
    def joints(self) -> tuple[str, ...]:
        return tuple(s.joint for s in self.servos)


def default_robot_path():
    """The packaged KHR-3HV robot file (a Traversable; `read_text()` works on it)."""
    return resources.files("gaitopt.hardware").joinpath("khr3hv.toml")


def _merge(base: dict, over: dict, where: str) -> dict:
    out = {"robot": dict(base.get("robot", {})), "servo": {k: dict(v) for k, v in base.get("servo", {}).items()}}
    for key in over:
        if key not in ("robot", "servo"):
            raise InputError(f"{where}: unknown table '{key}' (allowed: robot, servo)")
    robot = over.get("robot", {})
    if not isinstance(robot, dict):
        raise InputError(f"{where}: 'robot' must be a table")
    out["robot"].update(robot)
    servos = over.get("servo", {})
    if not isinstance(servos, dict):
        raise InputError(f"{where}: 'servo' must hold one table per joint")
    for joint, table in servos.items():
        if not isinstance(table, dict):
            raise InputError(f"{where}: servo.{joint} must be a table")
        out["servo"].setdefault(joint, {}).update(table)
    return out


def _robot_from_mapping(data: dict, where: str, source: str) -> RobotFile:
    robot = data.get("robot", {})
    unknown = set(robot) - _ROBOT_KEYS
    if unknown:
        raise InputError(f"{where}: unknown key robot.{sorted(unknown)[0]} (allowed: {', '.join(sorted(_ROBOT_KEYS))})")
    name = robot.get("name", "robot")
    buses = robot.get("buses", ["ics"])
    if not isinstance(buses, list) or not buses or not all(isinstance(b, str) and b and "=" not in b for b in buses):
        raise InputError(f"{where}: robot.buses must be a non-empty list of names (without '=')")
    if len(set(buses)) != len(buses):
        raise InputError(f"{where}: robot.buses names a bus twice")
    joints = servo_joint_names()
    tables = data.get("servo", {})
    for joint in tables:
        if joint not in joints:
            raise InputError(f"{where}: servo.{joint} is not a joint of the model (allowed: {', '.join(joints)})")
    servos = []
    taken: dict[tuple[str, int], str] = {}
    for joint in joints:
        if joint not in tables:
            raise InputError(f"{where}: servo.{joint} is missing (every one of the {len(joints)} joints needs a servo)")
        t = tables[joint]
        unknown = set(t) - _SERVO_KEYS
        if unknown:
            raise InputError(f"{where}: unknown key servo.{joint}.{sorted(unknown)[0]} "
                             f"(allowed: {', '.join(sorted(_SERVO_KEYS))})")
        for key in ("bus", "id"):
            if key not in t:
                raise InputError(f"{where}: servo.{joint}.{key} is missing")
        bus = t["bus"]
        if bus not in buses:
            raise InputError(f"{where}: servo.{joint}.bus = {bus!r} is not one of robot.buses ({', '.join(buses)})")
        sid = check_number(f"{where}: servo.{joint}.id", t["id"], 0, MAX_SERVO_ID, integer=True)
        if (bus, sid) in taken:
            raise InputError(f"{where}: servo.{joint}.id = {sid} is already used by {taken[(bus, sid)]} on bus {bus}")
        taken[(bus, sid)] = joint
        direction = t.get("direction", 1)
        if direction not in (1, -1) or isinstance(direction, bool):
            raise InputError(f"{where}: servo.{joint}.direction = {direction!r} must be 1 or -1")
        trim = check_number(f"{where}: servo.{joint}.trim_deg", t.get("trim_deg", 0.0), -MAX_TRIM_DEG, MAX_TRIM_DEG,
                            unit="deg")
        lo = check_number(f"{where}: servo.{joint}.min_deg", t.get("min_deg", -KRS_SPAN_DEG), -KRS_SPAN_DEG,
                          KRS_SPAN_DEG, unit="deg")
        hi = check_number(f"{where}: servo.{joint}.max_deg", t.get("max_deg", KRS_SPAN_DEG), -KRS_SPAN_DEG,
                          KRS_SPAN_DEG, unit="deg")
        if lo >= hi:
            raise InputError(f"{where}: servo.{joint}: min_deg {lo:g} must be below max_deg {hi:g}")
        servos.append(ServoMap(joint=joint, bus=bus, id=int(sid), direction=int(direction), trim_deg=trim,
                               min_deg=lo, max_deg=hi))
    return RobotFile(name=str(name), buses=tuple(buses), servos=tuple(servos), source=source)


def load_robot(path: str | Path | None = None) -> RobotFile:
    """The packaged KHR-3HV robot file, with the user's file at `path` (if any) read over it."""
    base = read_user_toml(default_robot_path(), "robot")
    if path is None:
        return _robot_from_mapping(_merge({}, base, "robot (khr3hv.toml)"), "robot (khr3hv.toml)", "khr3hv.toml (packaged)")
    over = read_user_toml(path, "robot")
    merged = _merge(_merge({}, base, "robot (khr3hv.toml)"), over, f"robot '{path}'")
    return _robot_from_mapping(merged, f"robot '{path}'", f"khr3hv.toml (packaged) + {path}")


@dataclass
class Frames:
    """Servo frames: `units[k, j]` is sent to servo `servos[j]` at `time_s[k]` (a zero-order hold)."""

    period_s: float
    time_s: np.ndarray
    #: (joint, bus, ID) of every column.
    servos: tuple[tuple[str, str, int], ...]
    #: (n_frames, n_servos) KRS position units, int.
    units: np.ndarray
    #: (n_frames, n_servos) joint angles the units come from, deg.
    deg: np.ndarray
    sample: str = "middle"
    robot: str = ""
    foot: str = ""
    extra: dict = field(default_factory=dict)

    @property
    def n_frames(self) -> int:
        return len(self.time_s)

    @property
    def joints(self) -> tuple[str, ...]:
        return tuple(s[0] for s in self.servos)

    def label(self, j: int) -> str:
        joint, bus, sid = self.servos[j]
        return f"{joint} (bus {bus}, ID {sid})"

    def hold(self, t_s, robot_file: "RobotFile | None" = None) -> np.ndarray:
        """Zero-order hold of the frames at times `t_s` (s): joint degrees (len(t), n_servos), frame 0
        before its time. With `robot_file`, the degrees the servos are told (from the units, so with
        their rounding, through the file's directions and trims); without, the degrees stored."""
        k = np.floor(np.asarray(t_s, dtype=float) / self.period_s + 1e-9).astype(int)
        k = np.clip(k, 0, self.n_frames - 1)
        if robot_file is None:
            return self.deg[k]
        deg = np.stack([robot_file.servo(joint).joint_deg(self.units[:, j]) for j, (joint, _, _) in
                        enumerate(self.servos)], axis=1)
        return deg[k]


def frame_times(period_s: float, duration_s: float = WALK_S) -> np.ndarray:
    """Send times of the frames of a walk, s: 0, period, ... up to and including `duration_s`."""
    n = int(math.floor(duration_s / period_s + 1e-9)) + 1
    return np.arange(n) * period_s


def check_period(period_s: float) -> float:
    return check_number("period_s", period_s, *PERIOD_RANGE_S, unit="s")


def walk_joint_deg(x, t_s, foot: str = "toed", join_s: float = JOIN_S, space: GaitSpace = PAPER_SPACE) -> np.ndarray:
    """All 17 joint commands of a walk at times `t_s` (s), deg, in `servo_joint_names()` order:
    the design's map to servo commands (`GaitSpace.joint_commands_deg`, the simulator's too).

    A stabilized gait's (gait.space) feedback is not in these feed-forward commands: the robot's
    own controller adds it from its gyro, with the design's gains.
    """
    return space.joint_commands_deg(space.check(x), np.asarray(t_s, dtype=float), join_s, servo_joint_names(),
                                    fixed_pose_deg(robot_params(foot)))


def frames_from_deg(deg: np.ndarray, time_s: np.ndarray, robot_file: RobotFile, joints, period_s: float,
                    **meta) -> Frames:
    """Frames of the given joints (columns of `deg`, joint degrees), checked against the robot's limits."""
    servos = [robot_file.servo(j) for j in joints]
    deg = np.asarray(deg, dtype=float)
    units = np.stack([s.units(deg[:, j]) for j, s in enumerate(servos)], axis=1)
    frames = Frames(period_s=period_s, time_s=np.asarray(time_s, dtype=float),
                    servos=tuple((s.joint, s.bus, s.id) for s in servos), units=units, deg=deg, **meta)
    check_limits(frames, servos)
    check_frames(frames)
    return frames


def walk_frames(x, robot: RobotFile | None = None, period_s: float = DEFAULT_PERIOD_S, foot: str = "toed",
                sample: str = "middle", join_s: float = JOIN_S, space: GaitSpace = PAPER_SPACE) -> Frames:
    """The whole walk of design x (in `space`; the paper's 16 numbers, deg) as frames for every servo."""
    robot = robot or load_robot()
    period_s = check_period(period_s)
    check_choice("sample", sample, SAMPLE_MODES)
    t = frame_times(period_s)
    t_sample = t + (period_s / 2 if sample == "middle" else 0.0)
    deg = walk_joint_deg(x, t_sample, foot, join_s, space)
    return frames_from_deg(deg, t, robot, servo_joint_names(), period_s, sample=sample, robot=robot.name, foot=foot)


def check_limits(frames: Frames, servos: list[ServoMap]) -> None:
    """InputError naming the servo and the frame of the first position outside its limits (the joint
    degrees against the robot file's limits, then the units against the servo's range): the export's
    check, through the same `LimitTable` that `gaitopt play` checks a frames file against."""
    limit_table(servos).check_degrees(frames)


def check_frames(frames: Frames) -> None:
    """Checks any frames file must pass before it is sent: IDs, servo range, uniform times."""
    if frames.n_frames == 0:
        raise InputError("frames: the file holds no frame")
    if frames.units.shape != (frames.n_frames, len(frames.servos)):
        raise InputError("frames: every frame must give one position per servo")
    seen = set()
    for joint, bus, sid in frames.servos:
        if not 0 <= sid <= MAX_SERVO_ID:
            raise InputError(f"frames: {joint} has ID {sid}, outside the allowed range 0..{MAX_SERVO_ID}")
        if (bus, sid) in seen:
            raise InputError(f"frames: ID {sid} appears twice on bus {bus}")
        seen.add((bus, sid))
    low = frames.units < KRS_MIN_UNITS
    high = frames.units > KRS_MAX_UNITS
    if (low | high).any():
        k, j = map(int, np.argwhere(low | high)[0])
        raise InputError(f"frame {k} (t = {frames.time_s[k]:.3f} s): {frames.label(j)} at {frames.units[k, j]} units "
                         f"is outside the servo's range {KRS_MIN_UNITS}..{KRS_MAX_UNITS}")
    check_period(frames.period_s)
    expected = np.arange(frames.n_frames) * frames.period_s
    if np.abs(frames.time_s - expected).max() > 1e-6 + 1e-3 * frames.period_s:
        k = int(np.argmax(np.abs(frames.time_s - expected) > 1e-6 + 1e-3 * frames.period_s))
        raise InputError(f"frames: frame {k} is at t = {frames.time_s[k]:.6f} s, not {expected[k]:.6f} s "
                         f"(frames must be every {frames.period_s * 1e3:g} ms from 0)")


def speed_warnings(frames: Frames, limits: "LimitTable | None" = None) -> list[str]:
    """One line per servo whose frames ask for more than the servo's no-load speed (428 deg/s):
    not an error up to `LimitTable.speed_margin` times that (the servo then moves at full speed and
    lags, as the simulated one does when its torque saturates), but worth knowing before a gait goes
    to the robot. Above the margin `LimitTable.check` refuses the frames."""
    if frames.n_frames < 2:
        return []
    speed = np.abs(np.diff(frames.deg, axis=0)) / frames.period_s
    out = []
    for j in range(len(frames.servos)):
        top = MAX_SERVO_SPEED_DEG_S if limits is None else limits.limit(frames.servos[j][0]).max_speed_deg_s
        over = np.flatnonzero(speed[:, j] > top)
        if len(over):
            first, last = int(over[0]) + 1, int(over[-1]) + 1
            out.append(f"{frames.label(j)} is asked for up to {speed[:, j].max():.0f} deg/s, more than the servo's "
                       f"no-load {top:.0f} deg/s, in {len(over)} frame(s) between frame {first} "
                       f"(t = {frames.time_s[first]:.3f} s) and {last} (t = {frames.time_s[last]:.3f} s): "
                       "the servo will lag there")
    return out


# ---------------------------------------------------------------- the table of limits

#: How much faster than the servo's no-load speed a step between two frames may ask it to move
#: before `LimitTable.check` refuses the frames (x no-load speed). At 2 the servo, moving at full
#: speed, ends a frame at most one frame's travel (8.6 deg at 20 ms) behind its command and catches
#: up while the command slows: the joining windows of the paper's gait ask the knee for up to 1.2x
#: (the default gait, 520 deg/s), designs anywhere inside the default bounds for up to about 2.1x.
#: A jump the servo needs several frames for (a hand edit, a wrong column) is refused.
SPEED_MARGIN = 2.0
#: Allowed `max_step_deg` overrides, deg per frame (a servo step test: `gaitopt sysid --make-test`).
MAX_STEP_RANGE_DEG = (0.1, 45.0)


@dataclass(frozen=True)
class ServoLimit:
    """What one servo may be sent: joint limits (joint deg) and the KRS units they map to through the
    robot file's direction and trim (cut to the servo's 3500..11500), and its no-load speed (deg/s:
    servo and joint turn at the same rate)."""

    joint: str
    bus: str
    id: int
    min_deg: float
    max_deg: float
    min_units: int
    max_units: int
    max_speed_deg_s: float
    #: The servo's map (direction, trim) the unit limits come from.
    servo: ServoMap

    @property
    def label(self) -> str:
        return self.servo.label


@dataclass(frozen=True)
class LimitTable:
    """The one table of servo limits: `gaitopt export` checks the frames it writes against it, and
    `gaitopt play` every frames file before the first byte goes out (see `check`)."""

    servos: tuple[ServoLimit, ...]
    #: Refuse steps faster than speed_margin x the servo's no-load speed.
    speed_margin: float = SPEED_MARGIN
    #: When set: the largest step between two frames, deg, any servo may take instead (a step test).
    max_step_deg: float | None = None
    #: Where the limits come from (the robot file).
    source: str = ""

    def limit(self, joint: str) -> ServoLimit:
        for s in self.servos:
            if s.joint == joint:
                return s
        raise InputError(f"frames: joint '{joint}' is not a servo of the robot file "
                         f"({', '.join(s.joint for s in self.servos)})")

    def step_limit_deg(self, joint: str, period_s: float) -> float:
        """The largest step between two frames `period_s` apart that `joint`'s servo may be sent, deg."""
        if self.max_step_deg is not None:
            return self.max_step_deg
        return self.speed_margin * self.limit(joint).max_speed_deg_s * period_s

    def _columns(self, frames: Frames) -> list[ServoLimit]:
        """The limit of every column of the frames, refusing a column whose bus or ID is not the
        robot file's for its joint (its commands would reach another servo)."""
        out = []
        for joint, bus, sid in frames.servos:
            s = self.limit(joint)
            if (bus, sid) != (s.bus, s.id):
                raise InputError(f"frames: {joint} is on bus {bus}, ID {sid} in the file but on bus {s.bus}, "
                                 f"ID {s.id} in the robot file ({self.source or 'robot file'}): the commands would "
                                 "reach another servo")
            out.append(s)
        return out

    def check_degrees(self, frames: Frames) -> None:
        """Export's check of the joint degrees it converts: first servo (in column order) with a frame
        outside its joint limits, or whose units fall outside the servo's range."""
        for j, s in enumerate(self._columns(frames)):
            deg = frames.deg[:, j]
            bad = np.flatnonzero((deg < s.min_deg - 1e-9) | (deg > s.max_deg + 1e-9))
            if len(bad):
                k = int(bad[0])
                raise InputError(f"frame {k} (t = {frames.time_s[k]:.3f} s): {s.label} at {deg[k]:.2f} deg is "
                                 f"outside its limits {s.min_deg:g}..{s.max_deg:g} deg")
            units = frames.units[:, j]
            bad = np.flatnonzero((units < KRS_MIN_UNITS) | (units > KRS_MAX_UNITS))
            if len(bad):
                k = int(bad[0])
                raise InputError(f"frame {k} (t = {frames.time_s[k]:.3f} s): {s.label} at {units[k]} units is "
                                 f"outside the servo's range {KRS_MIN_UNITS}..{KRS_MAX_UNITS} (check its trim and "
                                 "direction)")

    def check(self, frames: Frames) -> None:
        """Everything a frames file must pass before anything is sent, as one-line InputErrors naming
        the servo and the frame: every column is a servo of the robot file on its own bus and ID;
        every position (the units sent) inside the joint's limits after the file's trim and
        direction; every step between two frames no faster than `step_limit_deg` allows."""
        check_frames(frames)
        columns = self._columns(frames)
        lo = np.array([s.min_units for s in columns])
        hi = np.array([s.max_units for s in columns])
        outside = (frames.units < lo) | (frames.units > hi)
        if outside.any():
            k, j = map(int, np.argwhere(outside)[0])  # the earliest frame, then column order
            s, u = columns[j], int(frames.units[k, j])
            more = int(outside.sum()) - 1
            raise InputError(f"frame {k} (t = {frames.time_s[k]:.3f} s): {s.label} at {u} units "
                             f"({float(s.servo.joint_deg(u)):.1f} deg) is outside its limits {s.min_deg:g}..{s.max_deg:g} "
                             f"deg ({s.min_units}..{s.max_units} units with trim {s.servo.trim_deg:g} deg, direction "
                             f"{s.servo.direction:+d})" + (f"; {more} more position(s) outside" if more else "")
                             + "; nothing was sent")
        if frames.n_frames < 2:
            return
        step = np.abs(np.diff(frames.units.astype(float), axis=0)) / UNITS_PER_DEG
        allowed = np.array([self.step_limit_deg(s.joint, frames.period_s) for s in columns])
        # One unit of slack: two positions each rounded to whole units can be a unit further apart.
        fast = step > allowed + 1.0 / UNITS_PER_DEG + 1e-9
        if fast.any():
            i, j = map(int, np.argwhere(fast)[0])
            k, s = i + 1, columns[j]
            why = (f"more than the {allowed[j]:.1f} deg per frame allowed (max step)" if self.max_step_deg is not None
                   else f"{step[i, j] / frames.period_s:.0f} deg/s, more than {self.speed_margin:g} x the servo's "
                        f"no-load {s.max_speed_deg_s:.0f} deg/s (at most {allowed[j]:.1f} deg per "
                        f"{frames.period_s * 1e3:g} ms frame)")
            raise InputError(f"frame {k} (t = {frames.time_s[k]:.3f} s): {s.label} steps {step[i, j]:.1f} deg "
                             f"({int(frames.units[k - 1, j])} -> {int(frames.units[k, j])} units) from frame {k - 1} "
                             f"in {frames.period_s * 1e3:g} ms: {why}; nothing was sent")


def limit_table(robot: "RobotFile | list[ServoMap] | tuple[ServoMap, ...]", servo=None,
                speed_margin: float = SPEED_MARGIN, max_step_deg: float | None = None) -> LimitTable:
    """The table of limits of a robot file's servos (or of a list of servo maps): joint limits, the
    KRS units they give through each servo's direction and trim, and the servo's no-load speed
    (`servo`: a `gaitopt.robot.parameters.ServoParams`, default the KRS-2552RHV datasheet's)."""
    from ..robot.parameters import ServoParams

    servo = servo or ServoParams()
    speed = math.degrees(servo.speed_limit_rad_s)
    check_number("speed_margin", speed_margin, 1.0, 10.0, unit="x no-load speed")
    if max_step_deg is not None:
        max_step_deg = check_number("max-step-deg", max_step_deg, *MAX_STEP_RANGE_DEG, unit="deg")
    maps = robot.servos if isinstance(robot, RobotFile) else tuple(robot)
    rows = []
    for m in maps:
        ends = m.units(np.array([m.min_deg, m.max_deg]))
        rows.append(ServoLimit(joint=m.joint, bus=m.bus, id=m.id, min_deg=m.min_deg, max_deg=m.max_deg,
                               min_units=max(int(ends.min()), KRS_MIN_UNITS), max_units=min(int(ends.max()), KRS_MAX_UNITS),
                               max_speed_deg_s=speed, servo=m))
    return LimitTable(servos=tuple(rows), speed_margin=float(speed_margin), max_step_deg=max_step_deg,
                      source=robot.source if isinstance(robot, RobotFile) else "")


# ---------------------------------------------------------------- files


def frames_to_csv(frames: Frames) -> str:
    """CSV text: a header line, then one row per frame and servo (columns in CSV_COLUMNS)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_COLUMNS)
    for k in range(frames.n_frames):
        for j, (joint, bus, sid) in enumerate(frames.servos):
            w.writerow([k, f"{frames.time_s[k]:.3f}", joint, bus, sid, int(frames.units[k, j]), f"{frames.deg[k, j]:.4f}"])
    return buf.getvalue()


def frames_to_json(frames: Frames) -> str:
    payload = {
        "format": FRAMES_FORMAT, "version": 1, "period_s": frames.period_s, "sample": frames.sample,
        "robot": frames.robot, "foot": frames.foot, "units": "KRS position units (7500 neutral, 3500..11500)",
        "deg": "joint angle, deg", **frames.extra,
        "servos": [{"joint": j, "bus": b, "id": i} for j, b, i in frames.servos],
        "frames": [{"frame": k, "time_s": round(float(frames.time_s[k]), 6), "units": [int(u) for u in frames.units[k]],
                    "deg": [round(float(d), 4) for d in frames.deg[k]]} for k in range(frames.n_frames)],
    }
    return json.dumps(payload, indent=1) + "\n"


def write_frames(path: str | Path, frames: Frames, fmt: str | None = None) -> Path:
    """Write frames as CSV or JSON (`fmt`, else from the suffix, else CSV), atomically."""
    path = Path(path)
    fmt = fmt or ("json" if path.suffix.lower() == ".json" else "csv")
    check_choice("format", fmt, FILE_FORMATS)
    text = frames_to_csv(frames) if fmt == "csv" else frames_to_json(frames)
    tmp = path.with_name(path.name + ".tmp")
    try:
        tmp.write_text(text)
        tmp.replace(path)
    except OSError as exc:
        raise InputError(f"output: cannot write '{path}': {exc.strerror}") from None
    return path


def _frames_from_rows(rows: list[dict], where: str) -> Frames:
    if not rows:
        raise InputError(f"{where}: no frame rows")
    servos: list[tuple[str, str, int]] = []
    by_frame: dict[int, list] = {}
    times: dict[int, float] = {}
    for n, row in enumerate(rows, start=2):
        try:
            k = int(row["frame"])
            t = float(row["time_s"])
            sid = int(row["id"])
            units = int(row["units"])
            deg = float(row["deg"])
        except (TypeError, ValueError):
            raise InputError(f"{where}: line {n} is not frame,time_s,joint,bus,id,units,deg numbers") from None
        key = (row["joint"], row["bus"], sid)
        if k == 0:
            servos.append(key)
        by_frame.setdefault(k, []).append((key, units, deg))
        times.setdefault(k, t)
    order = sorted(by_frame)
    if order != list(range(len(order))):
        raise InputError(f"{where}: frames must be numbered 0, 1, 2, ... without gaps")
    units = np.zeros((len(order), len(servos)), dtype=int)
    degs = np.zeros((len(order), len(servos)))
    for k in order:
        entries = by_frame[k]
        if [e[0] for e in entries] != servos:
            raise InputError(f"{where}: frame {k} does not list the same servos in the same order as frame 0")
        units[k] = [e[1] for e in entries]
        degs[k] = [e[2] for e in entries]
    t = np.array([times[k] for k in order])
    period = float(t[1] - t[0]) if len(t) > 1 else DEFAULT_PERIOD_S
    return Frames(period_s=period, time_s=t, servos=tuple(servos), units=units, deg=degs)


def read_frames(path: str | Path) -> Frames:
    """Read a frames file written by `write_frames` (or by hand in the same format), and check it."""
    path = Path(path)
    where = f"frames '{path}'"
    text = read_user_file(path, "frames")
    if text.lstrip().startswith("{"):
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise InputError(f"{where}: not valid JSON ({exc.msg} at line {exc.lineno})") from None
        if data.get("format") != FRAMES_FORMAT:
            raise InputError(f"{where}: 'format' must be '{FRAMES_FORMAT}'")
        try:
            servos = tuple((str(s["joint"]), str(s["bus"]), int(s["id"])) for s in data["servos"])
            units = np.array([[int(u) for u in f["units"]] for f in data["frames"]], dtype=int)
            degs = np.array([[float(d) for d in f["deg"]] for f in data["frames"]], dtype=float)
            t = np.array([float(f["time_s"]) for f in data["frames"]])
            period = float(data["period_s"])
        except (KeyError, TypeError, ValueError):
            raise InputError(f"{where}: needs servos [{{joint, bus, id}}], period_s and frames "
                             "[{time_s, units, deg}] with one number per servo") from None
        if units.ndim != 2 or units.shape[1] != len(servos) or degs.shape != units.shape:
            raise InputError(f"{where}: every frame must give one position per servo ({len(servos)})")
        frames = Frames(period_s=period, time_s=t, servos=servos, units=units, deg=degs,
                        sample=str(data.get("sample", "")), robot=str(data.get("robot", "")),
                        foot=str(data.get("foot", "")))
    else:
        reader = csv.DictReader(io.StringIO(text))
        if reader.fieldnames is None or tuple(reader.fieldnames) != CSV_COLUMNS:
            raise InputError(f"{where}: the header must be {','.join(CSV_COLUMNS)}")
        frames = _frames_from_rows(list(reader), where)
    check_frames(frames)
    return frames

