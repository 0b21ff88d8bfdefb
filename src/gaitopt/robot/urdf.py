"""URDF of the KHR-3HV, written from the same `RobotParams` as the MJCF.

Why a URDF: walk generators and whole-body IK of the field (Rhoban's placo, pinocchio, ROS tools)
read URDF, not MJCF. The URDF is written from the compiled MJCF of the same parameters, body by body,
so both describe one robot: link names are the MJCF body names (except the two foot bodies, see
`link_name`: placo reserves `left_foot` / `right_foot` for the sole frames), joint names the MJCF's,
and every number (link offsets, masses, centres of mass, inertias, joint axes and ranges) is the
compiled model's, in URDF's SI units (m, kg, kg*m^2, rad, N*m, rad/s). One source of numbers,
`RobotParams` through `mjcf.robot_element`, keeps them from drifting apart.

Frames a walk generator needs (fixed links, no mass):
- `trunk`: on the torso's origin (the hip-roll axis height, midway between the hips), axes as the torso;
- `left_foot`, `right_foot` (the names placo looks up): on the sole surface, at the centre of the foot's rigid plate (the heel
  plate of the toed foot, the whole plate of the flat foot), z up, x forward: the frame a ZMP planner
  puts its support rectangle on (see `support_rectangle_m`);
- `left_sole`, `right_sole`: the MJCF's sole sites (on the sole, under the ankle axes).

What URDF cannot say and is left out: the servo model (position gain, back-EMF damping, armature),
the toe joints' torsion springs (URDF has no joint stiffness; their damping is written), contact
classes and friction. Joint `effort` is the servo's torque limit (N*m) and `velocity` its no-load
speed (rad/s); passive toe joints get effort 0. Geometry: the MJCF's boxes as visual and collision
boxes, the toe capsules as collision cylinders with spheres at neither end (an approximation that
no walk generator reads).

The URDF carries a `<mujoco>` block (`fusestatic="false"`), so that MuJoCo, loading it, keeps the
frame links as bodies; other URDF readers ignore it.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from . import mjcf
from .model import robot_params
from .parameters import SIDES, RobotParams

#: Name of the root link (the MJCF's torso body, a floating base for a walk generator).
ROOT_LINK = "torso"
#: Frame links added for walk generators.
TRUNK_FRAME = "trunk"
FOOT_FRAMES = {side: f"{side}_foot" for side in SIDES}
SOLE_FRAMES = {side: f"{side}_sole" for side in SIDES}


def link_name(body_name: str) -> str:
    """URDF link of an MJCF body: the same name, but the foot bodies (ankle-roll links) become
    `<side>_foot_link`, since the frame names `left_foot` / `right_foot` belong to the soles."""
    return f"{body_name}_link" if body_name in FOOT_FRAMES.values() else body_name


def _fmt(*values: float) -> str:
    return " ".join(f"{v:.9g}" for v in values)


def _rpy(quat_wxyz: np.ndarray) -> tuple[float, float, float]:
    """URDF roll-pitch-yaw (fixed axes x, y, z), rad, of a unit quaternion (w, x, y, z)."""
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, np.asarray(quat_wxyz, dtype=float))
    r = mat.reshape(3, 3)
    pitch = math.asin(max(-1.0, min(1.0, -r[2, 0])))
    if abs(r[2, 0]) < 1.0 - 1e-12:
        roll = math.atan2(r[2, 1], r[2, 2])
        yaw = math.atan2(r[1, 0], r[0, 0])
    else:  # gimbal lock: put it all in yaw
        roll, yaw = 0.0, math.atan2(-r[0, 1], r[1, 1])
    return roll, pitch, yaw


def _origin(parent: ET.Element, pos, quat=(1.0, 0.0, 0.0, 0.0)) -> None:
    ET.SubElement(parent, "origin", xyz=_fmt(*pos), rpy=_fmt(*_rpy(np.asarray(quat))))


@dataclass(frozen=True)
class FootRectangle:
    """A foot's rigid support rectangle on the sole, in the foot-sole frame: centred, m."""

    length_m: float
    width_m: float
    #: Centre of the rectangle from the ankle axis (the sole site), forward, m.
    centre_from_ankle_m: float


def support_rectangle_m(params: RobotParams) -> FootRectangle:
    """The rigid plate each foot stands on: the heel plate (toed foot) or the whole plate (flat foot).

    The toes' springs are 0.26-0.52 N*mm/deg: they bend under a few grams, so a ZMP planner must not
    count on them; the heel plate is the support it can rely on.
    """
    f = params.foot
    plate = f.heel_length_m if f.has_toes else f.length_m
    return FootRectangle(length_m=plate, width_m=f.width_m, centre_from_ankle_m=-f.ankle_from_heel_back_m + plate / 2)


def _geoms(model: mujoco.MjModel, link: ET.Element, body: int) -> None:
    """Visual boxes (MJCF group 2) and collision boxes / cylinders (group 3) of one body."""
    box, capsule = int(mujoco.mjtGeom.mjGEOM_BOX), int(mujoco.mjtGeom.mjGEOM_CAPSULE)
    for g in np.flatnonzero(model.geom_bodyid == body):
        kind, group = int(model.geom_type[g]), int(model.geom_group[g])
        tag = {2: "visual", 3: "collision"}.get(group)
        if tag is None or kind not in (box, capsule):
            continue
        element = ET.SubElement(link, tag)
        _origin(element, model.geom_pos[g], model.geom_quat[g])
        geometry = ET.SubElement(element, "geometry")
        size = model.geom_size[g]
        if kind == box:
            ET.SubElement(geometry, "box", size=_fmt(*(2 * size)))
        else:  # capsule along its local z: a cylinder of the same radius and half-length
            ET.SubElement(geometry, "cylinder", radius=_fmt(size[0]), length=_fmt(2 * size[1]))


def _fixed_frame(root: ET.Element, name: str, parent: str, pos) -> None:
    ET.SubElement(root, "link", name=name)
    joint = ET.SubElement(root, "joint", name=f"{name}_frame", type="fixed")
    _origin(joint, pos)
    ET.SubElement(joint, "parent", link=parent)
    ET.SubElement(joint, "child", link=name)


def urdf_element(params: RobotParams, robot_name: str = "khr3hv") -> ET.Element:
    """The robot (no floor) as a URDF element tree; see the module docstring for what it holds."""
    model = mujoco.MjModel.from_xml_string(mjcf.to_string(mjcf.robot_element(params)))
    root = ET.Element("robot", name=robot_name)
    mj = ET.SubElement(root, "mujoco")
    ET.SubElement(mj, "compiler", angle="radian", fusestatic="false", discardvisual="false", balanceinertia="false")
    servo = params.servo
    hinge = int(mujoco.mjtJoint.mjJNT_HINGE)
    actuated = {int(model.actuator_trnid[a, 0]) for a in range(model.nu)}
    for body in range(1, model.nbody):
        name = link_name(model.body(body).name)
        link = ET.SubElement(root, "link", name=name)
        inertial = ET.SubElement(link, "inertial")
        _origin(inertial, model.body_ipos[body], model.body_iquat[body])
        ET.SubElement(inertial, "mass", value=_fmt(model.body_mass[body]))
        ixx, iyy, izz = model.body_inertia[body]
        ET.SubElement(inertial, "inertia", ixx=_fmt(ixx), ixy="0", ixz="0", iyy=_fmt(iyy), iyz="0", izz=_fmt(izz))
        _geoms(model, link, body)
        parent = int(model.body_parentid[body])
        if parent == 0:
            if name != ROOT_LINK:
                raise ValueError(f"urdf: body '{name}' hangs from the world; only '{ROOT_LINK}' may")
            continue
        joints = [j for j in range(model.njnt) if model.jnt_bodyid[j] == body]
        if len(joints) != 1 or model.jnt_type[joints[0]] != hinge:
            raise ValueError(f"urdf: body '{name}' must have exactly one hinge joint, has {len(joints)}")
        j = joints[0]
        if np.any(model.jnt_pos[j] != 0.0):
            raise ValueError(f"urdf: joint '{model.joint(j).name}' is off its body's origin")
        joint = ET.SubElement(root, "joint", name=model.joint(j).name, type="revolute")
        _origin(joint, model.body_pos[body], model.body_quat[body])
        ET.SubElement(joint, "parent", link=link_name(model.body(parent).name))
        ET.SubElement(joint, "child", link=name)
        ET.SubElement(joint, "axis", xyz=_fmt(*model.jnt_axis[j]))
        lo, hi = model.jnt_range[j]
        effort = servo.torque_limit_nm if j in actuated else 0.0
        ET.SubElement(joint, "limit", lower=_fmt(lo), upper=_fmt(hi), effort=_fmt(effort),
                      velocity=_fmt(servo.speed_limit_rad_s))
        ET.SubElement(joint, "dynamics", damping=_fmt(model.dof_damping[model.jnt_dofadr[j]]),
                      friction=_fmt(model.dof_frictionloss[model.jnt_dofadr[j]]))
    _fixed_frame(root, TRUNK_FRAME, ROOT_LINK, (0.0, 0.0, 0.0))
    rect = support_rectangle_m(params)
    for side in SIDES:
        site = model.site(SOLE_FRAMES[side])
        foot = link_name(model.body(int(model.site_bodyid[site.id])).name)
        _fixed_frame(root, SOLE_FRAMES[side], foot, model.site_pos[site.id])
        _fixed_frame(root, FOOT_FRAMES[side], foot, model.site_pos[site.id] + np.array([rect.centre_from_ankle_m, 0, 0]))
    return root


def urdf_xml(params: RobotParams) -> str:
    """URDF text of the robot with the given parameters."""
    root = urdf_element(params)
    ET.indent(root, space="  ")
    return '<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def write_urdf(directory: str | Path, foot: str = "toed") -> Path:
    """Write `khr3hv_<foot>.urdf` into `directory` (created if missing); returns its path."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / f"khr3hv_{foot}.urdf"
    path.write_text(urdf_xml(robot_params(foot)))
    return path
