"""The ZMP walk (issue 22): the Eq. 1 fit, the plan's limits and ZMP, its commands, and the walk in MuJoCo."""

from __future__ import annotations

import json
import math
import sys

import mujoco
import numpy as np
import pytest

from gaitopt.errors import InputError
from gaitopt.gait.functions import JOIN_S, LEG_COMMAND_NAMES, START_S, STOP_S, leg_commands
from gaitopt.problem.defaults import DEFAULT_BOUNDS
from gaitopt.robot.model import load_model
from gaitopt.robot.parameters import SERVO_SPEED_LIMIT_RAD_S
from gaitopt.robot.urdf import support_rectangle_m
from gaitopt.zmp.fit import fit_eq1
from gaitopt.zmp.plan import FRAME_S, ZmpParams, inside_distance_m


# --- the Eq. 1 fit: numpy only ---------------------------------------------------------------------

@pytest.mark.parametrize("cycle_s", [1.2, 0.9])
def test_fit_reproduces_a_pure_eq1_signal_exactly(cycle_s):
    rng = np.random.default_rng(5)
    t = np.arange(0.0, 4.8 + 1e-9, FRAME_S)
    for _ in range(5):
        x = rng.uniform(DEFAULT_BOUNDS[:, 0], DEFAULT_BOUNDS[:, 1])
        legs = leg_commands(x, t, cycle_s=cycle_s)
        fit = fit_eq1(t, legs, (START_S + JOIN_S, STOP_S - JOIN_S), cycle_s)
        np.testing.assert_allclose(fit.x, x, atol=1e-9)
        assert fit.rms_deg.max() < 1e-9


def test_fit_is_the_least_squares_projection():
    """Noise orthogonal to Eq. 1's columns changes nothing; the residual is that noise."""
    t = np.arange(0.0, 2.4, FRAME_S)  # two whole cycles of 1.2 s
    x = np.array([1.0, 4.0, -3.0, 0.5, 15, 6, -7, 1, 30, 5, -9, -2, 15, 1, -4, 0.3])
    legs = leg_commands(x, t)
    window = (0.0, 2.4 - FRAME_S)
    clean = fit_eq1(t, legs, window)
    # the periodic part of leg_commands is only exact between the joins: build the signal directly
    from gaitopt.zmp.fit import eq1_basis

    pure = np.zeros((len(t), 10))
    cols = {n: k for k, n in enumerate(LEG_COMMAND_NAMES)}
    coeffs = x.reshape(4, 4)
    for side, shift in (("right", 0.0), ("left", 0.6)):
        for k, joint in enumerate(("hip_roll", "hip_pitch", "knee_pitch", "ankle_pitch")):
            pure[:, cols[f"{side}_{joint}"]] = eq1_basis(t + (shift if k else 0.0)) @ coeffs[k]
    noise = 0.7 * np.sin(3 * 2 * np.pi / 1.2 * t)  # the third harmonic: orthogonal over whole cycles
    noisy = pure + noise[:, None]
    fit = fit_eq1(t, noisy, window)
    np.testing.assert_allclose(fit.x, x, atol=1e-9)
    np.testing.assert_allclose(fit.rms_deg, 0.7 / math.sqrt(2), rtol=1e-6)
    assert clean.x.shape == (16,)


def test_fit_rejects_a_window_under_one_cycle_and_bad_shapes():
    t = np.arange(0.0, 4.8, FRAME_S)
    legs = np.zeros((len(t), 10))
    with pytest.raises(InputError, match="window_s"):
        fit_eq1(t, legs, (1.0, 1.5))
    with pytest.raises(InputError, match="leg_deg"):
        fit_eq1(t, legs[:, :7], (0.3, 3.3))


def test_zmp_params_name_the_field_and_its_range():
    with pytest.raises(InputError, match=r"step_length_mm = 90 is outside the allowed range 0\.\.60 mm"):
        ZmpParams(step_length_mm=90)
    with pytest.raises(InputError, match="com_height_mm"):
        ZmpParams(com_height_mm=float("nan"))
    with pytest.raises(InputError, match="steps"):
        ZmpParams(steps=2.5)


def test_missing_placo_is_a_one_line_error(monkeypatch, capsys):
    from gaitopt.cli.main import main

    monkeypatch.setitem(sys.modules, "placo", None)  # import placo now raises ImportError
    assert main(["zmp"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "placo" in err and "pip install placo==" in err


# --- the plan: needs placo ---------------------------------------------------------------------------

@pytest.fixture(scope="module")
def walk():
    pytest.importorskip("placo", reason="placo (the `zmp` extra) not installed")
    from gaitopt.zmp import plan_walk

    return plan_walk(ZmpParams())


@pytest.fixture(scope="module")
def sim():
    from gaitopt.simulation import WalkSimulator

    return WalkSimulator("toed")


@pytest.mark.parametrize("rand_seed", [101, 108])
def test_plan_does_not_depend_on_the_c_library_rand_state(walk, rand_seed):
    """placo's initial-pose solve draws noise from rand(); before the IK started from a crouch, these two
    rand() states gave other branches (knee at its -5 deg stop; a shallower crouch), and a walk depended
    on what had run before it in the process (it failed CI once)."""
    import ctypes

    from gaitopt.zmp import plan_walk

    try:
        libc = ctypes.CDLL(None)
        libc.srand(rand_seed)
    except (OSError, AttributeError):
        pytest.skip("no C library srand() to set on this platform")
    # plan_walk seeds rand() itself (zmp.plan.PLAN_RAND_SEED): the same frames to the bit, whatever ran before
    # (unseeded, two plans in one process differed by up to 1e-12 deg).
    np.testing.assert_array_equal(plan_walk(ZmpParams()).joints_deg, walk.joints_deg)


def test_plan_commands_stay_inside_joint_limits_and_servo_speed(walk, sim):
    from gaitopt.zmp import zmp_leg_commands_deg

    legs = zmp_leg_commands_deg(walk, sim.step_times())  # before any clipping
    model = sim.model
    for k, name in enumerate(LEG_COMMAND_NAMES):
        lo, hi = np.degrees(model.jnt_range[model.joint(name).id])
        assert lo <= legs[:, k].min() and legs[:, k].max() <= hi, name
    # every joint, arms and toes included, inside its range at every frame
    for k, name in enumerate(walk.joint_names):
        lo, hi = np.degrees(model.jnt_range[model.joint(name).id])
        assert lo - 1e-9 <= walk.joints_deg[:, k].min() and walk.joints_deg[:, k].max() <= hi + 1e-9, name
    # a 20 ms frame moves no servo further than its no-load speed allows
    assert np.abs(np.diff(walk.joints_deg, axis=0)).max() <= math.degrees(SERVO_SPEED_LIMIT_RAD_S) * FRAME_S + 1e-6
    # the walk's commands start at the home pose, end straight, and move continuously
    assert np.abs(legs[0]).max() < 1e-9 and np.abs(legs[-1]).max() < 1e-9
    assert np.abs(np.diff(legs, axis=0)).max() < math.degrees(SERVO_SPEED_LIMIT_RAD_S) * sim.settings.timestep_s


def test_planned_zmp_stays_inside_the_planned_support(walk):
    assert walk.steps >= 3
    inside = np.array([inside_distance_m(p, poly)[0] for p, poly in zip(walk.zmp_m, walk.support_polygons)])
    np.testing.assert_allclose(inside * 1e3, walk.zmp_inside_mm)
    assert inside.min() > 0.0
    # single supports: the polygon is one sole of the planner's rectangle, centred on that foot
    rect = support_rectangle_m(load_model_params())
    single = ~walk.double_support
    assert single.any() and walk.double_support.any()
    areas = np.array([_area(poly) for poly in walk.support_polygons])
    assert np.allclose(areas[single], walk.planning_foot_mm[0] * walk.planning_foot_mm[1] * 1e-6, rtol=1e-6)
    assert walk.planning_foot_mm[0] == pytest.approx(rect.length_m * 1e3)
    # the CoM the IK reached is the planned one, and the feet reach the planned footsteps
    assert walk.ik_com_error_mm < 0.5 and walk.ik_foot_error_mm < 0.5
    # planned travel: (steps - 1) step lengths, the last step closes the feet
    assert walk.planned_forward_mm == pytest.approx((walk.steps - 1) * walk.params.step_length_mm, abs=1.0)


def load_model_params():
    from gaitopt.robot import robot_params

    return robot_params("toed")


def _area(poly):
    from scipy.spatial import ConvexHull

    return ConvexHull(poly).volume


def test_ik_joint_angles_put_the_mjcf_feet_and_com_where_placo_planned(walk):
    """The joints solved on the URDF, set on the MJCF, give the planned feet and CoM (within 1 mm)."""
    model = load_model("toed", scene=False)
    data = mujoco.MjData(model)
    rect = support_rectangle_m(load_model_params())
    worst = 0.0
    for k in range(0, len(walk.times_s), 5):
        data.qpos[:] = model.qpos0
        data.qpos[:3] = 0.0
        for name, angle in zip(walk.joint_names, walk.joints_deg[k]):
            data.qpos[model.jnt_qposadr[model.joint(name).id]] = math.radians(angle)
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        feet = []
        for side in ("left", "right"):
            site = model.site(f"{side}_sole").id
            feet.append(data.site_xpos[site] + rect.centre_from_ankle_m * data.site_xmat[site].reshape(3, 3)[:, 0])
        com = data.subtree_com[model.body("torso").id]
        planned = walk.feet_m[k]
        worst = max(worst, np.abs((feet[0] - feet[1]) - (planned[0] - planned[1])).max(),
                    np.abs((com - feet[0]) - (walk.com_m[k] - planned[0])).max())
    assert worst < 1e-3


def test_zmp_walk_in_mujoco_completes_240_samples_and_walks(walk, sim):
    """Measured, not assumed: the open-loop ZMP walk on the toed foot at the verify setting.

    At the defaults it completes (N = 240), travels about what it planned, stays straight, takes
    steps and slides less than a third of the distance; if a change breaks that, this fails.
    """
    from gaitopt.problem.problem import paper_feasible
    from gaitopt.zmp.evaluate import walk_zmp

    _, m = walk_zmp(sim, walk)
    assert m["samples"] == 240, m["failure"]
    assert m["forward_mm"] > 0.7 * walk.planned_forward_mm
    assert abs(m["lateral_mm"]) < 20.0 and abs(m["yaw_deg"]) < 5.0
    assert m["steps"] >= walk.steps
    assert m["slip_mm"] < m["forward_mm"] / 3.0
    assert paper_feasible(m, sim.standing_com_height_mm)


def test_zmp_cli_writes_frames_and_a_params_file_walk_reads(walk, tmp_path, capsys):
    from gaitopt.cli.main import main
    from gaitopt.params_io import load_params

    out = tmp_path / "zmp"
    assert main(["zmp", "--json", "-o", str(out)]) == 0
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    frames = json.loads((out / "zmp_walk.json").read_text())
    assert len(frames["joints_deg"]) == len(walk.times_s) and frames["frame_s"] == pytest.approx(FRAME_S)
    np.testing.assert_allclose(frames["joints_deg"], walk.joints_deg, atol=1e-5)
    x, data = load_params(out / "zmp_fit.json")
    np.testing.assert_allclose(x, result["fit"]["x"])
    assert data["foot"] == "toed"
    fit_walk = result["fit"]["walk"]
    assert 0 <= fit_walk["samples"] <= 240
    assert ("fall" in fit_walk) == (fit_walk["samples"] < 240)
    # the fit's walk is `gaitopt walk --params` of the file it wrote
    assert main(["walk", "--params", str(out / "zmp_fit.json"), "--json"]) == 0
    again = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert again["samples"] == fit_walk["samples"] and again["forward_mm"] == pytest.approx(fit_walk["forward_mm"])
    # bad input names the flag
    assert main(["zmp", "--cycle", "9"]) == 2
    assert "cycle = 9 is outside the allowed range 0.6..2.4 s" in capsys.readouterr().err
