"""The widened design space (gait.space): clearance terms, a free cycle and the gyro stabilizer."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from gaitopt.gait.functions import END_S, STOP_S, gait_functions, trig
from gaitopt.gait.space import PAPER_SPACE, STABILIZER_PERIOD_S, GaitSpace
from gaitopt.problem.defaults import DEFAULT_GAIT
from gaitopt.problem.problem import GaitProblem
from gaitopt.simulation.metrics import walk_metrics
from gaitopt.simulation.rollout import WalkSimulator

EVERYTHING = GaitSpace(clearance=True, free_cycle=True, stabilizer="gyro")


def test_names_units_and_bounds_follow_the_extensions():
    assert PAPER_SPACE.dim == 16 and PAPER_SPACE.is_paper and PAPER_SPACE.extra_bounds().shape == (0, 2)
    assert EVERYTHING.names[16:] == ("e3", "e4", "cycle_s", "gyro_pitch_hip_s", "gyro_pitch_ankle_s",
                                     "gyro_roll_hip_s", "gyro_roll_ankle_s")
    assert EVERYTHING.units[16:] == ("deg", "deg", "s", "s", "s", "s", "s")
    assert EVERYTHING.extra_bounds().shape == (7, 2)
    assert GaitSpace(free_cycle=True).widen(DEFAULT_GAIT)[16] == 1.2
    with pytest.raises(ValueError, match="stabilizer: 'pid' is not one of none, gyro"):
        GaitSpace(stabilizer="pid")
    with pytest.raises(ValueError, match="has 23 design variables"):
        EVERYTHING.check(DEFAULT_GAIT)


def test_second_harmonic_sine_and_cycle_in_eq1():
    t = np.linspace(0.0, 2.4, 97)
    coeffs = np.array([1.0, 2.0, -3.0, 0.5, 4.0])
    w = 2 * np.pi / 0.8
    expected = 1 + 2 * np.cos(w * t) - 3 * np.sin(w * t) + 0.5 * np.cos(2 * w * t) + 4 * np.sin(2 * w * t)
    np.testing.assert_allclose(trig(coeffs, t, w), expected, atol=1e-12)
    # Without e the term is Eq. 1 exactly.
    np.testing.assert_allclose(trig(coeffs[:4], t), trig(np.append(coeffs[:4], 0.0), t), atol=1e-12)


@pytest.mark.parametrize("cycle_s", [0.8, 1.2, 1.5])
def test_leg_a_runs_half_a_cycle_ahead_for_any_cycle(cycle_s):
    """Outside the joining windows phi2(t) = phi5(t + cycle/2) (Eq. 4 against Eq. 7)."""
    x = DEFAULT_GAIT
    t = np.linspace(0.45, STOP_S - 0.15 - cycle_s, 50)  # t and t + cycle both outside the joining windows
    ahead = gait_functions(x, t, cycle_s=cycle_s)["phi2"]
    later = gait_functions(x, t + cycle_s / 2, cycle_s=cycle_s)["phi5"]
    assert t[-1] + cycle_s < STOP_S - 0.1 < END_S
    np.testing.assert_allclose(ahead, later, atol=1e-9)
    # ... and the commands repeat once per cycle.
    np.testing.assert_allclose(gait_functions(x, t, cycle_s=cycle_s)["phi5"],
                               gait_functions(x, t + cycle_s, cycle_s=cycle_s)["phi5"][: len(t)], atol=1e-9)


def test_sole_flat_prior_holds_for_the_clearance_terms():
    space = GaitSpace(clearance=True)
    X = np.random.default_rng(0).uniform(-5, 5, (4, space.dim))
    F = space.sole_flat(X)
    np.testing.assert_allclose(F[:, 12:16], F[:, 8:12] - F[:, 4:8])
    np.testing.assert_allclose(F[:, 17], F[:, 16])  # ankle e = knee e (hip pitch has no e)
    t = np.linspace(0.5, 3.0, 40)
    for row in F:
        legs = space.leg_commands_deg(row, t, 0.1)  # knee - hip - ankle = 0: sole parallel to the pelvis
        np.testing.assert_allclose(legs[:, 2] - legs[:, 1] - legs[:, 3], 0.0, atol=1e-9)


def test_neutral_extras_walk_exactly_as_the_paper_design():
    paper = walk_metrics(WalkSimulator("toed").walk(DEFAULT_GAIT))
    widened = walk_metrics(WalkSimulator("toed", space=EVERYTHING).walk(EVERYTHING.widen(DEFAULT_GAIT)))
    for key in ("forward_mm", "lateral_mm", "yaw_deg", "com_height_mm", "samples", "slip_mm"):
        assert widened[key] == paper[key], key


@pytest.mark.parametrize("delay_s, bias", [(0.0, ()), (0.023, (1.5, -2.0, 0.5))])
def test_gyro_commands_follow_the_control_law(delay_s, bias):
    """Applied command = feed-forward + gain * (torso rate + gyro offset) of the reading one servo
    delay earlier, in steps of one controller period; the knees get no feedback."""
    from gaitopt.simulation.perturbations import Perturbation

    space = GaitSpace(stabilizer="gyro")
    sim = WalkSimulator("toed", space=space)
    x = space.widen(DEFAULT_GAIT)
    gains = np.array([-0.01, -0.008, 0.006, -0.004])
    x[16:] = gains
    p = Perturbation(servo_delay_s=delay_s, gyro_bias_deg_s=bias)
    traj = sim.walk(x, p)
    assert traj.samples == 240
    feed_forward = sim.controls(x, delay_s)
    period = round(STABILIZER_PERIOD_S / sim.settings.timestep_s)
    lag = round(delay_s / sim.settings.timestep_s)
    gyro_deg_s = np.degrees(sim.index.columns(traj.sensordata, "torso_gyro")) + np.asarray(bias or (0.0,) * 3)
    legs = sim.index.leg_actuators.reshape(2, 5)
    ff_deg, applied_deg = np.degrees(feed_forward), np.degrees(traj.ctrl[: sim.n_steps])
    np.testing.assert_array_equal(applied_deg[:lag], ff_deg[:lag])  # before the first correction arrives
    checked = 0
    for step in range(0, sim.n_steps - lag - period, 7 * period):
        rows = slice(step + lag, step + lag + period)
        roll, pitch = gyro_deg_s[step, 0], gyro_deg_s[step, 1]
        for column, gain, rate in ((1, gains[0], pitch), (3, gains[1], pitch), (0, gains[2], roll), (4, gains[3], roll)):
            joints = legs[:, column]
            lo, hi = np.degrees(sim.model.actuator_ctrlrange[joints].T)
            np.testing.assert_allclose(applied_deg[rows][:, joints], np.clip(ff_deg[rows][:, joints] + gain * rate, lo, hi),
                                       atol=1e-9)
        np.testing.assert_array_equal(applied_deg[rows][:, legs[:, 2]], ff_deg[rows][:, legs[:, 2]])
        checked += 1
    assert checked > 50 and np.abs(gyro_deg_s).max() > 1.0  # the torso moves, so the law was exercised


def test_pitch_feedback_of_the_wrong_sign_makes_the_walk_fall():
    """Positive feedback of the torso's pitch rate (0.02 s) throws the robot over; zero gain walks."""
    space = GaitSpace(stabilizer="gyro")
    sim = WalkSimulator("toed", space=space)
    x = space.widen(DEFAULT_GAIT)
    x[16:18] = 0.02
    fallen = sim.walk(x)
    assert fallen.samples < 240 and fallen.failure.startswith("fell")
    assert sim.walk(space.widen(DEFAULT_GAIT)).samples == 240


def test_widened_params_round_trip_and_cli_walk(tmp_path, run_cli):
    from gaitopt.params_io import gait_space_of, load_params, save_params

    x = EVERYTHING.widen(DEFAULT_GAIT)
    path = save_params(tmp_path / "g.json", x, space=EVERYTHING, foot="toed")
    y, data = load_params(path)
    np.testing.assert_array_equal(x, y)
    assert gait_space_of(data) == EVERYTHING and data["names"][-1] == "gyro_roll_ankle_s"
    out = run_cli("walk", "--params", str(path), "--json")
    assert out.returncode == 0, out.stderr
    widened = json.loads(out.stdout.strip().splitlines()[-1])
    paper = json.loads(run_cli("walk", "--space", "paper", "--json").stdout.strip().splitlines()[-1])
    assert math.isclose(widened["forward_mm"], paper["forward_mm"], abs_tol=1e-9)
    # A widened file that lost its extras: one line naming the field.
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"x": list(DEFAULT_GAIT), "space": {"stabilizer": "gyro"}}))
    out = run_cli("walk", "--params", str(bad))
    assert out.returncode == 2 and "params.x: expected 20 numbers" in out.stderr and "Traceback" not in out.stderr


def test_config_gait_table_widens_the_problem(tmp_path):
    from gaitopt.config import load_config
    from gaitopt.errors import InputError

    cfg = tmp_path / "c.toml"
    cfg.write_text('objective = "paper"\n[gait]\nstabilizer = "gyro"\nfree_cycle = true\n'
                   '[bounds]\ncycle_s = [1.0, 1.4]\n')
    problem = load_config(cfg).problem()
    assert problem.dim == 21 and problem.names[16] == "cycle_s"
    np.testing.assert_array_equal(problem.bounds[16], [1.0, 1.4])
    np.testing.assert_array_equal(problem.bounds[17], [-0.05, 0.05])
    cfg.write_text('[gait]\nstabilizer = "pid"\n')
    with pytest.raises(InputError, match="gait.stabilizer = 'pid' is not one of none, gyro"):
        load_config(cfg)
    cfg.write_text('[gait]\nfamily = "paper"\n[bounds]\ne3 = [-1, 1]\n')
    with pytest.raises(InputError, match="bounds.e3: the gait space paper \\(16\\) has no such variable"):
        load_config(cfg).problem()
    cfg.write_text('[bounds]\ne3 = [-1, 1]\n')  # the default space, the walk engine's
    with pytest.raises(InputError, match="bounds.e3: the gait space zmp walk engine \\(7\\) has no such variable"):
        load_config(cfg).problem()
    cfg.write_text('[gait]\nfree_cycle = true\n')  # an option only Eq. 1 has: Eq. 1's space
    assert load_config(cfg).gait.family == "paper" and load_config(cfg).problem().dim == 17
    cfg.write_text('[gait]\nfamily = "zmp"\nfree_cycle = true\n')
    with pytest.raises(InputError, match="gait.free_cycle: the ZMP walk engine .* has no such option"):
        load_config(cfg)


def test_export_of_a_gyro_gait_names_its_gains(tmp_path, run_cli):
    from gaitopt.params_io import save_params

    space = GaitSpace(stabilizer="gyro")
    x = space.widen(DEFAULT_GAIT)
    x[16:] = [-0.01, -0.008, 0.0, 0.0]
    path = save_params(tmp_path / "g.json", x, space=space, foot="toed")
    out = run_cli("export", "--params", str(path), "-o", str(tmp_path / "walk.csv"))
    assert out.returncode == 0, out.stderr
    assert "gyro_pitch_hip_s = -0.0100" in out.stderr and "gyro mixing" in out.stderr


@pytest.fixture(scope="module")
def gyro_run(tmp_path_factory):
    """A widened run of 3 simulations (random search, the paper's objective, narrow bounds)."""
    from gaitopt.cli.main import main

    root = tmp_path_factory.mktemp("gyro")
    config = root / "narrow.toml"
    config.write_text('objective = "paper"\n[gait]\nstabilizer = "gyro"\n[bounds]\n'
                      + "".join(f"{n} = [{v - 0.3:.3f}, {v + 0.3:.3f}]\n"
                                for n, v in zip(PAPER_SPACE.names, DEFAULT_GAIT)))
    out = root / "run"
    assert main(["optimize", "--method", "random", "--budget", "3", "--workers", "serial", "--config", str(config),
                 "--out", str(out), "--no-report", "--no-verify", "--json"]) == 0
    return out


def test_a_gyro_run_reports_in_its_own_space(gyro_run):
    """best.json names the space; the report re-simulates the stored walk exactly and shows the gains."""
    from gaitopt.params_io import gait_space_of, load_params
    from gaitopt.report.html import write_report

    x, data = load_params(gyro_run / "best.json")
    assert gait_space_of(data).stabilizer == "gyro" and len(x) == 20
    page = write_report(gyro_run, video=False).read_text()
    assert "design-extra" in page and "gyro_roll_ankle_s" in page
    assert "database says" not in page


def test_verify_adds_the_gyro_factor_only_to_a_stabilized_gait():
    from gaitopt.verify import factors_for

    assert "gyro" in factors_for(GaitProblem(space=GaitSpace(stabilizer="gyro")))
    assert "gyro" not in factors_for(GaitProblem()) and len(factors_for(GaitProblem())) == 8


@pytest.mark.slow
def test_verify_of_a_gyro_gait_names_its_space_and_scores_the_gyro_offset(gyro_run):
    from gaitopt.params_io import gait_space_of, load_params
    from gaitopt.verify import verify_design

    x, data = load_params(gyro_run / "best.json")
    v = verify_design(GaitProblem(space=gait_space_of(data)), x, draws=1)
    assert "gyro" in v["by_factor"] and "gyro (20)" in v["settings"]


def test_a_run_stored_before_the_walk_engine_was_the_default_reads_as_eq1s():
    """Stored configs without `gait.family` were all Eq. 1's: they read back as Eq. 1's space (whatever the
    default is now), keep their identity, and differ from a run of today's default in `gait` alone."""
    from gaitopt.config import RunConfig, stored_config, to_dict
    from gaitopt.gait.space import PAPER_SPACE
    from gaitopt.zmp.space import ZmpSpace

    old = to_dict(RunConfig(gait=GaitSpace(clearance=True)))
    del old["gait"]["family"]  # as stored before the field existed
    back = stored_config(old)
    assert back.gait == GaitSpace(clearance=True) and back.identity() == RunConfig(gait=GaitSpace(clearance=True)).identity()
    plain = to_dict(RunConfig(gait=PAPER_SPACE))
    del plain["gait"]["family"]
    assert stored_config(plain).gait == PAPER_SPACE
    assert stored_config(to_dict(RunConfig())).gait == ZmpSpace() == RunConfig().gait
    now, then = RunConfig().identity(), stored_config(plain).identity()
    assert {k for k in set(now) | set(then) if now.get(k) != then.get(k)} == {"gait"}
