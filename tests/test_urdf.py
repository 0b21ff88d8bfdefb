"""The URDF describes the same robot as the MJCF: links, masses, inertias, joints, limits, kinematics."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pytest

from gaitopt.robot import robot_params
from gaitopt.robot.model import robot_xml
from gaitopt.robot.parameters import SERVO_SPEED_LIMIT_RAD_S, SERVO_TORQUE_LIMIT_NM
from gaitopt.robot.urdf import FOOT_FRAMES, SOLE_FRAMES, TRUNK_FRAME, link_name, support_rectangle_m, urdf_xml, write_urdf

FOOTS = ("toed", "flat")


def _inertia_tensor(model, body: int) -> np.ndarray:
    """A body's inertia about its CoM in the body frame, kg*m^2 (MuJoCo stores principal axes)."""
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, model.body_iquat[body])
    rot = rot.reshape(3, 3)
    return rot @ np.diag(model.body_inertia[body]) @ rot.T


def _models(foot: str):
    params = robot_params(foot)
    mjcf_model = mujoco.MjModel.from_xml_string(robot_xml(params))
    text = urdf_xml(params)
    return params, mjcf_model, mujoco.MjModel.from_xml_string(text), ET.fromstring(text)


@pytest.mark.parametrize("foot", FOOTS)
def test_links_masses_inertias_equal_the_mjcf(foot):
    _, mj, ur, _ = _models(foot)
    assert ur.body_mass.sum() == pytest.approx(mj.body_mass.sum(), abs=1e-9)
    for body in range(1, mj.nbody):
        name = mj.body(body).name
        other = ur.body(link_name(name)).id
        assert ur.body_mass[other] == pytest.approx(mj.body_mass[body], rel=1e-8), name
        np.testing.assert_allclose(_inertia_tensor(ur, other), _inertia_tensor(mj, body), rtol=1e-7, atol=1e-15,
                                   err_msg=name)
        np.testing.assert_allclose(ur.body_ipos[other], mj.body_ipos[body], atol=1e-9, err_msg=name)
        np.testing.assert_allclose(ur.body_pos[other] if body != 1 else 0.0,
                                   mj.body_pos[body] if body != 1 else 0.0, atol=1e-9, err_msg=name)
        if body != 1:
            parent = ur.body_parentid[other]
            assert ur.body(parent).name == link_name(mj.body(mj.body_parentid[body]).name)


@pytest.mark.parametrize("foot", FOOTS)
def test_joint_axes_and_limits_equal_the_mjcf(foot):
    _, mj, ur, tree = _models(foot)
    hinge = mujoco.mjtJoint.mjJNT_HINGE
    mj_hinges = [j for j in range(mj.njnt) if mj.jnt_type[j] == hinge]
    assert ur.njnt == len(mj_hinges)  # no free joint in the URDF: its root is the floating base
    actuated = {mj.joint(int(mj.actuator_trnid[a, 0])).name for a in range(mj.nu)}
    joints = {j.get("name"): j for j in tree.iter("joint") if j.get("type") == "revolute"}
    assert set(joints) == {mj.joint(j).name for j in mj_hinges}
    for j in mj_hinges:
        name = mj.joint(j).name
        k = ur.joint(name).id
        np.testing.assert_allclose(ur.jnt_axis[k], mj.jnt_axis[j], atol=1e-12, err_msg=name)
        np.testing.assert_allclose(ur.jnt_range[k], mj.jnt_range[j], atol=1e-9, err_msg=name)
        limit = joints[name].find("limit")
        lo, hi = float(limit.get("lower")), float(limit.get("upper"))
        assert (math.degrees(lo), math.degrees(hi)) == pytest.approx(tuple(np.degrees(mj.jnt_range[j])), abs=1e-6)
        effort = float(limit.get("effort"))
        assert effort == pytest.approx(SERVO_TORQUE_LIMIT_NM if name in actuated else 0.0)
        assert float(limit.get("velocity")) == pytest.approx(SERVO_SPEED_LIMIT_RAD_S)
    # 17 servos: the actuated joints are exactly the MJCF's actuators
    assert sum(float(j.find("limit").get("effort")) > 0 for j in joints.values()) == mj.nu == 17


def _pose(rng, mj, ur):
    """Random angles inside every joint's range: MJCF qpos (torso at the origin) and URDF qpos."""
    q_mj = mj.qpos0.copy()
    q_mj[:3] = 0.0
    q_mj[3:7] = (1, 0, 0, 0)
    q_ur = ur.qpos0.copy()
    for j in range(mj.njnt):
        if mj.jnt_type[j] != mujoco.mjtJoint.mjJNT_HINGE:
            continue
        angle = rng.uniform(*mj.jnt_range[j])
        q_mj[mj.jnt_qposadr[j]] = angle
        q_ur[ur.jnt_qposadr[ur.joint(mj.joint(j).name).id]] = angle
    return q_mj, q_ur


@pytest.mark.parametrize("foot", FOOTS)
def test_forward_kinematics_agree_at_random_poses_within_0p1_mm(foot):
    params, mj, ur, _ = _models(foot)
    d_mj, d_ur = mujoco.MjData(mj), mujoco.MjData(ur)
    rng = np.random.default_rng(7)
    rect = support_rectangle_m(params)
    worst_mm = 0.0
    for _ in range(25):
        d_mj.qpos[:], d_ur.qpos[:] = _pose(rng, mj, ur)
        mujoco.mj_kinematics(mj, d_mj)
        mujoco.mj_kinematics(ur, d_ur)
        for body in range(1, mj.nbody):
            other = ur.body(link_name(mj.body(body).name)).id
            worst_mm = max(worst_mm, 1e3 * np.abs(d_ur.xpos[other] - d_mj.xpos[body]).max())
            np.testing.assert_allclose(d_ur.xmat[other], d_mj.xmat[body], atol=1e-9)
        for side, site in SOLE_FRAMES.items():
            sole = d_mj.site_xpos[mj.site(site).id]
            worst_mm = max(worst_mm, 1e3 * np.abs(d_ur.xpos[ur.body(site).id] - sole).max())
            # the foot frame: the rigid plate's centre on the sole, along the foot's own x axis
            foot_axis = d_mj.site_xmat[mj.site(site).id].reshape(3, 3)[:, 0]
            expected = sole + rect.centre_from_ankle_m * foot_axis
            worst_mm = max(worst_mm, 1e3 * np.abs(d_ur.xpos[ur.body(FOOT_FRAMES[side]).id] - expected).max())
        np.testing.assert_allclose(d_ur.xpos[ur.body(TRUNK_FRAME).id], d_mj.xpos[mj.body("torso").id], atol=1e-7)
    assert worst_mm < 0.1


def test_forward_kinematics_agree_under_pinocchio():
    """A second URDF reader (pinocchio, through placo's HumanoidRobot) gives the MJCF's sole frames."""
    placo = pytest.importorskip("placo", reason="placo (the `zmp` extra) not installed")
    params, mj, _, _ = _models("toed")
    robot = placo.HumanoidRobot("", placo.Flags.ignore_collisions, urdf_xml(params))
    d_mj = mujoco.MjData(mj)
    rng = np.random.default_rng(3)
    leg_joints = [mj.joint(j).name for j in range(mj.njnt) if mj.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]
    for _ in range(10):
        robot.set_T_world_fbase(np.eye(4))
        q = {name: rng.uniform(*mj.jnt_range[mj.joint(name).id]) for name in leg_joints}
        d_mj.qpos[:] = mj.qpos0
        d_mj.qpos[:3] = 0.0
        for name, angle in q.items():
            robot.set_joint(name, angle)
            d_mj.qpos[mj.jnt_qposadr[mj.joint(name).id]] = angle
        robot.update_kinematics()
        mujoco.mj_kinematics(mj, d_mj)
        for side, site in SOLE_FRAMES.items():
            T = robot.get_T_world_frame(site)
            assert np.abs(T[:3, 3] - d_mj.site_xpos[mj.site(site).id]).max() < 1e-4
            np.testing.assert_allclose(T[:3, :3], d_mj.site_xmat[mj.site(site).id].reshape(3, 3), atol=1e-9)
        com = robot.com_world()
        mujoco.mj_comPos(mj, d_mj)
        assert np.abs(com - d_mj.subtree_com[mj.body("torso").id]).max() < 1e-4


def test_write_urdf(tmp_path):
    path = write_urdf(tmp_path / "out", foot="flat")
    assert path.name == "khr3hv_flat.urdf"
    model = mujoco.MjModel.from_xml_path(str(path))
    assert model.body_mass.sum() == pytest.approx(mujoco.MjModel.from_xml_string(robot_xml(robot_params("flat"))).body_mass.sum())


def test_model_command_writes_the_urdf(tmp_path, capsys):
    from gaitopt.cli.main import main

    assert main(["model", "--foot", "toed", "--write-urdf", str(tmp_path)]) == 0
    assert f"wrote {tmp_path / 'khr3hv_toed.urdf'}" in capsys.readouterr().out
    tree = ET.parse(tmp_path / "khr3hv_toed.urdf")
    frames = {link.get("name") for link in tree.iter("link")}
    assert {TRUNK_FRAME, *FOOT_FRAMES.values(), *SOLE_FRAMES.values()} <= frames
