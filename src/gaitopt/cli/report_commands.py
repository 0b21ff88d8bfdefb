"""Sub-commands `report`, `video`, `view` and `log`: what a researcher looks at after a run."""

from __future__ import annotations

import os
import re
import sys
from pathlib import Path

from ..errors import InputError
from ..robot.parameters import FOOT_NAMES
from .common import (add_frames_argument, add_gait_arguments, add_output_argument, add_progress_argument,
                     frames_verify_path, load_gait, parse_number, progress_bar, shows_progress)


def register(sub) -> None:
    """Add the report, video, view and log sub-commands to the `gaitopt` parser."""
    from ..report.recording import DEFAULT_FRAME_HZ, FRAME_HZ_RANGE
    from ..report.video import DEFAULT_FPS, DEFAULT_HEIGHT, DEFAULT_VIEW, DEFAULT_WIDTH, VIEWS

    size = f"{DEFAULT_WIDTH}x{DEFAULT_HEIGHT}"
    p = sub.add_parser("report", help="write RUN_DIR/report/index.html: table, figures, video, 3-D replay")
    p.add_argument("run_dir", nargs="?", metavar="RUN_DIR", help="a run directory (run.db), or a folder of run directories")
    p.add_argument("--params", metavar="FILE", help="instead: the page of one design (a params file)")
    add_frames_argument(p)
    p.add_argument("--foot", choices=FOOT_NAMES, default=None, help="--params/--frames: default the file's foot, else toed")
    p.add_argument("--config", metavar="FILE.toml", default=None, help="--params/--frames: simulate under this "
                                                                      "file's [simulation] settings")
    p.add_argument("--servo", metavar="SERVO.toml", default=None, help="servo model from `gaitopt sysid`")
    add_output_argument(p, "-o", "--out", kind="dir", metavar="DIR", default=None,
                        help="--params/--frames: write DIR/index.html (default: the file's folder/report)")
    p.add_argument("--no-video", action="store_true", help="skip rendering the video")
    p.add_argument("--size", default=size, metavar="WxH", help=f"video frame size, px (default {size})")
    p.add_argument("--fps", default=str(DEFAULT_FPS), help=f"video frames per second (default {DEFAULT_FPS})")
    p.add_argument("--view", choices=tuple(VIEWS), default=DEFAULT_VIEW, help="camera of the video")
    add_progress_argument(p)
    p.set_defaults(func=cmd_report)

    p = sub.add_parser("video", help="render the walk offscreen into an MP4 (or GIF)")
    add_gait_arguments(p)
    add_output_argument(p, "-o", "--output", default="walk.mp4", metavar="FILE",
                        help="FILE.mp4 or FILE.gif (default walk.mp4)")
    p.add_argument("--gif", action="store_true", help="write an animated GIF (FILE's suffix becomes .gif)")
    p.add_argument("--size", default=size, metavar="WxH", help=f"frame size, px (default {size})")
    p.add_argument("--fps", default=None, help=f"frames per second (default {DEFAULT_FPS}; 25 for a GIF)")
    p.add_argument("--duration", default=None, metavar="SECONDS", help="render only the first SECONDS of the walk")
    p.add_argument("--view", choices=tuple(VIEWS), default=DEFAULT_VIEW, help="camera preset, tracking the robot")
    add_progress_argument(p)
    p.set_defaults(func=cmd_video)

    p = sub.add_parser("view", help="replay the walk in MuJoCo's interactive viewer (needs a display)")
    add_gait_arguments(p)
    p.add_argument("--duration", default=None, metavar="SECONDS", help="close the viewer after SECONDS (default: never)")
    p.add_argument("--speed", default="1", help="playback speed, 1 = real time")
    p.set_defaults(func=cmd_view)

    p = sub.add_parser("log", help="write the walk as a Rerun recording (.rrd): bodies and geoms, CoM, contact "
                                   "forces, CoP and support polygon, joint commands against measured angles")
    add_gait_arguments(p)
    add_output_argument(p, "-o", "--output", default="walk.rrd", metavar="FILE.rrd",
                        help="recording to write (default walk.rrd)")
    lo, hi = FRAME_HZ_RANGE
    p.add_argument("--fps", default=f"{DEFAULT_FRAME_HZ:g}",
                   help=f"3-D frames per simulated second ({lo:g}..{hi:g}, default {DEFAULT_FRAME_HZ:g}); "
                        "the time series keep every physics step")
    p.set_defaults(func=cmd_log)


def _number(name: str, text, low: float, high: float, unit: str = ""):
    return parse_number(name, text, float, low, high, unit)


def _size(text: str) -> tuple[int, int]:
    m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", text or "")
    if not m:
        raise InputError(f"size: '{text}' is not WIDTHxHEIGHT in pixels (for example 640x480)")
    return int(m.group(1)), int(m.group(2))


def _design(args):
    """(Trajectory, source description) of the gait named by RUN_DIR, --params or neither (the default gait)."""
    x, problem, source = load_gait(args)
    return problem.simulator().walk(x), source


def cmd_report(args) -> int:
    """`gaitopt report RUN_DIR`: write the offline HTML report and print its path."""
    from ..report.html import write_report

    width, height = _size(args.size)
    fps = _number("fps", args.fps, 1, 120)
    show = shows_progress(args)
    bars = {"walks_progress": progress_bar("report", "walk", show),
            "frames_progress": progress_bar("video", "frame", show)}
    if args.frames or args.params:  # one gait, no run: the same page, titled with its source
        from ..report.html import REPORT_DIR, write_gait_report

        x, problem, source = load_gait(args, allow_default=False)
        named = Path(args.frames or args.params)
        out = Path(args.out) if args.out else named.parent / REPORT_DIR
        verify = frames_verify_path(args.frames) if args.frames else None
        path = write_gait_report(problem, x, source, out, verify_json=verify, video=not args.no_video, width=width,
                                 height=height, fps=fps, view=args.view, **bars)
        print(path)
        return 0
    if not args.run_dir:
        raise InputError("source: give RUN_DIR, --params FILE or --frames FILE")
    if args.out:
        raise InputError("out: a run's report goes to RUN_DIR/report; -o is for --params or --frames")
    path = write_report(args.run_dir, video=not args.no_video, width=width, height=height, fps=fps, view=args.view,
                        **bars)
    print(path)
    return 0


def cmd_video(args) -> int:
    """`gaitopt video`: render the walk into an MP4 or GIF file."""
    from ..report.video import DEFAULT_FPS, check_video_options, write_video

    width, height = _size(args.size)
    out = Path(args.output)
    if args.gif:
        out = out.with_suffix(".gif")
    if out.suffix.lower() not in (".mp4", ".gif"):
        raise InputError(f"output: '{out}' must end in .mp4 or .gif")
    fps = _number("fps", args.fps, 1, 120) or (25.0 if out.suffix.lower() == ".gif" else float(DEFAULT_FPS))
    duration = _number("duration", args.duration, 0.001, 1e4, " s")
    check_video_options(width, height, fps, duration, args.view)
    if not out.parent.exists():
        raise InputError(f"output: folder '{out.parent}' does not exist")
    rec, source = _design(args)
    try:
        info = write_video(rec, out, width, height, fps, duration, args.view,
                           progress=progress_bar("video", "frame", shows_progress(args)))
    except RuntimeError as exc:
        raise InputError(f"{exc}; the setup of `make test` installs the EGL and OSMesa libraries") from None
    print(f"wrote {info.path}: {info.frames} frames, {info.width}x{info.height} px, {info.fps:g} fps, "
          f"{info.duration_s:.2f} s of the {source}; render {info.render_s_per_frame * 1e3:.0f} ms per frame "
          f"(MUJOCO_GL={info.backend}), encoding {info.encode_s:.1f} s")
    return 0


def cmd_view(args) -> int:
    """`gaitopt view`: replay the walk in MuJoCo's interactive viewer."""
    from ..report.viewer import NO_DISPLAY_HINT, display_available, view_walk

    duration = _number("duration", args.duration, 0.0, 1e7, " s")
    speed = _number("speed", args.speed, 0.01, 100.0)
    if not display_available():  # before simulating anything
        raise InputError(f"view: no display (DISPLAY is not set); {NO_DISPLAY_HINT}")
    if os.environ.get("MUJOCO_GL", "glfw").lower() not in ("", "glfw"):
        # An offscreen backend (egl, osmesa) was chosen when mujoco was imported; the window needs GLFW,
        # so the process becomes a fresh interpreter with the offscreen choice removed (exec, not a child:
        # tearing down an EGL context on an X display can crash at exit).
        env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
        sys.stdout.flush()
        sys.stderr.flush()
        os.execve(sys.executable, [sys.executable, "-m", "gaitopt.cli.main", *sys.argv[1:]], env)
    rec, source = _design(args)
    shown = view_walk(rec, duration_s=duration, speed=speed)
    print(f"viewer closed after {shown:.1f} s ({source})")
    # mujoco.viewer's render thread can crash while the interpreter tears down (seen as exit 139
    # under Xvfb); everything is done and flushed, so leave without the teardown.
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)


def cmd_log(args) -> int:
    """`gaitopt log`: walk the gait once and write it as a Rerun recording."""
    from ..report.recording import FRAME_HZ_RANGE, require_rerun, write_recording

    fps = _number("fps", args.fps, *FRAME_HZ_RANGE)
    out = Path(args.output)
    if out.suffix.lower() != ".rrd":
        raise InputError(f"output: '{out}' must end in .rrd")
    if not out.parent.exists():
        raise InputError(f"output: folder '{out.parent}' does not exist")
    require_rerun()  # before walking anything
    rec, source = _design(args)
    info = write_recording(rec, out, frame_hz=fps, name=source)
    print(f"wrote {info.path}: {info.frames} 3-D frames and {info.series_rows} time-series rows over "
          f"{info.duration_s:.2f} s of the {source}; {len(info.entities)} entities, {info.bytes / 1e6:.1f} MB; "
          f"open it with `rerun {info.path}`")
    return 0
