"""A walk as a Rerun recording (.rrd): the robot in 3-D, its contacts, and its servos as time series.

`write_recording(trajectory, path)` writes one file that Rerun's viewer opens offline
(`rerun walk.rrd`). What it holds, by entity path, on the timeline `time` (simulated time, s):

- `/world/floor`: the floor under the walk, a thin box (static).
- `/world/robot/<body>`: every body of the MuJoCo model as a transform (world position m and
  orientation) at every 3-D frame (`frame_hz`, default 100 Hz of simulated time);
  `/world/robot/<body>/visual/<geom>` and `.../collision/<geom>`: the body's geoms in the body's
  frame (static), as Boxes3D, Capsules3D, Cylinders3D, Ellipsoids3D or Mesh3D from the model's
  geom types and sizes; the collision geoms (capsules, boxes) are drawn translucent.
- `/world/com`: the whole-body centre of mass (a point per frame); `/world/com_path`: its whole
  path (static).
- `/world/contact/<side>_force`: the floor's force on each foot while it touches, an arrow from the
  foot's centre of pressure, FORCE_SCALE_M_PER_N m per N; `/world/contact/cop`: the centre of
  pressure of both feet; `/world/contact/support_polygon`: the convex hull of the touching feet's
  outlines, on the floor.
- `/joints/<joint>/commanded` and `/joints/<joint>/measured`: every servo's command and the angle
  it reached, deg, at every physics step; `/feet/<side>_normal_force`: N; `/com/height` and
  `/com/forward`: mm.

The file carries a default layout (`default_blueprint`): the 3-D walk beside one plot per leg
servo, commanded against measured. Rerun is the optional extra `rerun` (rerun-sdk); without it `require_rerun` raises a one-line
InputError. The file is written through `rerun.RecordingStream.save`, in memory, so nothing is
spawned and no viewer is needed.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from ..errors import InputError, check_number

#: Rate of the 3-D frames (body transforms, contacts), per second of simulated time.
DEFAULT_FRAME_HZ = 100.0
#: Allowed 3-D frame rates, Hz (at most the physics rate is used).
FRAME_HZ_RANGE = (1.0, 1000.0)
#: Length of a contact-force arrow, m per N (the robot's weight, about 15 N, is 15 cm).
FORCE_SCALE_M_PER_N = 0.01
#: Name of the timeline: simulated time, s.
TIMELINE = "time"
#: Geom groups of the model (robot.mjcf): visual geoms, collision geoms.
VISUAL_GROUP = 2
COLLISION_GROUP = 3
APPLICATION_ID = "gaitopt"
RERUN_MISSING = ("rerun: the recording needs rerun-sdk, the optional extra 'rerun' "
                 "(pip install 'gaitopt[rerun]'; `make test` installs it)")


def require_rerun():
    """The `rerun` module, or a one-line InputError saying how to install it."""
    try:
        import rerun
    except ImportError:
        raise InputError(RERUN_MISSING) from None
    return rerun


@dataclass
class RecordingInfo:
    """What `write_recording` wrote."""

    path: Path
    #: Entity paths written, sorted.
    entities: list[str] = field(default_factory=list)
    #: 3-D frames (body transforms) and time-series rows.
    frames: int = 0
    series_rows: int = 0
    #: Simulated time covered, s.
    duration_s: float = 0.0
    bytes: int = 0


def _xyzw(wxyz: np.ndarray) -> np.ndarray:
    """MuJoCo quaternions (w, x, y, z) -> Rerun's (x, y, z, w)."""
    wxyz = np.asarray(wxyz, dtype=float)
    return np.concatenate([wxyz[..., 1:], wxyz[..., :1]], axis=-1)


def _rgba(model: mujoco.MjModel, g: int, alpha: float | None = None) -> list[int]:
    mat = model.geom_matid[g]
    rgba = np.array(model.mat_rgba[mat] if mat >= 0 else model.geom_rgba[g], dtype=float)
    if alpha is not None:
        rgba[3] = alpha
    return [int(round(255 * float(np.clip(v, 0.0, 1.0)))) for v in rgba]


def _name(model: mujoco.MjModel, kind: str, i: int) -> str:
    name = getattr(model, kind)(i).name
    return name if name else f"{kind}{i}"


def geom_archetype(rr, model: mujoco.MjModel, g: int, colour: list[int]):
    """The Rerun archetype that draws geom g in its own frame (centred on the origin, MuJoCo's
    axes); None for a plane (the floor is drawn once) or a type Rerun has no shape for."""
    size = model.geom_size[g]
    kind = model.geom_type[g]
    T = mujoco.mjtGeom
    if kind == T.mjGEOM_BOX:
        return rr.Boxes3D(half_sizes=[size], colors=[colour], fill_mode="solid")
    if kind == T.mjGEOM_SPHERE:
        return rr.Ellipsoids3D(half_sizes=[[size[0]] * 3], colors=[colour], fill_mode="solid")
    if kind == T.mjGEOM_ELLIPSOID:
        return rr.Ellipsoids3D(half_sizes=[size], colors=[colour], fill_mode="solid")
    if kind == T.mjGEOM_CAPSULE:
        # MuJoCo: centred, half-length size[1] along z; Rerun: from the origin along +z.
        return rr.Capsules3D(lengths=[2 * size[1]], radii=[size[0]], translations=[[0.0, 0.0, -size[1]]],
                             colors=[colour])
    if kind == T.mjGEOM_CYLINDER:
        return rr.Cylinders3D(lengths=[2 * size[1]], radii=[size[0]], centers=[[0.0, 0.0, 0.0]], colors=[colour],
                              fill_mode="solid")
    if kind == T.mjGEOM_MESH:
        m = model.geom_dataid[g]
        v0, nv = model.mesh_vertadr[m], model.mesh_vertnum[m]
        f0, nf = model.mesh_faceadr[m], model.mesh_facenum[m]
        return rr.Mesh3D(vertex_positions=model.mesh_vert[v0:v0 + nv], triangle_indices=model.mesh_face[f0:f0 + nf],
                         albedo_factor=colour)
    return None


def _support_polygon(trajectory, row: int, z_m: float) -> np.ndarray | None:
    """Closed outline (n + 1, 3) of the convex hull of the touching feet at a row, world m; None in the air."""
    from scipy.spatial import ConvexHull, QhullError

    feet = trajectory.support_polygons(row)
    if not feet:
        return None
    corners = np.concatenate(feet)
    try:
        hull = corners[ConvexHull(corners).vertices]
    except (QhullError, ValueError):
        hull = corners
    ring = np.vstack([hull, hull[:1]])
    return np.column_stack([ring, np.full(len(ring), z_m)])


def default_blueprint(rr, model: mujoco.MjModel):
    """The layout the viewer opens with: the walk in 3-D beside a plot per leg servo (commanded
    against measured), the feet's normal forces and the CoM."""
    import rerun.blueprint as rrb

    from ..gait.functions import LEG_COMMAND_NAMES

    joints = [n for n in LEG_COMMAND_NAMES if n in {model.actuator(a).name for a in range(model.nu)}]
    plots = [rrb.TimeSeriesView(origin=f"/joints/{j}", name=f"{j}, deg") for j in joints]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(rrb.Spatial3DView(origin="/world", name="walk"),
                         rrb.Horizontal(rrb.TimeSeriesView(origin="/feet", name="normal force, N"),
                                        rrb.TimeSeriesView(origin="/com", name="CoM, mm")),
                         row_shares=[3, 1]),
            rrb.Grid(*plots, grid_columns=2, name="leg servos: commanded and measured, deg"),
            column_shares=[1, 1]),
        collapse_panels=True)


def write_recording(trajectory, path: str | Path, frame_hz: float = DEFAULT_FRAME_HZ, name: str = "walk",
                    model: mujoco.MjModel | None = None) -> RecordingInfo:
    """Write a Trajectory (one walk) as a Rerun .rrd file at `path` (see the module docstring).

    `model`: the compiled model the walk ran on (default: the scene of the walk's foot, co-designed
    or not, `robot.model.load_foot_model`); only its kinematics and geoms are used.
    """
    rr = require_rerun()
    path = Path(path)
    check_number("fps", frame_hz, *FRAME_HZ_RANGE, unit="frames per simulated second")
    if path.suffix.lower() != ".rrd":
        raise InputError(f"output: '{path}' must end in .rrd")
    if not path.parent.exists():
        raise InputError(f"output: folder '{path.parent}' does not exist")
    if model is None:
        from ..robot.model import load_foot_model

        model = load_foot_model(trajectory.foot, trajectory.foot_params)
    if model.nq != trajectory.qpos.shape[1]:
        raise InputError(f"model: {model.nq} positions, the walk has {trajectory.qpos.shape[1]}")

    t = np.asarray(trajectory.time_s, dtype=float)
    step = max(1, int(round(1.0 / (frame_hz * trajectory.dt_s))))
    rows = np.arange(0, len(t), step)
    if rows[-1] != len(t) - 1:
        rows = np.append(rows, len(t) - 1)  # the last state too
    frame_time = rr.TimeColumn(TIMELINE, duration=t[rows])
    series_time = rr.TimeColumn(TIMELINE, duration=t)

    rec = rr.RecordingStream(APPLICATION_ID, send_properties=True)
    entities: set[str] = set()

    def log(entity, *archetypes, static=True):
        rec.log(entity, *archetypes, static=static)
        entities.add(entity)

    def columns(entity, time_column, cols):
        rec.send_columns(entity, indexes=[time_column], columns=cols)
        entities.add(entity)

    try:
        # A file sink from the start: everything logged below goes to the file.
        rec.save(path, default_blueprint=default_blueprint(rr, model))
        rec.send_recording_name(name)
        log("/world", rr.ViewCoordinates.RIGHT_HAND_Z_UP)

        # -- the floor (MuJoCo's plane): the part under the walk, 0.2 m around the CoM's path
        com = np.asarray(trajectory.com_m, dtype=float)
        if any(model.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE for g in range(model.ngeom)):
            low, high = com[:, :2].min(axis=0) - 0.2, com[:, :2].max(axis=0) + 0.2
            log("/world/floor", rr.Boxes3D(half_sizes=[[*((high - low) / 2), 0.0005]],
                                           centers=[[*((high + low) / 2), -0.0005]],
                                           colors=[[200, 200, 200, 255]], fill_mode="solid"))

        # -- bodies: world pose per frame; geoms static in the body's frame
        data = mujoco.MjData(model)
        nb = model.nbody
        xpos = np.zeros((len(rows), nb, 3))
        xquat = np.zeros((len(rows), nb, 4))
        for i, row in enumerate(rows):
            data.qpos[:] = trajectory.qpos[row]
            mujoco.mj_kinematics(model, data)
            xpos[i] = data.xpos
            xquat[i] = data.xquat
        for b in range(1, nb):  # body 0 is the world
            entity = f"/world/robot/{_name(model, 'body', b)}"
            columns(entity, frame_time, rr.Transform3D.columns(translation=xpos[:, b], quaternion=_xyzw(xquat[:, b])))
        for g in range(model.ngeom):
            b = int(model.geom_bodyid[g])
            group = int(model.geom_group[g])
            if b == 0 or group not in (VISUAL_GROUP, COLLISION_GROUP):
                continue
            visual = group == VISUAL_GROUP
            if visual and model.geom_rgba[g, 3] <= 0:
                continue
            shape = geom_archetype(rr, model, g, _rgba(model, g, None if visual else 0.35))
            if shape is None:
                continue
            entity = f"/world/robot/{_name(model, 'body', b)}/{'visual' if visual else 'collision'}/{_name(model, 'geom', g)}"
            log(entity, rr.Transform3D(translation=model.geom_pos[g], quaternion=rr.Quaternion(xyzw=_xyzw(model.geom_quat[g]))),
                shape)

        # -- centre of mass
        columns("/world/com", frame_time, rr.Points3D.columns(positions=com[rows]))
        log("/world/com", rr.Points3D.from_fields(radii=[0.006], colors=[[230, 50, 50, 255]]))
        log("/world/com_path", rr.LineStrips3D([com], radii=[0.0015], colors=[[230, 50, 50, 255]]))

        # -- contacts: the floor's force on each foot from its centre of pressure, the CoP, the support polygon
        from ..robot.parameters import SIDES

        for k, side in enumerate(SIDES):
            raw = trajectory.index.columns(trajectory.sensordata, f"{side}_foot_contact")[rows]
            force = raw[:, 1:4]
            # The sensor gives the force between foot and floor; draw it as the floor's push (up).
            force = force * np.where(force[:, 2:3] < 0, -1.0, 1.0)
            touching = trajectory.contact[rows, k]
            origins = np.column_stack([raw[:, 4:6], np.zeros(len(rows))])[touching]
            vectors = (force * FORCE_SCALE_M_PER_N)[touching]
            lengths = touching.astype(int)
            columns(f"/world/contact/{side}_force", frame_time,
                    rr.Arrows3D.columns(vectors=vectors, origins=origins).partition(lengths))
        cop = np.asarray(trajectory.cop_m, dtype=float)[rows]
        has_cop = np.isfinite(cop).all(axis=1)
        columns("/world/contact/cop", frame_time,
                rr.Points3D.columns(positions=np.column_stack([cop[has_cop], np.full(has_cop.sum(), 0.001)]))
                .partition(has_cop.astype(int)))
        polygons = [_support_polygon(trajectory, int(row), 0.0008) for row in rows]
        strips = [p for p in polygons if p is not None]
        columns("/world/contact/support_polygon", frame_time,
                rr.LineStrips3D.columns(strips=strips).partition([int(p is not None) for p in polygons]))
        log("/world/contact/support_polygon", rr.LineStrips3D.from_fields(radii=[0.001], colors=[[40, 120, 220, 255]]))
        log("/world/contact/cop", rr.Points3D.from_fields(radii=[0.004], colors=[[40, 120, 220, 255]]))

        # -- time series at the physics rate
        commanded = np.degrees(trajectory.ctrl)
        measured = np.degrees(trajectory.qpos[:, trajectory.index.actuator_qpos])
        for a in range(model.nu):
            joint = _name(model, "actuator", a)
            for kind, values, colour in (("commanded", commanded[:, a], [240, 150, 30, 255]),
                                         ("measured", measured[:, a], [60, 130, 230, 255])):
                entity = f"/joints/{joint}/{kind}"
                log(entity, rr.SeriesLines(names=[f"{joint} {kind}, deg"], colors=[colour]))
                columns(entity, series_time, rr.Scalars.columns(scalars=values))
        force_n = np.asarray(trajectory.foot_force_n, dtype=float)
        for k, side in enumerate(SIDES):
            entity = f"/feet/{side}_normal_force"
            log(entity, rr.SeriesLines(names=[f"{side} foot normal force, N"]))
            columns(entity, series_time, rr.Scalars.columns(scalars=force_n[:, k]))
        for entity, label, values in (("/com/height", "CoM height, mm", com[:, 2] * 1e3),
                                      ("/com/forward", "CoM forward (world x), mm", (com[:, 0] - com[0, 0]) * 1e3)):
            log(entity, rr.SeriesLines(names=[label]))
            columns(entity, series_time, rr.Scalars.columns(scalars=values))

        rec.flush()
    finally:
        rec.disconnect()
    return RecordingInfo(path=path, entities=sorted(entities), frames=len(rows), series_rows=len(t),
                         duration_s=float(t[-1] - t[0]), bytes=path.stat().st_size if path.exists() else 0)
