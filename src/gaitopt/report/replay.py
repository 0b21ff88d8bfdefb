"""Interactive 3-D replay of a walk for an offline HTML page: data from a Trajectory, a canvas viewer.

The robot's visual geoms are boxes; `replay_data` stores each box's half sizes and colour once and
its world pose (position in 0.1 mm, quaternion times 10^4, as integers) at every 0.02 s. The viewer
(`assets/replay.js`, written for this page, no library) draws the boxes with the 2-D canvas API: perspective
projection, back faces culled, faces sorted far to near, Lambert shading, shadows straight down, a
floor grid, the CoM path and the centre of pressure. Drag to orbit, wheel to zoom, space to pause.
It needs nothing from the network and no WebGL.
"""

from __future__ import annotations

import json
from importlib.resources import files

import mujoco
import numpy as np

from ..robot.model import load_foot_model

#: Period of the replay frames, s (the walk's sampling period).
FRAME_S = 0.02
#: Geom group of the robot's visual geoms.
VISUAL_GROUP = 2


def _box_half_sizes(model: mujoco.MjModel, g: int) -> list[float]:
    """Half sizes of the box drawn for a geom, m (capsules, cylinders, spheres by their bounding box)."""
    size = model.geom_size[g]
    kind = model.geom_type[g]
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        return [float(v) for v in size]
    if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        return [float(size[0])] * 3
    if kind in (mujoco.mjtGeom.mjGEOM_CAPSULE,):
        return [float(size[0]), float(size[0]), float(size[1] + size[0])]
    if kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
        return [float(size[0]), float(size[0]), float(size[1])]
    return [float(v) for v in model.geom_aabb[g, 3:]]


def _colour(model: mujoco.MjModel, g: int) -> list[float]:
    mat = model.geom_matid[g]
    rgba = model.mat_rgba[mat] if mat >= 0 else model.geom_rgba[g]
    return [round(float(v), 3) for v in rgba[:3]]


def replay_data(rec, frame_s: float = FRAME_S) -> dict:
    """JSON-ready replay of a Trajectory: boxes, per-frame poses, CoM path and CoP, all in mm / 10^4."""
    model = load_foot_model(rec.foot, rec.foot_params)
    data = mujoco.MjData(model)
    geoms = [g for g in range(model.ngeom) if model.geom_group[g] == VISUAL_GROUP and model.geom_rgba[g, 3] > 0]
    step = max(1, round(frame_s / rec.dt_s))
    rows = np.arange(0, len(rec.time_s), step)
    poses = []
    quat = np.zeros(4)
    for row in rows:
        data.qpos[:] = rec.qpos[row]
        mujoco.mj_kinematics(model, data)
        frame = []
        for g in geoms:
            mujoco.mju_mat2Quat(quat, data.geom_xmat[g])
            frame += [int(round(v * 1e4)) for v in data.geom_xpos[g]]  # 0.1 mm
            frame += [int(round(v * 1e4)) for v in quat]
        poses.append(frame)
    cop = rec.cop_m[rows] * 1e3
    return {
        "dt": rec.dt_s * step,
        "boxes": [{"half": [round(v * 1e3, 2) for v in _box_half_sizes(model, g)], "rgb": _colour(model, g)}
                  for g in geoms],
        "poses": poses,
        "com": [[round(float(v), 1) for v in c] for c in rec.com_m[rows] * 1e3],
        "cop": [None if not np.isfinite(c).all() else [round(float(c[0]), 1), round(float(c[1]), 1)] for c in cop],
        "contact": [[int(a), int(b)] for a, b in rec.contact[rows]],
    }


def replay_json(data: dict) -> str:
    """Replay data (from replay_data) as compact JSON, safe inside a <script> element."""
    text = json.dumps(data, separators=(",", ":"))
    return text.replace("<", "\\u003c").replace(">", "\\u003e")


_ASSETS = files(__package__) / "assets"
#: Markup of the replay (assets/replay.html): a canvas and its controls (the script finds them by id).
REPLAY_HTML = (_ASSETS / "replay.html").read_text(encoding="utf-8")
#: The viewer (assets/replay.js): reads the JSON in #replay-data and draws it on #replay-canvas.
REPLAY_JS = (_ASSETS / "replay.js").read_text(encoding="utf-8")
