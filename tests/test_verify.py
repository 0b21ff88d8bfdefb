"""Verification: dt/2 and perturbations catch fragile gaits; perturbations are reproducible by seed."""

import numpy as np
import pytest

import gaitopt
from gaitopt.problem.defaults import DEFAULT_GAIT
from gaitopt.problem.problem import COM_DROP_LIMIT_MM, GaitProblem, RobustGaitProblem, WalkingConstraints
from gaitopt.simulation import SimSettings
from gaitopt.simulation.perturbations import (NOMINAL, PerturbationRanges, draw_perturbations, only_factor, play_operator,
                                              without_factor)
from gaitopt.verify import breaks_rows, verify_design, what_breaks


def test_verify_reports_the_model_form_check_and_each_factor():
    """verify's other-contact-model walk is exactly the gait walked under that setting, its changes are
    the differences, and the weakest factor is the one with the lowest feasible rate."""
    settings = SimSettings()
    v = verify_design(GaitProblem(foot="flat", settings=settings), DEFAULT_GAIT, draws=2, seed=5, factor_draws=2)
    other = GaitProblem(foot="flat", settings=settings.other_contact_model()).evaluate(DEFAULT_GAIT)
    assert v["contact_model"]["forward_mm"] == other["forward_mm"]
    assert v["contact_model_change"]["yaw_deg"] == abs(other["yaw_deg"] - v["nominal"]["yaw_deg"])
    assert set(v["by_factor"]) == {"design", "friction", "mass", "delay", "gain", "trim", "backlash", "torque"}
    weakest = v["weakest_factor"]
    assert (weakest == "none") == (min(v["by_factor"].values()) == 1.0)
    assert weakest == "none" or v["by_factor"][weakest] == min(v["by_factor"].values())
    assert v["push_impulse_survived_ns"] >= 0.0
    if not (v["dt_half_within_tolerance"] and v["contact_model_within_tolerance"]):
        assert v["verdict"] == "fragile"


def test_the_weakest_factor_is_the_least_held_and_none_when_every_factor_holds():
    from gaitopt.verify import weakest_factor

    assert weakest_factor({"design": 0.9, "friction": 0.8, "trim": 0.8}) == "friction"  # the first of a tie
    assert weakest_factor({"design": 1.0, "friction": 1.0}) == "none"
    assert weakest_factor({}) == ""


def test_perturbations_are_reproducible_by_seed_and_within_their_ranges():
    a = draw_perturbations(5, 40, 17, seed=3)
    b = draw_perturbations(5, 40, 17, seed=3)
    c = draw_perturbations(5, 40, 17, seed=4)
    assert a == b and a != c
    r = PerturbationRanges()
    for p in a:
        assert r.delay_s[0] <= p.servo_delay_s <= r.delay_s[1] and 0.8 <= p.servo_gain_scale <= 1.2
        assert r.friction[0] <= p.floor_friction <= r.friction[1] and 0.9 <= p.torque_scale <= 1.1
        assert len(p.trim_deg) == 17 and all(abs(t) <= 1.0 for t in p.trim_deg) and 0 <= p.backlash_deg <= 0.5
        assert all(0.9 <= m <= 1.1 for m in p.mass_scale) and all(abs(n) <= 0.5 for n in p.design_noise_deg)
        assert p.push_n == 0.0  # pushes are scored apart
    # One factor at a time keeps that factor's draw and nothing else.
    only = only_factor(a[0], "trim")
    assert only.trim_deg == a[0].trim_deg and only.floor_friction is None and only.servo_gain_scale == 1.0
    # Without one factor: that factor nominal, every other one as drawn; without every factor, nominal.
    rest = without_factor(a[0], "trim")
    assert rest.trim_deg == () and rest.floor_friction == a[0].floor_friction and rest.mass_scale == a[0].mass_scale
    stripped = a[0]
    for factor in ("design", "friction", "mass", "delay", "gain", "trim", "backlash", "torque", "gyro"):
        stripped = without_factor(stripped, factor)
    assert stripped == NOMINAL


def test_the_runs_ranges_are_what_the_search_and_verify_draw():
    """`[perturbations]` reaches every draw: trims within +-0.5 deg are the default draws halved, every other
    factor as drawn; a problem at the default ranges keeps its stored key (old runs resume); and with every
    range at zero verify's perturbed walk is the nominal walk."""
    from gaitopt.config import load_config

    calibrated = load_config(None, {"perturbations.trim_deg": 0.5}).problem("search")
    stock = load_config(None, {}).problem("search")
    half, full = calibrated.holdout_perturbations(3), stock.holdout_perturbations(3)
    for h, f in zip(half, full):
        assert np.allclose(h.trim_deg, 0.5 * np.asarray(f.trim_deg), rtol=0.0, atol=1e-12)
        assert without_factor(h, "trim") == without_factor(f, "trim")
    assert "perturbation_ranges" not in stock.key() and calibrated.key()["perturbation_ranges"]["trim_deg"] == 0.5
    assert calibrated.single_walk().perturbation_ranges.trim_deg == 0.5

    zero = PerturbationRanges(design_noise_deg=0.0, friction=(0.8, 0.8), mass=0.0, delay_s=(0.0, 0.0), gain=0.0,
                              trim_deg=0.0, backlash_deg=0.0, torque=0.0, gyro_bias_deg_s=0.0)
    v = verify_design(GaitProblem(foot="flat", perturbation_ranges=zero), DEFAULT_GAIT, draws=1, seed=5, factor_draws=1)
    assert v["ranges"]["trim_deg"] == 0.0 and v["ranges"]["friction"] == (0.8, 0.8)
    for key in ("forward_mm", "lateral_mm", "yaw_deg", "slip_mm"):
        assert v["perturbed"][0][key] == pytest.approx(v["nominal"][key], abs=1e-6)


def test_backlash_is_a_play_operator():
    """The output follows the command only once the play is taken up, and lags it after a reversal."""
    u = np.concatenate([np.linspace(0, 2, 21), np.linspace(2, 0, 21)])[:, None]
    y = play_operator(u, 0.5)
    assert y[0, 0] == 0.0 and y[20, 0] == pytest.approx(1.5)  # rising: 0.5 behind
    assert y[25, 0] == pytest.approx(1.5)  # reversed but still inside the play
    assert y[-1, 0] == pytest.approx(0.5)  # falling: 0.5 above


def test_verify_is_reproducible_and_reports_spreads():
    a = verify_design(GaitProblem(foot="flat"), DEFAULT_GAIT, draws=3, seed=9)
    b = verify_design(GaitProblem(foot="flat"), DEFAULT_GAIT, draws=3, seed=9)
    assert a == b
    assert len(a["perturbed"]) == 3
    # The rate is the fraction of the perturbed walks (not the nominal one) that are feasible,
    # and a walk is feasible exactly when its penalty is zero.
    assert all(p["feasible"] == (p["penalty"] == 0.0) for p in a["perturbed"])
    assert a["feasible_rate"] == sum(p["feasible"] for p in a["perturbed"]) / 3
    checks = a["dt_half_within_tolerance"] and a["contact_model_within_tolerance"]
    assert a["verdict"] == ("robust" if a["feasible_rate"] >= 0.8 and checks else "fragile")
    s = a["forward_mm"]
    assert s["p5"] <= s["median"] <= s["p95"]
    # What breaks: each walk's failed constraints are those its metrics violate, by the paper's bounds.
    for w in a["perturbed"]:
        by_hand = {"lateral": abs(w["lateral_mm"]) > 20.0, "yaw": abs(w["yaw_deg"]) > 5.0,
                   "height": w["com_height_mm"] < w["start_com_height_mm"] - COM_DROP_LIMIT_MM,
                   "samples": w["samples"] != 240}
        assert w["failed"] == [k for k, bad in by_hand.items() if bad]
        assert (not w["failed"]) == w["feasible"]
    assert a["breaks"]["feasible_rate"] == a["feasible_rate"]
    assert a["survival_rate"] == a["feasible_rate"]  # the paper's problem: surviving is being feasible


def test_constraint_violations_name_each_constraint_in_its_unit():
    """A walk 25 mm off line, with 3 steps and 50 mm of slip over 90 mm: v_lateral 5 mm, v_steps 2 landings,
    v_slip 50 - 90 / 3 = 20 mm; P is their sum; the paper's problem sees only the lateral one."""
    m = {"lateral_mm": 25.0, "yaw_deg": -2.0, "com_height_mm": 220.0, "start_com_height_mm": 229.6, "samples": 240,
         "steps": 3, "air_fraction": 0.6, "clearance_mm": 7.0, "slip_mm": 50.0, "forward_mm": 90.0}
    walking = GaitProblem(walking=WalkingConstraints())
    v = walking.constraint_violations(m)
    assert list(v) == ["lateral", "yaw", "height", "samples", "steps", "air", "clearance", "slip"]
    assert v["lateral"] == pytest.approx(5.0) and v["steps"] == 2.0 and v["slip"] == pytest.approx(20.0)
    assert v["yaw"] == v["height"] == v["samples"] == v["air"] == v["clearance"] == 0.0
    assert walking.penalty(m) == pytest.approx(27.0)
    assert GaitProblem().constraint_violations(m) == {"lateral": pytest.approx(5.0), "yaw": 0.0, "height": 0.0,
                                                      "samples": 0.0}
    assert "max_slip" in GaitProblem(max_slip_mm=40.0).constraint_violations(m)


def test_what_breaks_counts_each_constraint_its_sole_failures_and_survival():
    failed = [["slip"], ["slip", "yaw"], [], ["samples", "height", "slip"], ["air"]]
    b = what_breaks(failed, ["lateral", "yaw", "height", "samples", "steps", "air", "clearance", "slip"])
    assert b["walks"] == 5 and b["failed"]["slip"] == 3 and b["only_cause"]["slip"] == 1
    assert b["failed"]["yaw"] == 1 and b["only_cause"]["yaw"] == 0 and b["only_cause"]["air"] == 1
    assert b["feasible_rate"] == pytest.approx(1 / 5)
    assert b["survival_rate"] == pytest.approx(3 / 5)  # walks 1, 3 and 5 break no Eq. 11-14 constraint
    rows = breaks_rows(b)
    assert [r[0] for r in rows] == ["slip", "air", "height", "samples", "yaw"]
    assert rows[0][2:] == (3, 1)
