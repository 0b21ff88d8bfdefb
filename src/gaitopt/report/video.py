"""Offscreen video of a walk: `mujoco.Renderer`, a tracking camera, real time, MP4 or GIF.

MuJoCo picks its OpenGL backend from MUJOCO_GL when it is first imported, so frames are rendered
in a child process (the script `_render.py`) started with MUJOCO_GL=egl and, when no EGL context
can be made, again with MUJOCO_GL=osmesa; a MUJOCO_GL the user set is used alone. The child gets
the recorded motion (joint positions at every physics step, .npz) and the scene (MJCF), renders
and encodes; a GL crash cannot take the calling process (an optimization run, say) with it.
Given a `progress` callback, the child reports each frame as it is rendered (a line on its stdout).

Frame k shows the state at t = k / fps: the video runs in real time and has floor(duration * fps)
frames. The camera keeps a fixed direction and follows the CoM averaged over one gait cycle.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import tempfile
import threading
from pathlib import Path

from ..errors import InputError, check_choice, check_number
from ._render import (  # noqa: F401  (re-exported: the rendering API lives in _render)
    DEFAULT_FPS,
    DEFAULT_HEIGHT,
    DEFAULT_VIEW,
    DEFAULT_WIDTH,
    LOOKAT_HEIGHT_M,
    NO_GL_STATUS,
    PROGRESS_PREFIX,
    VIEWS,
    Motion,
    VideoInfo,
    follow_track,
    frame_count,
    render_frames,
    write_video_here,
)

#: Largest frame side, px (the offscreen buffer is enlarged to the frame size).
MAX_SIDE = 1920
#: Backends tried in order when MUJOCO_GL is not set.
BACKENDS = ("egl", "osmesa")
_CHILD = Path(__file__).with_name("_render.py")


def check_video_options(width: int, height: int, fps: float, duration_s: float | None = None,
                        view: str = DEFAULT_VIEW) -> None:
    """Validate frame size (even, 16..1920 px), fps (1..120) and duration (> 0 s); InputError if bad."""
    for name, value in (("width", width), ("height", height)):
        if not isinstance(value, int) or not 16 <= value <= MAX_SIDE or value % 2:
            raise InputError(f"{name}: {value} is not allowed (an even number of pixels, 16..{MAX_SIDE})")
    check_number("fps", fps, 1, 120, unit="frames per second")
    if duration_s is not None and not (math.isfinite(duration_s) and duration_s > 0):
        raise InputError(f"duration: {duration_s} is not allowed (a positive number of seconds)")
    check_choice("view", view, VIEWS)


def _run_child(job: dict, env: dict, timeout_s: float, progress) -> tuple[int, str, str]:
    """Run the render script on `job`: (exit status, stdout less its progress lines, stderr); each progress
    line ("frames DONE TOTAL", _render.PROGRESS_PREFIX) is passed to `progress(done, total)` as it comes.
    subprocess.TimeoutExpired after `timeout_s` seconds (the child is killed)."""
    with tempfile.TemporaryFile(mode="w+") as err:
        proc = subprocess.Popen([sys.executable, str(_CHILD)], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                stderr=err, env=env, text=True)
        fired = threading.Event()

        def kill() -> None:
            fired.set()
            proc.kill()

        watchdog = threading.Timer(timeout_s, kill)
        watchdog.start()
        lines = []
        try:
            try:
                proc.stdin.write(json.dumps(job))
                proc.stdin.close()
            except BrokenPipeError:  # the child ended first: its status and stderr say why
                pass
            for line in proc.stdout:
                words = line.split()
                if len(words) == 3 and words[0] == PROGRESS_PREFIX:
                    if progress is not None:
                        progress(int(words[1]), int(words[2]))
                else:
                    lines.append(line)
            status = proc.wait()
        finally:
            watchdog.cancel()
            if proc.poll() is None:
                proc.kill()
                proc.wait()
        if fired.is_set():
            raise subprocess.TimeoutExpired(proc.args, timeout_s)
        err.seek(0)
        return status, "".join(lines), err.read()


def write_video(rec, path: str | Path, width: int = DEFAULT_WIDTH, height: int = DEFAULT_HEIGHT,
                fps: float = DEFAULT_FPS, duration_s: float | None = None, view: str = DEFAULT_VIEW,
                show_robot: bool = True, timeout_s: float = 900.0, progress=None) -> VideoInfo:
    """Render a recorded walk (Trajectory or Motion) into `path` (.mp4 or .gif) in a child process.
    `progress(done, total)`, if given, is called as the frames are rendered (counted in frames)."""
    from ..robot.model import foot_robot_params, scene_xml

    check_video_options(width, height, fps, duration_s, view)
    path = Path(path)
    if path.suffix.lower() not in (".mp4", ".gif"):
        raise InputError(f"output: '{path}' must end in .mp4 or .gif")
    if not path.parent.exists():
        raise InputError(f"output: folder '{path.parent}' does not exist")
    user_gl = os.environ.get("MUJOCO_GL", "").strip()
    backends = (user_gl,) if user_gl else BACKENDS
    errors = []
    with tempfile.TemporaryDirectory(prefix="gaitopt-video-") as tmp:
        motion = Motion.of(rec)
        motion.save(Path(tmp) / "motion.npz")
        # The walk's own foot (a co-designed one); a Motion read from a file has the named foot's.
        foot_params = getattr(rec, "foot_params", None)
        (Path(tmp) / "scene.xml").write_text(scene_xml(foot_robot_params(motion.foot, foot_params)))
        job = {"motion": str(Path(tmp) / "motion.npz"), "model": str(Path(tmp) / "scene.xml"), "path": str(path),
               "width": width, "height": height, "fps": fps, "duration_s": duration_s, "view": view,
               "show_robot": show_robot, "progress": progress is not None}
        for backend in backends:
            env = {**os.environ, "MUJOCO_GL": backend}
            if not user_gl:
                env.pop("PYOPENGL_PLATFORM", None)
            status, stdout, stderr = _run_child(job, env, timeout_s, progress)
            if status == 0:
                return VideoInfo(**json.loads(stdout.strip().splitlines()[-1]))
            last = (stderr.strip().splitlines() or ["no message"])[-1]
            errors.append(f"MUJOCO_GL={backend}: {last}")
            if status != NO_GL_STATUS:
                break
    raise RuntimeError("video: rendering failed (" + "; ".join(errors) + ")")
