"""Sub-commands `export`, `play` and `sysid`: from a simulated gait to the real KHR-3HV.

    gaitopt export RUN_DIR | --params FILE | --frames FILE [--foot toed|flat] [--robot FILE] [--period-ms 20]
                   [--sample middle|start] [--format csv|json] -o FILE
    gaitopt play FILE --port DEV | --port BUS=DEV ... [--dry-run] [--robot FILE] [--max-step-deg D]
                 [--speed S] [--log LOG.csv]
    gaitopt sysid LOG.csv --load-inertia KGM2 [--joint NAME] [-o servo.toml]
    gaitopt sysid --make-test JOINT [--period-ms 5] -o test.csv

Bad input is one line on stderr and exit status 2 (an InputError naming the field and the
allowed range); a playback that stops early (Ctrl-C, a servo that does not answer) says where
it stopped and exits 1 (130 after Ctrl-C).

A joint-frames gait (`--frames FILE`, gait.frames: a ZMP walk) is already servo angles: its
frames are sent as they are, each at its own time (`--sample start`, the period the file's
`frame_s` unless --period-ms resamples it), with the crouch from `home` before them and the
return to `home` after, as the simulator walks them.

Export and play check frames against one table of limits (`krs.limit_table` of the robot file):
export refuses to write, and play (dry run or not) to send, a frame outside a joint's limits
(after the robot file's trim and direction) or a step faster than the servo can move
(`krs.SPEED_MARGIN` x its no-load speed); play checks the whole file before it opens a port.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

from ..errors import InputError, check_choice
from ..hardware.krs import FILE_FORMATS, SAMPLE_MODES
from ..robot.parameters import FOOT_NAMES
from .common import add_frames_argument, add_output_argument, foot_line, parse_number


def register(sub) -> None:
    """Add the export, play and sysid sub-commands to the `gaitopt` parser."""
    p = sub.add_parser("export", help="write a gait as KRS servo frames (CSV or JSON) for the real robot")
    p.add_argument("run_dir", nargs="?", metavar="RUN_DIR", help="export RUN_DIR/best.json")
    p.add_argument("--params", metavar="FILE",
                   help="JSON or TOML params file: key x, the design in its space (key space; none: Eq. 1, 16 numbers, deg)")
    add_frames_argument(p)
    p.add_argument("--foot", choices=FOOT_NAMES, default=None, help="default: the params or frames file's foot, else toed")
    p.add_argument("--robot", metavar="FILE", help="robot file read over the packaged KHR-3HV one (IDs, trims, limits)")
    p.add_argument("--period-ms", default=None, help="servo period, ms (2..100, default 20; --frames: its frame_s)")
    p.add_argument("--sample", choices=SAMPLE_MODES, default=None,
                   help="take each frame's command at the middle (default) or the start of its period "
                        "(--frames: start, the frames as they are)")
    p.add_argument("--format", choices=FILE_FORMATS, default=None, help="default: from -o's suffix, else csv")
    add_output_argument(p, "-o", "--output", required=True, metavar="FILE", help="frames file to write")
    p.set_defaults(func=cmd_export)

    p = sub.add_parser("play", help="stream a frames file to the servos over Kondo ICS 3.5 (or --dry-run)")
    p.add_argument("frames", metavar="FILE", help="frames file from `gaitopt export` (CSV or JSON)")
    p.add_argument("--port", action="append", metavar="[BUS=]DEV",
                   help="serial device or pyserial URL; once per bus as BUS=DEV when IDs repeat across buses")
    p.add_argument("--dry-run", action="store_true", help="print what would be sent; open no port")
    p.add_argument("--robot", metavar="FILE",
                   help="robot file read over the packaged KHR-3HV one: the IDs, trims and joint limits checked")
    p.add_argument("--max-step-deg", default=None, metavar="DEG",
                   help="allow steps of up to DEG between frames instead of the servo's speed limit (0.1..45; "
                        "for a servo step test from `gaitopt sysid --make-test`); joint limits still apply")
    p.add_argument("--speed", default="1", help="playback speed, 0.05..1 (1 = real time)")
    p.add_argument("--ramp-speed", default="30", metavar="DEG_S",
                   help="speed of the ramp from the robot's pose to frame 0, deg/s (1..200, default 30)")
    p.add_argument("--baud", default="115200", help="ICS baud rate: 115200 (default), 625000 or 1250000")
    p.add_argument("--timeout-ms", default="50", help="wait for each echo and reply, ms (1..5000, default 50)")
    p.add_argument("--no-echo", action="store_true", help="the adapter does not hand back the sent bytes")
    add_output_argument(p, "--log", metavar="LOG.csv",
                        help="write every command and reply (the input of `gaitopt sysid`)")
    p.set_defaults(func=cmd_play)

    p = sub.add_parser("sysid", help="identify the servo model (gain, damping, armature, friction, delay) from a log")
    p.add_argument("log", nargs="?", metavar="LOG.csv", help="time_s, commanded_deg, measured_deg of one servo")
    p.add_argument("--load-inertia", metavar="KGM2", help="inertia of the load on the servo's horn, kg*m^2")
    p.add_argument("--joint", help="the servo to use when the log holds several (a `gaitopt play --log`)")
    p.add_argument("--max-delay-ms", default="60", help="largest delay searched, ms (1..200, default 60)")
    p.add_argument("--make-test", metavar="JOINT",
                   help="instead: write a frames file that drives JOINT's servo with the test signal")
    p.add_argument("--robot", metavar="FILE", help="robot file for --make-test (the servo's bus and ID)")
    p.add_argument("--period-ms", default="5", help="frame period of --make-test, ms (2..100, default 5)")
    p.add_argument("--centre-deg", default="0", help="--make-test: joint angle the test moves about, deg")
    add_output_argument(p, "-o", "--output", metavar="FILE", help="servo.toml to write (default servo.toml); "
                        "with --make-test, the frames file")
    p.set_defaults(func=cmd_sysid)


# ---------------------------------------------------------------- export


def _design(args):
    from ..params_io import load_params

    if args.run_dir and args.params:
        raise InputError("params: give RUN_DIR or --params FILE, not both")
    if args.params:
        return load_params(args.params)
    if not args.run_dir:
        raise InputError("params: give a run directory (RUN_DIR/best.json), --params FILE or --frames FILE")
    run_dir = Path(args.run_dir)
    if not run_dir.is_dir():
        raise InputError(f"run_dir: '{run_dir}' is not a directory")
    best = run_dir / "best.json"
    if not best.is_file():
        raise InputError(f"run_dir: '{run_dir}' has no best.json (finish `gaitopt optimize --out {run_dir}`, "
                         "or give --params FILE)")
    return load_params(best)


def _frames_design(args):
    """(x, space, foot, period_s, sample) of `--frames FILE`: the frames as they are, at their own period."""
    from ..gait.frames import load_frames

    if args.run_dir or args.params:
        raise InputError("source: give one of RUN_DIR, --params FILE or --frames FILE")
    gait = load_frames(args.frames)
    if args.sample == "middle":
        raise InputError("sample: the frames of --frames are servo angles already and are sent at their own "
                         "times (start); give no --sample middle with them")
    period_ms = gait.frame_s * 1e3 if args.period_ms is None else args.period_ms
    period_s = parse_number("period-ms", str(period_ms), float, 2, 100, " ms") / 1e3
    return np.zeros(0), gait, args.foot or gait.foot or "toed", period_s, "start"


def cmd_export(args) -> int:
    from ..gait.space import GYRO_VARIABLES, has_step_timing
    from ..hardware import krs
    from ..params_io import gait_space_of
    from ..robot.foot_design import describe_foot

    if args.frames:
        x, space, foot, period_s, sample = _frames_design(args)
    else:
        x, data = _design(args)
        foot = args.foot or data.get("foot", "toed")
        space = gait_space_of(data)
        period_s = parse_number("period-ms", args.period_ms or "20", float, 2, 100, " ms") / 1e3
        sample = args.sample or "middle"
    check_choice("foot", foot, FOOT_NAMES)
    if space.codesign == "foot" and foot != "toed":
        raise InputError(f"foot: the design co-designs the toed foot (space.codesign = foot); '{foot}' does not apply")
    robot = krs.load_robot(args.robot)
    frames = krs.walk_frames(x, robot, period_s=period_s, foot=foot, sample=sample, space=space)
    if args.frames:
        frames.extra["gait"] = space.describe()
    designed = space.foot_params(x)
    if designed is not None:  # the servos take the gait's joints only: say which foot they were designed for
        frames.extra["foot_params"] = describe_foot(designed)
    limits = krs.limit_table(robot)
    limits.check(frames)  # what `gaitopt play` will check: refuse here rather than write it
    out = krs.write_frames(args.output, frames, args.format)
    gains = space.gyro_gains_s(x)
    if gains is not None:
        names = [v[0] for v in GYRO_VARIABLES]
        print("gaitopt: warning: the frames are the gait's feed-forward commands; its gyro feedback ("
              + ", ".join(f"{n} = {g:.4f}" for n, g in zip(names, gains))
              + ") must be set in the robot's own gyro mixing", file=sys.stderr)
    heading = space.heading_gain(x)
    if heading is not None:
        print(f"gaitopt: warning: the frames are feed-forward; its heading hold (heading_knee = {heading:.3f} deg/deg: "
              "the knees moved apart by that times the heading turned) needs a yaw-rate gyro and the robot's own "
              "controller", file=sys.stderr)
    if has_step_timing(space.stabilizer):
        print("gaitopt: warning: the frames are the plan as timed; its step timing (a swing foot that lands early "
              "moves the frames on to that step's touchdown) needs foot contact sensors and the robot's own "
              "controller", file=sys.stderr)
    for line in krs.speed_warnings(frames, limits):
        print(f"gaitopt: warning: {line}", file=sys.stderr)
    if designed is not None:
        print(f"gaitopt: note: the frames were designed for a {foot_line(describe_foot(designed))}; "
              "build the robot's feet to it", file=sys.stderr)
    print(f"wrote {out}: {frames.n_frames} frames every {period_s * 1e3:g} ms (0..{frames.time_s[-1]:.2f} s), "
          f"{len(frames.servos)} servos of {robot.name} on bus {', '.join(robot.buses)}, "
          f"KRS units {frames.units.min()}..{frames.units.max()}; robot file {robot.source}")
    return 0


# ---------------------------------------------------------------- play


def cmd_play(args) -> int:
    import serial

    from ..hardware import ics, krs, player

    frames = krs.read_frames(args.frames)
    speed = player.check_speed(parse_number("speed", args.speed, float, *player.SPEED_RANGE))
    ramp_speed = parse_number("ramp-speed", args.ramp_speed, float, 1, 200, " deg/s")
    max_step = parse_number("max-step-deg", args.max_step_deg, float, *krs.MAX_STEP_RANGE_DEG, " deg")
    # Before any port is opened: the whole file against the robot file's limits and the servo's speed.
    limits = player.check_safe(frames, krs.limit_table(krs.load_robot(args.robot), max_step_deg=max_step))
    if args.dry_run:
        player.dry_run(frames, speed=speed, ramp_speed_deg_s=ramp_speed, limits=limits)
        return 0
    baud = parse_number("baud", args.baud, int)
    check_choice("baud", baud, ics.ICS_BAUDRATES)
    timeout_s = parse_number("timeout-ms", args.timeout_ms, float, 1, 5000, " ms") / 1e3
    devices = player.parse_ports(args.port, frames)
    buses, opened = {}, {}
    log = None
    try:
        for bus, dev in devices.items():
            if dev not in opened:
                try:
                    opened[dev] = ics.ServoBus.open(dev, echo=not args.no_echo, name=bus, baudrate=baud,
                                                    timeout_s=timeout_s)
                except (serial.SerialException, ValueError, OSError) as exc:
                    raise InputError(f"port: cannot open '{dev}': {exc}") from None
            buses[bus] = opened[dev]
        if args.log:
            try:
                log = open(args.log, "w", newline="")
            except OSError as exc:
                raise InputError(f"log: cannot write '{args.log}': {exc.strerror}") from None
        try:
            report = player.play(frames, buses, speed=speed, ramp_speed_deg_s=ramp_speed, log=log, limits=limits)
        except player.PlaybackStopped as stop:
            print(f"gaitopt: stopped: {stop}", file=sys.stderr)
            return 130 if stop.interrupted else 1
    finally:
        if log is not None:
            log.close()
        for bus in opened.values():
            bus.close()
    print(f"played {report.frames_sent} frames after a ramp of {report.ramp_frames}; late frames "
          f"{report.late_frames}, longest frame on the line {report.worst_frame_s * 1e3:.1f} ms; "
          "the servos hold the last frame")
    return 0


# ---------------------------------------------------------------- sysid


def cmd_sysid(args) -> int:
    from ..hardware import krs, sysid

    if args.make_test:
        if args.log:
            raise InputError("make-test: writes a test signal; give no LOG.csv with it")
        if not args.output:
            raise InputError("output: --make-test needs -o FILE (the frames file to write)")
        period_s = parse_number("period-ms", args.period_ms, float, 2, 100, " ms") / 1e3
        centre = parse_number("centre-deg", args.centre_deg, float, -135, 135, " deg")
        robot = krs.load_robot(args.robot)
        servo = robot.servo(args.make_test)
        t, cmd = sysid.excitation(period_s, centre)
        frames = krs.frames_from_deg(cmd[:, None], t, robot, [servo.joint], period_s, robot=robot.name,
                                     sample="test signal")
        out = krs.write_frames(args.output, frames)
        step = float(np.abs(np.diff(frames.deg[:, 0])).max())  # the test's largest step, joint deg
        print(f"wrote {out}: the test signal for {servo.label}, {frames.n_frames} frames every "
              f"{period_s * 1e3:g} ms ({t[-1]:.1f} s) about {centre:g} deg; its steps (up to {step:.1f} deg in one "
              f"frame) outrun the servo on purpose, so play it with `gaitopt play {out} --port {servo.bus}=DEV "
              f"--max-step-deg {math.ceil(step - 1e-9)} --log LOG.csv`")
        return 0
    if not args.log:
        raise InputError("log: give LOG.csv (time_s, commanded_deg, measured_deg), or --make-test JOINT")
    if args.load_inertia is None:
        raise InputError("load-inertia: give the inertia of the load on the servo, kg*m^2 (0..1; "
                         "a bar of m kg and L m about its centre: m*L^2/12)")
    load = parse_number("load-inertia", args.load_inertia, float, 0, 1, " kg*m^2")
    if load <= 0:
        raise InputError(f"load-inertia: {args.load_inertia} is outside the allowed range (0, 1] kg*m^2")
    max_delay_s = parse_number("max-delay-ms", args.max_delay_ms, float, 1, 200, " ms") / 1e3
    log = sysid.read_log(args.log, joint=args.joint)
    result = sysid.fit_servo(log, load, max_delay_s=max_delay_s)
    out = sysid.write_servo_toml(args.output or "servo.toml", result)
    print(sysid.result_table(result))
    sigma = ", ".join(f"{k} {100 * v:.1f} %" for k, v in result.relative_sigma.items())
    print(f"relative 1-sigma: {sigma}")
    print(f"wrote {out}")
    return 0
