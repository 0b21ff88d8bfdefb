"""Rendering core of the walk video: frames from `mujoco.Renderer`, encoding through imageio.

This file imports nothing from gaitopt, so that `video.write_video` can run it as a script in a
child process (`python _render.py`, a job as JSON on stdin) with MUJOCO_GL chosen for that process,
without the second or two that importing the whole package costs. The model comes as MJCF text.

Frame k shows the state at t = k / fps (nearest physics step): the video runs in real time and has
floor(duration * fps) frames (at least one). MP4 is H.264 (yuv420p); a .gif path gives a GIF.

A job with "progress": true makes the child print `PROGRESS_PREFIX done total` on stdout after each
frame (counted in frames); its last line is the VideoInfo JSON.
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

#: Default frame size, px, and frame rate, frames/s.
DEFAULT_WIDTH = 640
DEFAULT_HEIGHT = 480
DEFAULT_FPS = 30
#: Shadow map size, texels (the scene's 1024 costs about a third more per frame on a CPU renderer).
SHADOW_SIZE = 512
#: Camera presets: azimuth deg, elevation deg, distance m (MuJoCo's free camera).
VIEWS = {"side": (90.0, -10.0, 0.85), "front": (180.0, -10.0, 0.85), "three-quarter": (125.0, -16.0, 0.85)}
DEFAULT_VIEW = "three-quarter"
#: Height of the point the camera looks at, m (about the hips of the standing robot).
LOOKAT_HEIGHT_M = 0.16
#: Window of the moving average the camera follows, s (one gait cycle: the sway is removed).
FOLLOW_WINDOW_S = 1.2
#: Geom group of the robot's visual geoms (the floor is group 0).
ROBOT_GROUP = 2
#: Exit status of the child process when no OpenGL context can be made.
NO_GL_STATUS = 3
#: First word of the child's progress lines on stdout: "frames done total".
PROGRESS_PREFIX = "frames"


@dataclass
class VideoInfo:
    """What was written: path, frames, fps, size px, render and encode time s, OpenGL backend."""

    path: str
    frames: int
    fps: float
    width: int
    height: int
    duration_s: float
    render_s: float
    encode_s: float
    backend: str
    format: str

    @property
    def render_s_per_frame(self) -> float:
        """Mean render time of a frame, s (simulation and encoding excluded)."""
        return self.render_s / max(self.frames, 1)

    def as_dict(self) -> dict:
        """Plain dict, with the per-frame render time."""
        return {**asdict(self), "render_s_per_frame": self.render_s_per_frame}


@dataclass
class Motion:
    """What the renderer needs of a walk: foot, physics step s, qpos per step, CoM per step (m)."""

    foot: str
    dt_s: float
    qpos: np.ndarray
    com_m: np.ndarray

    @classmethod
    def of(cls, rec) -> "Motion":
        """The motion of a Trajectory (or of any object with foot, dt_s, qpos, com_m)."""
        return cls(rec.foot, float(rec.dt_s), np.asarray(rec.qpos), np.asarray(rec.com_m))

    @property
    def duration_s(self) -> float:
        """Length of the motion, s."""
        return (len(self.qpos) - 1) * self.dt_s

    def index_at(self, t_s: float) -> int:
        """Row nearest to time t, s (clamped)."""
        return int(min(max(round(t_s / self.dt_s), 0), len(self.qpos) - 1))

    def save(self, path: str | Path) -> None:
        """Write the motion as .npz."""
        np.savez(path, foot=self.foot, dt_s=self.dt_s, qpos=self.qpos, com_m=self.com_m)

    @classmethod
    def load(cls, path: str | Path) -> "Motion":
        """Read a motion written by save."""
        with np.load(path) as z:
            return cls(str(z["foot"]), float(z["dt_s"]), z["qpos"], z["com_m"])


def frame_count(duration_s: float, fps: float) -> int:
    """Frames of a real-time video of `duration_s` seconds at `fps`: floor(duration * fps), at least 1."""
    return max(1, int(math.floor(duration_s * fps + 1e-9)))


def follow_track(com_m: np.ndarray, dt_s: float, window_s: float = FOLLOW_WINDOW_S) -> np.ndarray:
    """Centred moving average of the CoM xy over `window_s`, m (rows, 2): where the camera looks."""
    half = max(1, round(window_s / dt_s / 2))
    xy = np.asarray(com_m)[:, :2]
    padded = np.vstack([np.repeat(xy[:1], half, axis=0), xy, np.repeat(xy[-1:], half, axis=0)])
    kernel = np.ones(2 * half + 1) / (2 * half + 1)
    return np.column_stack([np.convolve(padded[:, k], kernel, mode="valid") for k in range(2)])


def render_frames(motion: Motion, model_xml: str, width: int = DEFAULT_WIDTH, height: int = DEFAULT_HEIGHT,
                  fps: float = DEFAULT_FPS, duration_s: float | None = None, view: str = DEFAULT_VIEW,
                  show_robot: bool = True):
    """Yield (height, width, 3) uint8 frames of a Motion at t = k / fps, the scene given as MJCF text.

    Runs in the current process, so MUJOCO_GL must have been set before mujoco was imported.
    """
    import mujoco

    duration = motion.duration_s if duration_s is None else min(duration_s, motion.duration_s)
    model = mujoco.MjModel.from_xml_string(model_xml)
    model.vis.global_.offwidth = max(width, model.vis.global_.offwidth)
    model.vis.global_.offheight = max(height, model.vis.global_.offheight)
    model.vis.quality.shadowsize = SHADOW_SIZE
    data = mujoco.MjData(model)
    track = follow_track(motion.com_m, motion.dt_s)
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_FREE
    camera.azimuth, camera.elevation, camera.distance = VIEWS[view]
    option = mujoco.MjvOption()
    if not show_robot:
        option.geomgroup[ROBOT_GROUP] = 0
    renderer = mujoco.Renderer(model, height, width)
    try:
        for k in range(frame_count(duration, fps)):
            row = motion.index_at(k / fps)
            data.qpos[:] = motion.qpos[row]
            mujoco.mj_forward(model, data)
            camera.lookat[:] = (track[row, 0], track[row, 1], LOOKAT_HEIGHT_M)
            renderer.update_scene(data, camera=camera, scene_option=option)
            renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0  # halves the CPU render time
            yield renderer.render()
    finally:
        renderer.close()


def write_video_here(motion: Motion, model_xml: str, path: str | Path, width: int = DEFAULT_WIDTH,
                     height: int = DEFAULT_HEIGHT, fps: float = DEFAULT_FPS, duration_s: float | None = None,
                     view: str = DEFAULT_VIEW, show_robot: bool = True, backend: str = "",
                     progress=None) -> VideoInfo:
    """Render a Motion into an MP4 (H.264) or, for a .gif path, a GIF, in this process.
    `progress(done, total)`, if given, is called after each frame (counted in frames)."""
    import imageio.v2 as imageio

    path = Path(path)
    gif = path.suffix.lower() == ".gif"
    duration = motion.duration_s if duration_s is None else min(duration_s, motion.duration_s)
    start = time.perf_counter()
    if gif:
        writer = imageio.get_writer(path, format="GIF", mode="I", duration=1000.0 / fps, loop=0)
    else:
        writer = imageio.get_writer(path, format="FFMPEG", mode="I", fps=fps, codec="libx264", quality=7,
                                    pixelformat="yuv420p", macro_block_size=2,
                                    output_params=["-movflags", "+faststart"])
    frames, render_s = 0, 0.0
    total = frame_count(duration, fps)
    try:
        tick = time.perf_counter()
        for image in render_frames(motion, model_xml, width, height, fps, duration, view, show_robot):
            render_s += time.perf_counter() - tick
            writer.append_data(image)
            frames += 1
            if progress is not None:
                progress(frames, total)
            tick = time.perf_counter()
    finally:
        writer.close()
    total = time.perf_counter() - start
    return VideoInfo(path=str(path), frames=frames, fps=float(fps), width=width, height=height, duration_s=duration,
                     render_s=render_s, encode_s=total - render_s, backend=backend, format="gif" if gif else "mp4")


def main() -> int:
    """Child process: read a job (JSON on stdin), render its motion, print a VideoInfo JSON line."""
    job = json.loads(sys.stdin.read())
    backend = os.environ.get("MUJOCO_GL", "")
    try:
        import mujoco

        probe = mujoco.Renderer(mujoco.MjModel.from_xml_string("<mujoco/>"), 16, 16)
        probe.close()
    except Exception as exc:  # no display / no EGL device / missing library: the parent tries the next backend
        print(f"no OpenGL context with MUJOCO_GL={backend}: {exc.__class__.__name__}: {exc}".replace("\n", " "),
              file=sys.stderr)
        return NO_GL_STATUS
    def progress(done: int, total: int) -> None:
        print(f"{PROGRESS_PREFIX} {done} {total}", flush=True)

    info = write_video_here(Motion.load(job["motion"]), Path(job["model"]).read_text(), job["path"], job["width"],
                            job["height"], job["fps"], job["duration_s"], job["view"], job["show_robot"], backend,
                            progress if job.get("progress") else None)
    print(json.dumps(asdict(info)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
