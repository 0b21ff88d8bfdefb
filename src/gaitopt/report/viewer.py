"""MuJoCo's interactive viewer replaying a recorded walk in real time (needs a display)."""

from __future__ import annotations

import os
import time

import numpy as np

from ..errors import InputError
from .video import DEFAULT_VIEW, LOOKAT_HEIGHT_M, VIEWS, follow_track

#: Viewer refresh period, s.
REFRESH_S = 1.0 / 60.0
NO_DISPLAY_HINT = "render the walk to a file instead: gaitopt video [RUN_DIR | --params FILE] -o walk.mp4"


def display_available() -> bool:
    """Whether an X11 or Wayland display is named in the environment."""
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def view_walk(rec, duration_s: float | None = None, speed: float = 1.0, loop: bool = True) -> float:
    """Replay a Trajectory in `mujoco.viewer` until the window closes or `duration_s` wall seconds pass; returns s shown."""
    if not display_available():
        raise InputError(f"view: no display (DISPLAY is not set); {NO_DISPLAY_HINT}")
    import mujoco
    import mujoco.viewer

    from ..robot.model import load_foot_model

    model = load_foot_model(rec.foot, rec.foot_params)
    data = mujoco.MjData(model)
    data.qpos[:] = rec.qpos[0]
    track = follow_track(rec.com_m, rec.dt_s)
    try:
        handle = mujoco.viewer.launch_passive(model, data, show_left_ui=False, show_right_ui=False)
    except Exception as exc:  # e.g. DISPLAY names a server that is not there
        raise InputError(f"view: cannot open a window on display '{os.environ.get('DISPLAY', '')}' "
                         f"({exc.__class__.__name__}); {NO_DISPLAY_HINT}") from None
    start = time.perf_counter()
    shown = 0.0
    try:
        azimuth, elevation, distance = VIEWS[DEFAULT_VIEW]
        with handle.lock():
            handle.cam.type = mujoco.mjtCamera.mjCAMERA_FREE
            handle.cam.azimuth, handle.cam.elevation, handle.cam.distance = azimuth, elevation, distance
        length = max(rec.duration_s, rec.dt_s)
        while handle.is_running():
            shown = time.perf_counter() - start
            if duration_s is not None and shown >= duration_s:
                break
            t = shown * speed
            if t > length and not loop:
                t = length
            row = rec.index_at(np.fmod(t, length) if loop else t)
            with handle.lock():
                data.qpos[:] = rec.qpos[row]
                mujoco.mj_forward(model, data)
                handle.cam.lookat[:] = (track[row, 0], track[row, 1], LOOKAT_HEIGHT_M)
            handle.sync()
            time.sleep(REFRESH_S)
    finally:
        handle.close()
    return shown
