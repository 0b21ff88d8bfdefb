"""Playing servo frames on the robot over ICS: read the pose, ramp to frame 0, stream, stop safely.

What `play` does, in order:

1. Reads the robot's current pose, servo by servo, with the ICS free command (target 0: the
   servo replies with its position and turns its torque off), and at once sends that position
   back as the servo's target, so each servo is limp only between those two commands (about a
   millisecond at 115200 baud). ICS 3.5 has no other way to read a position without moving.
2. Ramps from that pose to frame 0 in straight lines, no faster than `ramp_speed_deg_s`
   (wall-clock, default 30 deg/s), one ramp frame per period.
3. Streams the frames, one every `period_s / speed` s: every servo of a frame gets its position
   command and its reply is read and checked before the next servo is addressed.
4. Stops on Ctrl-C or on a failure of the line (no echo, no reply, a wrong reply): nothing more
   is sent and every servo holds the last position it was sent (ICS servos keep their target
   until told otherwise; play never frees them at the end). Ctrl-C in the middle of a frame first
   finishes that frame, so the pose held is one of the trajectory's; a second Ctrl-C stops at
   once. A failure stops at the servo that failed: the rest of that frame is not sent.
   Either raises `PlaybackStopped` with a one-line message saying where it stopped.

`dry_run` prints what would be sent, frame by frame, without opening any port.

Before either sends or prints a frame, the frames are checked against the robot file's table of
limits (`krs.LimitTable.check`, the table `gaitopt export` checks against too): every column a
servo of the robot file on its own bus and ID, every position inside the joint's limits after
the file's trim and direction, and every step between two frames no faster than the servo can
move (its no-load speed times `krs.SPEED_MARGIN`, at the file's own frame period whatever the
playback speed). A file that fails is refused whole with a one-line InputError naming the servo
and the frame; nothing is sent.

Timing: frames are paced by `clock` and `sleep` (time.monotonic and time.sleep; tests pass
their own). A frame that starts a whole period after it was due counts as late; the report
gives the number of late frames and the longest time one frame took on the line, since 17
commands at 115200 baud with a USB adapter's latency can take longer than 20 ms.

The log (`log=`, a CSV file object) gets one row per command with the servo's reply: columns
LOG_COLUMNS, `time_s` from the start of the ramp when the command was sent, positions in KRS
units and in servo degrees ((units - 7500) / 29.63, the servo's own angle: no direction or trim
applied). `gaitopt sysid` reads it (one servo's rows, by `--joint`).
"""

from __future__ import annotations

import csv
import math
import sys
import time
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError, check_number
from .ics import FREE_POSITION, ICSError, ServoBus, encode_position
from .krs import KRS_MAX_UNITS, KRS_MIN_UNITS, UNITS_PER_DEG, Frames, LimitTable, limit_table, load_robot, units_to_deg

#: Ramp speed from the robot's pose to frame 0, deg/s (wall clock).
DEFAULT_RAMP_SPEED_DEG_S = 30.0
#: Allowed playback speeds (1 = real time; below 1 is slow motion).
SPEED_RANGE = (0.05, 1.0)
LOG_COLUMNS = ("time_s", "phase", "frame", "joint", "bus", "id", "commanded_units", "measured_units",
               "commanded_deg", "measured_deg")


class PlaybackStopped(Exception):
    """Playback stopped before the end (Ctrl-C or a line failure); the message is one line."""

    def __init__(self, message: str, interrupted: bool = False, report: "PlayReport | None" = None):
        super().__init__(message)
        self.interrupted = interrupted
        self.report = report


@dataclass
class PlayReport:
    """What a playback did."""

    #: Walk frames sent completely.
    frames_sent: int = 0
    ramp_frames: int = 0
    #: Frames that started a whole period (or more) after they were due.
    late_frames: int = 0
    #: Longest time one frame took on the line, s.
    worst_frame_s: float = 0.0
    #: The pose read before the ramp: KRS units per servo, in the frames' servo order.
    start_units: list[int] = field(default_factory=list)
    #: Last position sent to every servo, KRS units (what they hold now).
    last_units: list[int] = field(default_factory=list)


def parse_ports(port_args: list[str] | None, frames: Frames) -> dict[str, str]:
    """`--port DEV` (one line for every servo) or `--port BUS=DEV` per bus -> {bus: device}."""
    buses = list(dict.fromkeys(bus for _, bus, _ in frames.servos))
    if not port_args:
        raise InputError("port: give --port DEV, or --port BUS=DEV for each bus (" + ", ".join(buses) + ")")
    named, plain = {}, []
    for arg in port_args:
        bus, sep, dev = arg.partition("=")
        if sep and "://" not in bus:
            if bus not in buses:
                raise InputError(f"port: bus '{bus}' is not one of the frames' buses ({', '.join(buses)})")
            if not dev:
                raise InputError(f"port: '{arg}' gives no device after '='")
            named[bus] = dev
        else:
            plain.append(arg)
    if plain and named:
        raise InputError("port: give either one --port DEV or one --port BUS=DEV per bus, not both")
    if len(plain) > 1:
        raise InputError("port: several devices without a bus name; write them as --port BUS=DEV")
    if plain:
        ids: dict[int, str] = {}
        for joint, bus, sid in frames.servos:
            if sid in ids and len(buses) > 1:
                raise InputError(f"port: {ids[sid]} and {joint} both have ID {sid} (on different buses); "
                                 f"one device cannot reach both: give --port BUS=DEV for {', '.join(buses)}")
            ids[sid] = joint
        return {bus: plain[0] for bus in buses}
    missing = [b for b in buses if b not in named]
    if missing:
        raise InputError(f"port: no device for bus {', '.join(missing)} (give --port {missing[0]}=DEV)")
    return named


def check_speed(speed: float) -> float:
    return check_number("speed", speed, *SPEED_RANGE, unit="x real time")


def ramp(start_units, target_units, step_deg: float) -> np.ndarray:
    """Straight-line frames from `start_units` towards `target_units`, each servo moving at most
    `step_deg` per frame: (n, n_servos) units, ending one step before the target (which is sent next)."""
    start = np.asarray(start_units, dtype=float)
    target = np.asarray(target_units, dtype=float)
    largest_deg = float(np.abs(target - start).max()) / UNITS_PER_DEG if len(start) else 0.0
    n = int(math.ceil(largest_deg / step_deg - 1e-9))
    if n <= 1:
        return np.zeros((0, len(start)), dtype=int)
    r = np.arange(1, n)[:, None] / n
    return np.rint(start + r * (target - start)).astype(int)


class _Player:
    def __init__(self, frames: Frames, buses: dict[str, ServoBus], speed: float, ramp_speed_deg_s: float,
                 log, clock, sleep):
        self.frames = frames
        self.buses = buses
        self.interval_s = frames.period_s / speed
        self.ramp_step_deg = ramp_speed_deg_s * self.interval_s
        self.clock = clock
        self.sleep = sleep
        self.writer = csv.writer(log, lineterminator="\n") if log is not None else None
        if self.writer is not None:
            self.writer.writerow(LOG_COLUMNS)
        self.report = PlayReport(last_units=[0] * len(frames.servos))
        #: A first Ctrl-C arrived during a command (the frame is being finished).
        self.interrupted = False
        self.t0 = clock()

    def _log(self, t: float, phase: str, k: int, j: int, commanded: int, measured: int) -> None:
        if self.writer is None:
            return
        joint, bus, sid = self.frames.servos[j]
        self.writer.writerow([f"{t:.6f}", phase, k, joint, bus, sid, commanded, measured,
                              f"{units_to_deg(commanded):.4f}", f"{units_to_deg(measured):.4f}"])

    def _command(self, j: int, position: int, phase: str, k: int) -> int:
        joint, bus, sid = self.frames.servos[j]
        t = self.clock() - self.t0
        try:
            measured = self.buses[bus].transact(sid, position)
        except ICSError as exc:
            raise type(exc)(f"{joint}: {exc}") from None
        if position != FREE_POSITION:
            self.report.last_units[j] = position
            self._log(t, phase, k, j, position, measured)
        return measured

    def _finish(self, j: int, position: int, phase: str, k: int) -> int:
        """One command that a first Ctrl-C does not cut: the command is sent again (same target)
        and `self.interrupted` set for the caller; a second Ctrl-C stops at once."""
        while True:
            try:
                return self._command(j, position, phase, k)
            except KeyboardInterrupt:
                if self.interrupted:
                    raise
                self.interrupted = True

    def read_pose(self) -> list[int]:
        pose = []
        for j in range(len(self.frames.servos)):
            current = self._finish(j, FREE_POSITION, "pose", 0)
            if not KRS_MIN_UNITS <= current <= KRS_MAX_UNITS:
                raise PlaybackStopped(f"{self.frames.label(j)} reports position {current}, outside "
                                      f"{KRS_MIN_UNITS}..{KRS_MAX_UNITS}: it is left free, nothing was played")
            self._finish(j, current, "pose", 0)  # hold where it is: torque back on
            pose.append(current)
            if self.interrupted:
                raise KeyboardInterrupt
        self.report.start_units = pose
        return pose

    def send_frame(self, units, phase: str, k: int) -> bool:
        """Send one frame; True when a Ctrl-C came during it (the frame was still finished)."""
        start = self.clock()
        for j in range(len(units)):  # a Ctrl-C finishes the frame first
            self._finish(j, int(units[j]), phase, k)
        self.report.worst_frame_s = max(self.report.worst_frame_s, self.clock() - start)
        return self.interrupted

    def wait(self, due: float) -> None:
        now = self.clock()
        if now - due >= self.interval_s:
            self.report.late_frames += 1
        elif due > now:
            self.sleep(due - now)


def _where(phase: str, k: int, frames: Frames) -> str:
    if phase == "walk":
        return f"frame {k} (t = {frames.time_s[k]:.3f} s)"
    return f"ramp step {k} (on the way to frame 0)" if phase == "ramp" else "reading the pose"


def check_safe(frames: Frames, limits: LimitTable | None = None) -> LimitTable:
    """Refuse frames that could harm the robot (see the module docstring); `limits` default: the
    packaged KHR-3HV robot file's table. Returns the table checked against."""
    limits = limits if limits is not None else limit_table(load_robot())
    limits.check(frames)
    return limits


def play(frames: Frames, buses: dict[str, ServoBus], speed: float = 1.0,
         ramp_speed_deg_s: float = DEFAULT_RAMP_SPEED_DEG_S, log=None, clock=time.monotonic,
         sleep=time.sleep, limits: LimitTable | None = None) -> PlayReport:
    """Play frames on the servos of `buses` ({bus name: ServoBus}), after `check_safe(frames, limits)`;
    see the module docstring."""
    check_safe(frames, limits)
    speed = check_speed(speed)
    missing = sorted({bus for _, bus, _ in frames.servos} - set(buses))
    if missing:
        raise InputError(f"port: no bus given for {', '.join(missing)}")
    p = _Player(frames, buses, speed, ramp_speed_deg_s, log, clock, sleep)
    phase, k = "pose", 0
    held = "the pose they were read at"
    try:
        pose = p.read_pose()
        steps = ramp(pose, frames.units[0], p.ramp_step_deg)
        p.report.ramp_frames = len(steps)
        schedule = [("ramp", i, steps[i]) for i in range(len(steps))]
        schedule += [("walk", i, frames.units[i]) for i in range(frames.n_frames)]
        start = p.clock()
        for n, (phase, k, units) in enumerate(schedule):
            p.wait(start + n * p.interval_s)
            interrupted = p.send_frame(units, phase, k)
            held = _where(phase, k, frames)
            if phase == "walk":
                p.report.frames_sent = k + 1
            if interrupted:
                raise KeyboardInterrupt
    except KeyboardInterrupt:
        raise PlaybackStopped(f"interrupted at {_where(phase, k, frames)}: stopped sending; the servos hold {held}",
                              interrupted=True, report=p.report) from None
    except ICSError as exc:
        raise PlaybackStopped(f"{exc}; stopped at {_where(phase, k, frames)}: nothing more was sent, every servo "
                              "holds the last position it was sent", report=p.report) from None
    return p.report


def _step_words(limits: LimitTable, frames: Frames) -> str:
    if limits.max_step_deg is not None:
        return f"steps of at most {limits.max_step_deg:g} deg per frame (max step)"
    top = max(s.max_speed_deg_s for s in limits.servos)
    return (f"steps within {limits.speed_margin:g} x the servo's no-load {top:.0f} deg/s "
            f"({limits.speed_margin * top * frames.period_s:.1f} deg per {frames.period_s * 1e3:g} ms frame)")


def dry_run(frames: Frames, speed: float = 1.0, ramp_speed_deg_s: float = DEFAULT_RAMP_SPEED_DEG_S,
            out=None, limits: LimitTable | None = None) -> int:
    """Print what `play` would send, without any port, after the same `check_safe(frames, limits)`;
    returns the number of lines printed."""
    limits = check_safe(frames, limits)
    out = out or sys.stdout
    speed = check_speed(speed)
    interval = frames.period_s / speed
    buses = list(dict.fromkeys(bus for _, bus, _ in frames.servos))
    joint, bus, sid = frames.servos[0]
    example = encode_position(sid, int(frames.units[0, 0]))
    lines = [
        f"dry run: {frames.n_frames} frames of {len(frames.servos)} servos on bus {', '.join(buses)}, one every "
        f"{interval * 1e3:g} ms ({frames.n_frames * interval:.2f} s at speed {speed:g}); ICS 3.5, 115200 8E1; "
        f"checked: within the joint limits of {limits.source or 'the robot file'}, " + _step_words(limits, frames),
        f"each command is 3 bytes 0x80|id, pos>>7, pos&0x7f; e.g. {joint} (bus {bus}, ID {sid}) to "
        f"{frames.units[0, 0]}: {' '.join(f'{b:02x}' for b in example)}; each reply is read and checked",
        f"first: read every servo with the free command (target 0) and hold it there, then ramp to frame 0 at "
        f"<= {ramp_speed_deg_s:g} deg/s (not shown: a dry run reads no servo)",
        "frame  time_s  " + " ".join(f"{b}:{i}" for _, b, i in frames.servos),
    ]
    for k in range(frames.n_frames):
        lines.append(f"{k:5d} {frames.time_s[k]:7.3f}  " + " ".join(str(int(u)) for u in frames.units[k]))
    out.write("\n".join(lines) + "\n")
    return len(lines)
