"""MJCF generation for the KHR-3HV from `RobotParams`, in the layout of mujoco_menagerie.

`robot_xml` gives the robot alone (no floor, no light); `scene_xml` adds floor, light, the
sensors a walk reads; both carry the `home` keyframe (standing straight). Frames: x forward,
y left, z up; the sole touches z = 0 in the `home` pose.

Joint sign convention (positive = flexion, as in gait.functions):
- hip_pitch and ankle_pitch turn about -y, knee_pitch about +y, so the crouch pose
  (hip 15, knee 30, ankle 15 deg) keeps the sole parallel to the ground;
- hip_roll and ankle_roll of both legs turn about +x (body frame, not mirrored): equal hip roll
  on both legs sways the pelvis sideways, and ankle roll = -hip roll keeps the soles flat;
- toe joints turn about -y, so a positive angle bends the toe up (dorsiflexion).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass

from .parameters import (ARM_JOINTS, FLOOR_FRICTION, LEG_JOINTS, SIDES, TORSIONAL_FRICTION_M, FootParams, RobotParams,
                         ServoParams)

#: Contact-type bits: floor = 1; body geoms touch only the floor; each foot also touches the other foot.
_FLOOR_BITS = (1, 1)
_BODY_BITS = (1, 0)
_FOOT_BITS = {"left": (1 | 2, 4), "right": (1 | 4, 2)}
_SIDE_SIGN = {"left": 1.0, "right": -1.0}
#: Sole and floor friction: sliding (-), torsional (m), rolling (m, MuJoCo's default); the first two
#: are the nominal floor's, which a walk's setting overwrites (simulation.settings.apply_settings).
_CONTACT_FRICTION = (FLOOR_FRICTION, TORSIONAL_FRICTION_M, 0.0001)


def _fmt(*values: float) -> str:
    return " ".join(f"{v:.6g}" for v in values)


def quantize(value: float) -> float:
    """A number as the MJCF holds it (6 significant digits, `_fmt`): what a compiled model reads."""
    return float(f"{value:.6g}")


def _inertial(body: ET.Element, mass: float, pos: tuple[float, float, float], half: tuple[float, float, float]):
    ET.SubElement(body, "inertial", pos=_fmt(*pos), mass=_fmt(mass), diaginertia=_fmt(*box_inertia(mass, *half)))


def _box(body: ET.Element, cls: str, pos, half, name: str | None = None, **extra) -> ET.Element:
    attrs = {"class": cls, "type": "box", "pos": _fmt(*pos), "size": _fmt(*half), **extra}
    if name:
        attrs["name"] = name
    return ET.SubElement(body, "geom", attrs)


def _visual_and_collision(body, pos, half, material: str, name: str | None = None, bits=None, cls="collision"):
    _box(body, "visual", pos, half, material=material)
    contype, conaffinity = bits or _BODY_BITS
    _box(body, cls, pos, half, name=name, contype=str(contype), conaffinity=str(conaffinity))


def servo_class(parent: ET.Element, s: ServoParams, name: str) -> ET.Element:
    """A default class `name` under `parent` for the servo's joint and position actuator: the one
    writer of the servo model (the walk model's joints and hardware.sysid's rig both use it).

    DC-servo model: torque = clip(kp * error, +-limit) - kv * speed. The clipped term is the position
    actuator; the back-EMF slope kv is joint damping (integrated implicitly). Stall torque is then the
    limit and no-load speed is limit / kv, as the servo's datasheet gives.
    """
    cls = ET.SubElement(parent, "default", {"class": name})
    ET.SubElement(cls, "joint", type="hinge", armature=_fmt(s.armature_kgm2), frictionloss=_fmt(s.frictionloss_nm),
                  damping=_fmt(s.kv_nms_per_rad), limited="true")
    ET.SubElement(cls, "position", kp=_fmt(s.kp_nm_per_rad), forcerange=_fmt(-s.torque_limit_nm, s.torque_limit_nm),
                  forcelimited="true", ctrllimited="true")
    return cls


def _defaults(root: ET.Element, p: RobotParams) -> None:
    default = ET.SubElement(root, "default")
    main = servo_class(default, p.servo, "khr3hv")
    visual = ET.SubElement(main, "default", {"class": "visual"})
    ET.SubElement(visual, "geom", contype="0", conaffinity="0", group="2", density="0")
    collision = ET.SubElement(main, "default", {"class": "collision"})
    ET.SubElement(collision, "geom", group="3", density="0", rgba="0.8 0.2 0.2 0.4")
    sole = ET.SubElement(collision, "default", {"class": "sole"})
    ET.SubElement(sole, "geom", friction=_fmt(*_CONTACT_FRICTION), condim="3", priority="1")
    f = p.foot
    toe = ET.SubElement(main, "default", {"class": "toe"})
    ET.SubElement(toe, "joint", axis="0 -1 0", range=_fmt(*f.toe_range_deg), armature=_fmt(f.toe_armature_kgm2),
                  damping=_fmt(f.toe_damping_nms_per_rad), frictionloss="0", springref="0")


def _assets(root: ET.Element) -> None:
    asset = ET.SubElement(root, "asset")
    for name, rgba in (("shell", "0.85 0.85 0.88 1"), ("servo", "0.15 0.15 0.17 1"), ("sole", "0.25 0.3 0.6 1"),
                       ("toe", "0.35 0.45 0.8 1")):
        ET.SubElement(asset, "material", name=name, rgba=rgba)


def _joint(body: ET.Element, name: str, axis, p: RobotParams, kind: str) -> None:
    lo, hi = p.joint_range_deg[kind]
    ET.SubElement(body, "joint", name=name, axis=_fmt(*axis), range=_fmt(lo, hi))


@dataclass(frozen=True)
class FootGeom:
    """One geom of a foot body, unrounded SI: a box (`half`: half-sizes) or a capsule (`fromto`, `radius`)."""

    role: str  # "visual", "heel" (the sole plate's collision box), "servo" (visual, fixed) or "toe" (capsule)
    pos: tuple = (0.0, 0.0, 0.0)
    half: tuple = ()
    fromto: tuple = ()
    radius: float = 0.0
    name: str | None = None


@dataclass(frozen=True)
class FootBody:
    """One body of a foot: its frame in its parent's, its box inertia, its toe hinge (if any) and geoms."""

    name: str
    #: The parent body's name.
    parent: str
    pos: tuple
    mass_kg: float
    ipos: tuple
    #: Half-sizes of the solid box whose inertia the body has, m.
    inertia_half: tuple
    geoms: tuple
    #: (joint name, stiffness N*m/rad) of a toe hinge; None for the foot body (its joint is ankle roll).
    toe_joint: tuple | None = None


def box_inertia(mass: float, hx: float, hy: float, hz: float) -> tuple[float, float, float]:
    """Diagonal inertia of a solid box with half-sizes hx, hy, hz (m), kg*m^2."""
    return (mass * ((2 * hy) ** 2 + (2 * hz) ** 2) / 12.0, mass * ((2 * hx) ** 2 + (2 * hz) ** 2) / 12.0,
            mass * ((2 * hx) ** 2 + (2 * hy) ** 2) / 12.0)


def foot_layout(p: RobotParams, side: str) -> tuple[FootBody, ...]:
    """The bodies of one foot, the foot body first, then each toe's segments in order: every number of
    the foot that its parameters set. The one source of the foot's geometry: the MJCF writer (`_foot`)
    and the per-walk model fields of a co-designed foot (robot.foot_fields) both read it."""
    f: FootParams = p.foot
    z_sole = -p.ankle_roll_height_m
    hz = f.sole_thickness_m / 2
    zc = z_sole + hz
    x_back = -f.ankle_from_heel_back_m
    plate_len = f.heel_length_m if f.has_toes else f.length_m
    mass = f.heel_mass_kg if f.has_toes else f.heel_mass_kg + f.toe_mass_kg
    half = (plate_len / 2, f.width_m / 2, hz)
    centre = (x_back + plate_len / 2, 0.0, zc)
    # Ankle servo block above the sole, visual only.
    servo = FootGeom("servo", (0, 0, z_sole / 2), (0.016, 0.02, abs(z_sole) / 2 - hz))
    bodies = [FootBody(f"{side}_foot", f"{side}_ankle", (0, 0, -p.ankle_pitch_to_roll_m), mass, centre, half,
                       (FootGeom("visual", centre, half), FootGeom("heel", centre, half, name=f"{side}_heel"),
                        servo))]
    if not f.has_toes:
        return tuple(bodies)
    medial = -_SIDE_SIGN[side]  # medial side of the left foot is -y
    gap = (f.width_m - sum(f.toe_widths_m)) / max(len(f.toe_widths_m) - 1, 1)
    segment = f.toe_length_m / f.joints_per_toe
    clearance = 0.0005  # keeps successive segments from touching when straight
    total_width = sum(f.toe_widths_m)
    edge = medial * f.width_m / 2  # start at the medial edge, walk outwards
    for i, width in enumerate(f.toe_widths_m):
        y = edge - medial * width / 2
        edge = edge - medial * (width + gap)
        stiffness = f.toe_stiffness_nm_per_rad(i)
        seg_mass = f.toe_mass_kg * (width / total_width) / f.joints_per_toe
        pos, parent = (x_back + f.heel_length_m, y, zc), f"{side}_foot"
        for k in range(f.joints_per_toe):
            seg_half = ((segment - clearance) / 2, width / 2, hz)
            seg_centre = (segment / 2, 0.0, 0.0)
            # A capsule along the segment's underside (a line contact of 2 points, heel end and tip):
            # a toe rolled onto the floor at push-off carries load along its length, not only at its tip.
            capsule = FootGeom("toe", fromto=(hz, 0, 0, segment - clearance - hz, 0, 0), radius=hz,
                               name=f"{side}_toe{i + 1}_{k + 1}")
            bodies.append(FootBody(f"{side}_toe{i + 1}_{k + 1}", parent, pos, seg_mass, seg_centre, seg_half,
                                   (FootGeom("visual", seg_centre, seg_half), capsule),
                                   (f"{side}_toe{i + 1}_joint{k + 1}", stiffness)))
            pos, parent = (segment, 0.0, 0.0), bodies[-1].name
    return tuple(bodies)


def _foot(parent: ET.Element, side: str, p: RobotParams) -> None:
    """Foot body with sole at z = -ankle_roll_height, heel plate and, if toed, 2-hinge toes (`foot_layout`)."""
    z_sole = -p.ankle_roll_height_m
    contype, conaffinity = _FOOT_BITS[side]
    elements = {f"{side}_ankle": parent}
    for b in foot_layout(p, side):
        body = elements[b.name] = ET.SubElement(elements[b.parent], "body", name=b.name, pos=_fmt(*b.pos))
        if b.toe_joint is None:
            _joint(body, f"{side}_ankle_roll", (1, 0, 0), p, "ankle_roll")
        else:
            ET.SubElement(body, "joint", {"name": b.toe_joint[0], "class": "toe", "stiffness": _fmt(b.toe_joint[1])})
        _inertial(body, b.mass_kg, b.ipos, b.inertia_half)
        for g in b.geoms:
            if g.role == "visual":
                _box(body, "visual", g.pos, g.half, material="sole" if b.toe_joint is None else "toe")
            elif g.role == "heel":
                _box(body, "sole", g.pos, g.half, name=g.name, contype=str(contype), conaffinity=str(conaffinity))
            elif g.role == "servo":
                _box(body, "visual", g.pos, g.half, material="servo")
            else:
                ET.SubElement(body, "geom", {"class": "sole", "name": g.name, "type": "capsule",
                                             "fromto": _fmt(*g.fromto), "size": _fmt(g.radius),
                                             "contype": str(contype), "conaffinity": str(conaffinity)})
        if b.toe_joint is None:
            ET.SubElement(body, "site", name=f"{side}_sole", pos=_fmt(0, 0, z_sole), size="0.005", group="4")


def _leg(torso: ET.Element, side: str, p: RobotParams) -> None:
    s = _SIDE_SIGN[side]
    hip = ET.SubElement(torso, "body", name=f"{side}_hip", pos=_fmt(0, s * p.hip_roll_half_spacing_m, 0))
    _joint(hip, f"{side}_hip_roll", (1, 0, 0), p, "hip_roll")
    _inertial(hip, p.hip_mass_kg, (0, s * 0.011, -0.02), (0.016, 0.02, 0.02))
    _box(hip, "visual", (0, s * 0.011, -0.02), (0.016, 0.02, 0.02), material="servo")
    thigh = ET.SubElement(hip, "body", name=f"{side}_thigh",
                          pos=_fmt(0, s * p.hip_roll_to_pitch_lateral_m, -p.hip_roll_to_pitch_m))
    _joint(thigh, f"{side}_hip_pitch", (0, -1, 0), p, "hip_pitch")
    half = (0.016, 0.02, p.thigh_length_m / 2)
    _inertial(thigh, p.thigh_mass_kg, (0, 0, -p.thigh_length_m / 2), half)
    _visual_and_collision(thigh, (0, 0, -p.thigh_length_m / 2), half, "shell")
    shank = ET.SubElement(thigh, "body", name=f"{side}_shank", pos=_fmt(0, 0, -p.thigh_length_m))
    _joint(shank, f"{side}_knee_pitch", (0, 1, 0), p, "knee_pitch")
    half = (0.016, 0.02, p.shank_length_m / 2)
    _inertial(shank, p.shank_mass_kg, (0, 0, -p.shank_length_m / 2), half)
    _visual_and_collision(shank, (0, 0, -p.shank_length_m / 2), half, "shell")
    ankle = ET.SubElement(shank, "body", name=f"{side}_ankle", pos=_fmt(0, 0, -p.shank_length_m))
    _joint(ankle, f"{side}_ankle_pitch", (0, -1, 0), p, "ankle_pitch")
    half = (0.016, 0.02, p.ankle_pitch_to_roll_m / 2)
    _inertial(ankle, p.ankle_mass_kg, (0, 0, -p.ankle_pitch_to_roll_m / 2), half)
    _box(ankle, "visual", (0, 0, -p.ankle_pitch_to_roll_m / 2), half, material="servo")
    _foot(ankle, side, p)


def _arm(torso: ET.Element, side: str, p: RobotParams, shoulder_z: float) -> None:
    s = _SIDE_SIGN[side]
    shoulder = ET.SubElement(torso, "body", name=f"{side}_shoulder", pos=_fmt(0, s * p.shoulder_half_spacing_m, shoulder_z))
    _joint(shoulder, f"{side}_shoulder_pitch", (0, -1, 0), p, "shoulder_pitch")
    _inertial(shoulder, p.shoulder_mass_kg, (0, s * 0.012, 0), (0.016, 0.012, 0.02))
    _box(shoulder, "visual", (0, s * 0.012, 0), (0.016, 0.012, 0.02), material="servo")
    upper = ET.SubElement(shoulder, "body", name=f"{side}_upper_arm", pos=_fmt(0, s * 0.024, 0))
    _joint(upper, f"{side}_shoulder_roll", (s, 0, 0), p, "shoulder_roll")
    half = (0.014, 0.014, p.upper_arm_length_m / 2)
    _inertial(upper, p.upper_arm_mass_kg, (0, 0, -p.upper_arm_length_m / 2), half)
    _visual_and_collision(upper, (0, 0, -p.upper_arm_length_m / 2), half, "shell")
    fore = ET.SubElement(upper, "body", name=f"{side}_forearm", pos=_fmt(0, 0, -p.upper_arm_length_m))
    _joint(fore, f"{side}_elbow_pitch", (0, -1, 0), p, "elbow_pitch")
    half = (0.013, 0.013, p.forearm_length_m / 2)
    _inertial(fore, p.forearm_mass_kg, (0, 0, -p.forearm_length_m / 2), half)
    _visual_and_collision(fore, (0, 0, -p.forearm_length_m / 2), half, "shell")


def robot_element(p: RobotParams, model_name: str = "khr3hv") -> ET.Element:
    """The robot alone as an MJCF element tree (no floor, no light)."""
    root = ET.Element("mujoco", model=model_name)
    ET.SubElement(root, "compiler", angle="degree", autolimits="true")
    _defaults(root, p)
    _assets(root)
    world = ET.SubElement(root, "worldbody")
    torso = ET.SubElement(world, "body", {"name": "torso", "pos": _fmt(0, 0, p.hip_roll_height_m), "childclass": "khr3hv"})
    ET.SubElement(torso, "freejoint", name="root")
    _inertial(torso, p.torso_mass_kg, (0, 0, p.torso_com_above_hip_m), (0.035, 0.06, 0.06))
    chest_top = p.shoulder_height_m - p.hip_roll_height_m + 0.025
    _visual_and_collision(torso, (0, 0, 0.015), (0.03, 0.05, 0.02), "shell")
    _visual_and_collision(torso, (0, 0, (0.035 + chest_top) / 2), (0.035, 0.058, (chest_top - 0.035) / 2), "shell")
    ET.SubElement(torso, "site", name="imu", pos=_fmt(0, 0, 0.06), size="0.005", group="4")
    head = ET.SubElement(torso, "body", name="head", pos=_fmt(0, 0, chest_top))
    _joint(head, "head_yaw", (0, 0, 1), p, "head_yaw")
    head_half = (p.head_top_m - p.hip_roll_height_m - chest_top) / 2
    _inertial(head, p.head_mass_kg, (0, 0, head_half), (0.02, 0.02, head_half))
    _visual_and_collision(head, (0, 0, head_half), (0.02, 0.022, head_half), "shell")
    for side in SIDES:
        _leg(torso, side, p)
    for side in SIDES:
        _arm(torso, side, p, p.shoulder_height_m - p.hip_roll_height_m)

    actuator = ET.SubElement(root, "actuator")
    joint_kinds = [(f"{side}_{j}", j) for side in SIDES for j in LEG_JOINTS]
    joint_kinds += [(f"{side}_{j}", j) for side in SIDES for j in ARM_JOINTS]
    joint_kinds += [("head_yaw", "head_yaw")]
    for name, kind in joint_kinds:
        lo, hi = p.joint_range_deg[kind]
        ET.SubElement(actuator, "position", {"name": name, "joint": name, "class": "khr3hv", "ctrlrange": _fmt(lo, hi)})

    sensor = ET.SubElement(root, "sensor")
    ET.SubElement(sensor, "subtreecom", name="com", body="torso")
    ET.SubElement(sensor, "framepos", name="torso_pos", objtype="site", objname="imu")
    ET.SubElement(sensor, "framequat", name="torso_quat", objtype="site", objname="imu")
    ET.SubElement(sensor, "gyro", name="torso_gyro", site="imu")  # what a stabilizer reads, rad/s
    for side in SIDES:
        ET.SubElement(sensor, "framelinvel", name=f"{side}_foot_vel", objtype="site", objname=f"{side}_sole")
        ET.SubElement(sensor, "framepos", name=f"{side}_foot_pos", objtype="site", objname=f"{side}_sole")
        ET.SubElement(sensor, "framexaxis", name=f"{side}_foot_xaxis", objtype="site", objname=f"{side}_sole")
        ET.SubElement(sensor, "frameangvel", name=f"{side}_foot_angvel", objtype="site", objname=f"{side}_sole")
    for name, _ in joint_kinds:
        ET.SubElement(sensor, "actuatorfrc", name=f"torque_{name}", actuator=name)

    return root


def home_ctrl(p: RobotParams) -> list[float]:
    """Actuator targets of the standing pose, deg, in actuator order."""
    legs = [0.0] * (2 * len(LEG_JOINTS))
    arms = []
    for side in SIDES:
        arms += [p.arm_pose_deg[j] for j in ARM_JOINTS]
    return legs + arms + [p.arm_pose_deg["head_yaw"]]




def add_home_keyframe(root: ET.Element, p: RobotParams) -> ET.Element:
    """Append the `home` keyframe: standing straight, sole on z = 0, arms and head in their fixed pose."""
    import math

    import mujoco

    model = mujoco.MjModel.from_xml_string(to_string(root))
    qpos = model.qpos0.copy()
    for joint, angle_deg in fixed_pose_deg(p).items():
        qpos[model.jnt_qposadr[model.joint(joint).id]] = math.radians(angle_deg)
    keyframe = root.find("keyframe")
    if keyframe is None:
        keyframe = ET.SubElement(root, "keyframe")
    ET.SubElement(keyframe, "key", name="home", qpos=_fmt(*qpos), ctrl=_fmt(*home_ctrl(p)))
    return root


def fixed_pose_deg(p: RobotParams) -> dict[str, float]:
    """Joint angles of arms and head held during a walk, deg, by joint name."""
    pose = {f"{side}_{j}": p.arm_pose_deg[j] for side in SIDES for j in ARM_JOINTS}
    pose["head_yaw"] = p.arm_pose_deg["head_yaw"]
    return pose


def scene_element(p: RobotParams, model_name: str = "khr3hv_scene") -> ET.Element:
    """Robot plus floor, light and the floor-contact sensors of both feet (no keyframe yet)."""
    root = robot_element(p, model_name)
    asset = root.find("asset")
    ET.SubElement(asset, "texture", name="grid", type="2d", builtin="checker", rgb1="0.82 0.84 0.86",
                  rgb2="0.62 0.64 0.68", width="256", height="256", mark="edge", markrgb="0.5 0.5 0.5")
    ET.SubElement(asset, "material", name="floor", texture="grid", texrepeat="20 20", reflectance="0.05")
    ET.SubElement(asset, "texture", name="sky", type="skybox", builtin="gradient", rgb1="0.6 0.75 0.9",
                  rgb2="0.95 0.95 0.98", width="256", height="256")
    world = root.find("worldbody")
    floor = ET.Element("geom", name="floor", type="plane", size="0 0 0.05", material="floor",
                       contype=str(_FLOOR_BITS[0]), conaffinity=str(_FLOOR_BITS[1]),
                       friction=_fmt(*_CONTACT_FRICTION))
    world.insert(0, floor)
    world.insert(0, ET.Element("light", name="sun", pos="0.5 -0.5 1.5", dir="-0.3 0.3 -1", directional="true",
                               castshadow="true"))
    ET.SubElement(world, "camera", name="side", pos="0.2 -1.0 0.3", xyaxes="1 0 0 0 0.3 1", mode="trackcom")
    root.insert(1, ET.Element("visual"))
    visual = root.find("visual")
    ET.SubElement(visual, "global", offwidth="1280", offheight="960")
    ET.SubElement(visual, "quality", shadowsize="1024")
    sensor = root.find("sensor")
    for side in SIDES:
        ET.SubElement(sensor, "contact", name=f"{side}_foot_contact", subtree1=f"{side}_foot", geom2="floor",
                      data="found force pos", num="1", reduce="netforce")
        # The heel plate alone: the toes' share of the load is the foot's minus this.
        ET.SubElement(sensor, "contact", name=f"{side}_heel_contact", geom1=f"{side}_heel", geom2="floor",
                      data="found force", num="1", reduce="netforce")
    return root


def to_string(root: ET.Element) -> str:
    """Pretty-printed MJCF text."""
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="unicode")
