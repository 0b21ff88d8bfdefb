"""The ZMP walk engine as a design space (zmp.space, issue 37 item 1): a design is a ZmpParams, planned and
walked as `gaitopt zmp` walks it, searched by every method through the same problem."""

from __future__ import annotations

import json

import numpy as np
import pytest

from gaitopt.cli.main import main
from gaitopt.problem.problem import GaitProblem, WalkingConstraints
from gaitopt.simulation.perturbations import Perturbation, draw_perturbations, only_factor

pytest.importorskip("placo", reason="placo (the `zmp` extra) not installed")

from gaitopt.zmp import ZmpParams, plan_walk  # noqa: E402
from gaitopt.zmp.evaluate import walk_zmp  # noqa: E402
from gaitopt.zmp.space import VARIABLES, ZmpSpace, design_space  # noqa: E402


def problem_paper_centre():
    from gaitopt.problem.defaults import DEFAULT_GAIT

    return np.asarray(DEFAULT_GAIT, dtype=float)[None, :]


@pytest.fixture(scope="module")
def problem():
    return GaitProblem(space=ZmpSpace(), walking=WalkingConstraints())


def test_a_design_is_the_engines_parameters_and_round_trips(problem):
    space = ZmpSpace()
    zp = ZmpParams(step_length_mm=42.0, cycle_s=0.9, com_height_mm=210.0, foot_lift_mm=15.0, zmp_margin_mm=5.0,
                   double_support_share=0.3, trunk_pitch_deg=4.0)
    assert space.params(space.design(zp)) == zp
    assert problem.names == tuple(v[0] for v in VARIABLES) and problem.bounds.shape == (7, 2)
    assert space.params(problem.prior_centre()) == ZmpParams()  # the prior is centred on the default walk
    assert design_space(space.as_dict()) == space and design_space(None).family == "paper"
    assert ZmpSpace(stabilizer="gyro").dim == 11
    with pytest.raises(ValueError, match="step_length_mm"):
        space.params([99.0, 1.2, 215.0, 20.0, 10.0, 0.2, 0.0])


def test_the_default_design_walks_bit_for_bit_as_gaitopt_zmp(problem):
    """Searched, a design of the default parameters is the ZMP walk itself: same plan, same commands, same walk."""
    sim = problem.simulator()
    walked = sim.walk(ZmpSpace().default_design())
    planned, _ = walk_zmp(sim, plan_walk(ZmpParams()))[:2]
    assert np.array_equal(walked.qpos, planned.qpos) and walked.samples == 240
    out = problem.evaluate(ZmpSpace().default_design())
    assert out["forward_mm"] > 50.0 and out["steps"] >= 5  # placo's default walk steps forward
    assert 0.0 < out["plan_s"] < 60.0  # the plan's cost, reported beside the walk's
    assert "plan_s" not in GaitProblem().evaluate(problem_paper_centre()[0])  # Eq. 1 plans nothing


def test_a_design_the_engine_cannot_plan_is_a_failed_walk_not_a_crash(problem):
    """A ZMP margin that leaves the ZMP no room in the sole (the planner refuses it) is recorded, not raised."""
    x = ZmpSpace().default_design()
    x[[v[0] for v in VARIABLES].index("zmp_margin_mm")] = 29.0
    bad, good = problem.simulator().walk_batch([x, ZmpSpace().default_design()])
    assert bad.samples == 0 and "zmp_margin_mm" in bad.failure and good.samples == 240
    assert not problem.evaluate(x)["feasible"]


def test_design_noise_moves_a_walk_engine_design_as_it_moves_the_trig_gaits(problem):
    """verify's design factor acts on the engine's commands (gait.functions.design_error): a walk under it differs."""
    p = only_factor(draw_perturbations(1, problem.simulator().model.nbody, problem.simulator().model.nu, 7)[0], "design")
    x = ZmpSpace().default_design()
    noisy, plain = problem.simulator().walk_batch([x, x], perturbations=[p, None])
    assert not np.array_equal(noisy.ctrl, plain.ctrl)
    assert np.abs(np.degrees(noisy.ctrl - plain.ctrl)).max() <= 0.5 * 4 + 1e-9  # |a + b cos + c sin + d cos 2wt|


def test_optimize_searches_the_engine_and_its_result_walks_as_stored(tmp_path, capsys):
    """`optimize` (the walk engine is its default space) stores designs of the engine; best.json carries the
    space, `walk` of it walks the stored nominal walk (verify setting) to the bit, and the report names the
    engine's parameters in their units, not Eq. 10's coefficients."""
    from gaitopt.report.html import write_report

    config = tmp_path / "tiny.toml"
    config.write_text("[robust]\nstages = [1, 2]\nholdout_top = 1\nholdout_draws = 1\n")
    out = tmp_path / "run"
    assert main(["optimize", "--method", "random", "--budget", "3", "--workers", "serial",
                 "--config", str(config), "--out", str(out), "--no-report", "--no-verify", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    best = json.loads((out / "best.json").read_text())
    assert best["space"] == {"family": "zmp", "stabilizer": "none"} and len(best["x"]) == 7
    assert main(["walk", "--params", str(out / "best.json"), "--json"]) == 0
    walked = json.loads(capsys.readouterr().out)
    assert walked["forward_mm"] == best["metrics"]["forward_mm"] == summary["forward_mm"]
    assert main(["walk", "--space", "zmp", "--params", str(out / "best.json")]) == 0  # the file's own space
    assert main(["walk", "--space", "paper", "--params", str(out / "best.json")]) == 2
    assert "space:" in capsys.readouterr().err
    # To the robot: the result exports as KRS frames (the planned walk, sampled as the simulator commands it)
    # and plays in a dry run, every frame inside the joint limits and the servos' speed.
    frames = tmp_path / "walk.csv"
    assert main(["export", str(out), "-o", str(frames)]) == 0
    capsys.readouterr()
    assert main(["play", "--dry-run", str(frames)]) == 0
    played = capsys.readouterr().out
    rows = [line.split(",") for line in frames.read_text().splitlines()[1:]]
    n_frames = len({r[0] for r in rows})
    assert played.startswith(f"dry run: {n_frames} frames of 17 servos") and n_frames == 241  # 4.8 s every 20 ms
    knee = [float(r[6]) for r in rows if r[2] == "left_knee_pitch"]
    assert max(knee) - min(knee) > 10.0  # the planned walk's knee, not a held pose
    page = write_report(out, video=False).read_text()
    assert "Design vector: the walk engine's parameters" in page and "Design vector (Eq. 10)" not in page
    for name, value in zip(ZmpSpace().names, best["x"]):
        assert f"<td class=l>{name}</td><td>{value:.4f}</td>" in page


def test_the_gyro_stabilizes_the_walk_engine_as_it_does_eq1():
    """`--stabilizer gyro` on the walk engine: four gains after its seven variables; at gains 0 the walk is the
    open-loop one to the bit, and a gain changes the commands the servos get (gait.space's controller)."""
    open_loop = GaitProblem(space=ZmpSpace()).simulator()
    stabilized = GaitProblem(space=ZmpSpace(stabilizer="gyro")).simulator()
    x = ZmpSpace().default_design()
    plain = open_loop.walk(x)
    zero, gained = stabilized.walk_batch([np.concatenate([x, np.zeros(4)]),
                                          np.concatenate([x, [0.02, 0.02, 0.02, 0.02]])])
    assert np.array_equal(zero.qpos, plain.qpos)
    assert not np.array_equal(gained.ctrl, zero.ctrl)


def test_a_walk_engine_run_stored_without_its_config_is_a_one_line_error_of_report(tmp_path, capsys):
    """A run database with no config is read as Eq. 1's (runs made before the walk engine was the
    default); a walk-engine design in one is a one-line error of `report` naming both sizes, not a
    traceback from the simulator."""
    from gaitopt.storage import RunDatabase

    x = ZmpSpace().default_design()
    with RunDatabase.in_directory(tmp_path) as db:
        seq = db.insert_running(x)
        db.finish(seq, {"status": "ok", "objective": -90.0, "feasible": True, "forward_mm": 90.0, "n_walks": 1})
    assert main(["report", str(tmp_path), "--no-video"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert "7 variables" in err[0] and "has 16" in err[0] and "stores no config" in err[0]
    assert not (tmp_path / "report").exists()


def test_step_timing_reads_the_walk_engines_steps_from_its_commands():
    """The swings step timing finds by forward kinematics of the commands are the plan's own single supports:
    as many, left foot first, alternating, each inside its planned single support (to one controller period)."""
    from gaitopt.gait.space import STABILIZER_PERIOD_S
    from gaitopt.simulation.controllers import planned_swings

    space = ZmpSpace(stabilizer="step")
    sim = GaitProblem(space=space).simulator()
    x = space.default_design()
    plan = space.plan(x)
    every = round(STABILIZER_PERIOD_S / sim.settings.timestep_s)
    swings = planned_swings(sim.model, int(sim.model.key("home").id), sim.index, sim.controls(x), every)
    assert len(swings) == plan.steps >= 4
    assert [side for side, _, _ in swings] == [k % 2 for k in range(len(swings))]  # 0 left, 1 right
    dt, tol = sim.settings.timestep_s, STABILIZER_PERIOD_S + 1e-9
    for (side, first, touchdown), (a, b) in zip(swings, plan.single_supports):
        assert plan.start_s + a - tol <= first * dt < touchdown * dt <= plan.start_s + b + tol


def test_step_timing_moves_the_plan_on_to_the_touchdown_of_a_foot_that_lands_early():
    """A contact of the swing foot in the second half of its swing moves the commands on to its touchdown, one
    servo delay later; a contact in the first half, or of the other foot, leaves them as planned."""
    from gaitopt.simulation.controllers import StepTimer

    sim = GaitProblem(space=ZmpSpace()).simulator()
    n_steps, nu = 400, sim.model.nu
    nominal = np.repeat(np.arange(n_steps, dtype=float)[:, None], nu, axis=1)[None]  # row r holds r
    sensors = np.zeros((1, sim.model.nsensordata))

    def timer():
        return StepTimer(sim.index, nominal.copy(), [[(0, 100, 200), (1, 220, 320)]], [5], n_steps)

    def pressed(side: str) -> np.ndarray:
        s = sensors.copy()
        s[0, sim.index.sensor[f"{side}_foot_contact"].start + 3] = 5.0  # N, the net normal force
        return s

    for step, side in ((120, "left"), (160, "right")):  # the first half of the left swing; the foot in stance
        t, controls = timer(), nominal.copy()
        t.apply(controls, np.array([0]), step, 10, pressed(side))
        assert t.shift_steps[0] == 0 and np.array_equal(controls, nominal)
    t, controls = timer(), nominal.copy()
    t.apply(controls, np.array([0]), 160, 10, pressed("left"))
    assert t.shift_steps[0] == 40 and t.resets[0] == 1
    np.testing.assert_array_equal(controls[0, 165:175, 0], np.arange(205, 215))  # 40 rows on, from 160 + 5
    np.testing.assert_array_equal(controls[0, :165], nominal[0, :165])
    t.apply(controls, np.array([0]), 170, 10, sensors)  # the plan runs on ahead, the swing over
    np.testing.assert_array_equal(controls[0, 175:185, 0], np.arange(215, 225))
    t.apply(controls, np.array([0]), 390, 10, sensors)  # past the plan's end: its last row held
    np.testing.assert_array_equal(controls[0, 395:, 0], n_steps - 1)


def test_a_walk_with_step_timing_follows_its_plan_shifted_ahead():
    """Walked with step timing, the walk engine's default walk gets its planned command rows, each from the
    same row or a later one of the plan; the steps it lands early make it differ from the open-loop walk."""
    space = ZmpSpace(stabilizer="step")
    assert space.dim == 7 and space.describe() == "zmp walk engine + step timing (7)"
    assert ZmpSpace(stabilizer="gyro+step").describe() == "zmp walk engine + gyro + step timing (11)"
    timed = GaitProblem(space=space).simulator()
    x = space.default_design()
    planned = timed.controls(x)
    walk = timed.walk(x)
    applied = walk.ctrl[: timed.n_steps]
    assert not np.array_equal(applied, planned)
    shift = 0
    for row in range(0, len(applied), 10):
        while row + shift < len(planned) - 1 and not np.array_equal(applied[row], planned[row + shift]):
            shift += 1
        assert np.array_equal(applied[row], planned[min(row + shift, len(planned) - 1)]), row
    assert 0 < shift < 0.5 / timed.settings.timestep_s  # ahead of the clock, by less than half a second


def test_export_of_a_step_timed_gait_says_the_robot_must_time_its_steps(tmp_path, capsys):
    from gaitopt.params_io import save_params

    space = ZmpSpace(stabilizer="step")
    params = save_params(tmp_path / "g.json", space.default_design(), space=space, foot="toed")
    assert main(["export", "--params", str(params), "-o", str(tmp_path / "frames.json")]) == 0
    err = capsys.readouterr().err
    assert "step timing" in err and "foot contact sensors" in err
    assert (tmp_path / "frames.json").exists()


def test_heading_hold_turns_the_knees_apart_by_the_heading_reckoned_from_the_yaw_rate():
    """Heading hold averages the yaw rate of the first 0.2 s as the gyro's offset, then integrates the rest into
    the heading and adds +- half of gain x heading to the left and right knee, one servo delay later."""
    from gaitopt.simulation.controllers import CALIBRATION_S, HeadingHold

    sim = GaitProblem(space=ZmpSpace(stabilizer="gyro+heading")).simulator()
    n_steps, nu, delay, k = 600, sim.model.nu, 5, 10
    low, high = sim.model.actuator_ctrlrange[:, 0], sim.model.actuator_ctrlrange[:, 1]
    hold = HeadingHold(sim.index, [1.5], [delay], [(0.0, 0.0, 2.0)], low, high, n_steps)  # offset 2 deg/s on yaw
    controls = np.zeros((1, n_steps, nu))
    sensors = np.zeros((1, sim.model.nsensordata))
    yaw_column = sim.index.sensor["torso_gyro"].start + 2
    calibration = round(CALIBRATION_S / hold.period_s)
    for call in range(calibration):  # standing still: the reading is the offset alone
        hold.apply(controls, np.array([0]), call * k, k, sensors)
    assert hold.offset_deg_s[0] == pytest.approx(2.0) and not controls.any()
    sensors[0, yaw_column] = np.radians(10.0)  # turning left at 10 deg/s (the reading: 12 deg/s)
    for call in range(calibration, calibration + 10):
        hold.apply(controls, np.array([0]), call * k, k, sensors)
    assert hold.heading_deg[0] == pytest.approx(1.0)  # 10 deg/s for 0.1 s
    first = (calibration + 9) * k + delay  # the rows the last reading reaches
    knees = sim.index.leg_actuators.reshape(2, 5)[:, 2]
    np.testing.assert_allclose(np.degrees(controls[0, first:first + k][:, knees]), [[0.75, -0.75]] * k)
    np.testing.assert_allclose(np.degrees(controls[0, first - k:first][:, knees]), [[0.675, -0.675]] * k)
    assert not np.delete(controls, knees, axis=2).any() and not controls[0, :calibration * k + delay].any()


def test_heading_hold_takes_back_the_turn_a_knee_trim_makes():
    """A 1 deg trim on the right knee turns the walk engine's default walk; heading hold of a negative gain turns
    it less, of a positive gain more; at gain 0 the walk is the gyro's to the bit."""
    space = ZmpSpace(stabilizer="gyro+heading")
    assert space.dim == 12 and space.describe() == "zmp walk engine + gyro + heading (12)"
    held = GaitProblem(space=space).simulator()
    x = ZmpSpace().default_design()
    plain = GaitProblem(space=ZmpSpace(stabilizer="gyro")).simulator().walk(np.concatenate([x, np.zeros(4)]))
    assert np.array_equal(held.walk(np.concatenate([x, np.zeros(5)])).qpos, plain.qpos)
    trim = np.zeros(held.model.nu)
    trim[held.index.leg_actuators.reshape(2, 5)[1, 2]] = 1.0
    trimmed = Perturbation(trim_deg=tuple(trim))
    walks = held.walk_batch([np.concatenate([x, np.zeros(4), [gain]]) for gain in (0.0, -1.0, 1.0)],
                            perturbations=[trimmed] * 3)
    turned = [abs(w.heading_deg()[-1] - w.heading_deg()[0]) for w in walks]
    assert turned[1] < 0.5 * turned[0] and turned[2] > 2 * turned[0], turned


def test_export_of_a_heading_held_gait_names_its_gain_and_the_yaw_rate_gyro_it_needs(tmp_path, capsys):
    from gaitopt.params_io import save_params

    space = ZmpSpace(stabilizer="gyro+heading")
    x = space.default_design()
    x[-1] = -0.8
    params = save_params(tmp_path / "g.json", x, space=space, foot="toed")
    assert main(["export", "--params", str(params), "-o", str(tmp_path / "frames.json")]) == 0
    err = capsys.readouterr().err
    assert "heading_knee = -0.800 deg/deg" in err and "yaw-rate gyro" in err and "gyro_roll_ankle_s" in err


def test_heading_holds_gain_is_searched_negative_from_its_measured_prior():
    """heading_knee's bounds are -1..0 deg/deg on either space, the prior designs centre on -0.5, and verify
    perturbs the gyro it reads."""
    from gaitopt.config import load_config
    from gaitopt.gait.space import HEADING_PRIOR_GAIN
    from gaitopt.verify import factors_for

    for family in ("zmp", "paper"):
        problem = load_config(None, {"gait.family": family, "gait.stabilizer": "gyro+heading"}).problem("search")
        k = problem.space.names.index("heading_knee")
        assert (problem.lower[k], problem.upper[k]) == (-1.0, 0.0)
        assert problem.prior_centre()[k] == HEADING_PRIOR_GAIN == -0.5
        assert "gyro" in factors_for(problem)  # heading hold reads the gyro: verify draws its offset
