"""Loading the KHR-3HV as a `mujoco.MjModel`, and the facts a user checks about it."""

from __future__ import annotations

import functools
import math
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import mujoco
import numpy as np

from ..errors import check_choice
from . import mjcf
from .parameters import FOOT_NAMES, FOOT_VARIANTS, FootParams, RobotParams


def robot_params(foot: str = "toed") -> RobotParams:
    """Default KHR-3HV parameters with the named foot ('toed' or 'flat')."""
    check_choice("foot", foot, FOOT_NAMES)
    return RobotParams(foot=FOOT_VARIANTS[foot]())


def scene_xml(params: RobotParams) -> str:
    """MJCF text of robot plus floor, light, walk sensors and the `home` keyframe."""
    return mjcf.to_string(mjcf.add_home_keyframe(mjcf.scene_element(params), params))


def robot_xml(params: RobotParams) -> str:
    """MJCF text of the robot alone (no floor), with the `home` keyframe."""
    return mjcf.to_string(mjcf.add_home_keyframe(mjcf.robot_element(params), params))


@functools.lru_cache(maxsize=8)
def _default_scene_xml(foot: str) -> str:
    return scene_xml(robot_params(foot))


def load_model(foot: str = "toed", params: RobotParams | None = None, scene: bool = True) -> mujoco.MjModel:
    """Compile the KHR-3HV with the named foot; `scene=False` gives the robot without floor."""
    if params is None:
        params = robot_params(foot)
        xml = _default_scene_xml(foot) if scene else robot_xml(params)
    else:
        xml = scene_xml(params) if scene else robot_xml(params)
    return mujoco.MjModel.from_xml_string(xml)


def foot_robot_params(foot: str = "toed", foot_params: FootParams | None = None) -> RobotParams:
    """The named foot's robot, or with a foot of its own (a co-designed one, a walk's `foot_params`)."""
    params = robot_params(foot)
    return params if foot_params is None or foot_params == params.foot else replace(params, foot=foot_params)


def load_foot_model(foot: str = "toed", foot_params: FootParams | None = None) -> mujoco.MjModel:
    """The scene of the named foot (cached MJCF), or compiled for a foot of its own: what a walk's
    replay, recording and video draw (a Trajectory's `foot` and `foot_params`)."""
    params = foot_robot_params(foot, foot_params)
    return load_model(foot) if params.foot == robot_params(foot).foot else load_model(foot, params=params)


def write_mjcf(directory: str | Path, foot: str = "toed") -> list[Path]:
    """Write `khr3hv_<foot>.xml` (robot) and `scene_<foot>.xml` (with floor) into `directory`."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    params = robot_params(foot)
    paths = [directory / f"khr3hv_{foot}.xml", directory / f"scene_{foot}.xml"]
    paths[0].write_text(robot_xml(params))
    paths[1].write_text(scene_xml(params))
    return paths


@dataclass(frozen=True)
class ModelFacts:
    """What a user checks first about a model: mass (kg), sizes (mm), toe springs (N*mm/deg)."""

    foot: str
    total_mass_kg: float
    height_mm: float
    standing_com_height_mm: float
    toe_joints_per_foot: int
    toe_stiffness_nmm_per_deg: dict
    servo_joints: list
    nq: int
    nv: int

    def as_dict(self) -> dict:
        """Plain dict for JSON output."""
        return asdict(self)


def _geom_top_z(model: mujoco.MjModel, data: mujoco.MjData, geom_id: int) -> float:
    """Highest world z of a geom's bounding box, m."""
    centre = model.geom_aabb[geom_id, :3]
    half = model.geom_aabb[geom_id, 3:]
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half + centre
    world = data.geom_xpos[geom_id] + corners @ data.geom_xmat[geom_id].reshape(3, 3).T
    return float(world[:, 2].max())


def model_facts(model: mujoco.MjModel, foot: str = "toed") -> ModelFacts:
    """Mass, standing height and CoM height in the `home` pose, toe springs and servo names."""
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)
    torso = model.body("torso").id
    robot_geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] != 0]
    height = max(_geom_top_z(model, data, g) for g in robot_geoms)
    toe_joints = [j for j in range(model.njnt) if "toe" in model.joint(j).name]
    left_toes = [j for j in toe_joints if model.joint(j).name.startswith("left")]
    per_deg = math.pi / 180.0 * 1e3  # N*m/rad -> N*mm/deg
    stiffness = {"big": 0.0, "lesser": 0.0}
    for j in left_toes:
        name = model.joint(j).name
        key = "big" if "_toe1_" in name else "lesser"
        stiffness[key] = round(float(model.jnt_stiffness[j]) * per_deg, 6)
    return ModelFacts(
        foot=foot,
        total_mass_kg=round(float(model.body_subtreemass[torso]), 6),
        height_mm=round(height * 1e3, 3),
        standing_com_height_mm=round(float(data.subtree_com[torso, 2]) * 1e3, 3),
        toe_joints_per_foot=len(left_toes),
        toe_stiffness_nmm_per_deg=stiffness,
        servo_joints=[model.actuator(a).name for a in range(model.nu)],
        nq=int(model.nq),
        nv=int(model.nv),
    )

