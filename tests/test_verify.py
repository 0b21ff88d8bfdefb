"""Verification: dt/2 and perturbations catch fragile gaits; perturbations are reproducible by seed."""

import numpy as np
import pytest

import gaitopt
from gaitopt.problem.defaults import DEFAULT_GAIT
from gaitopt.problem.problem import GaitProblem, RobustGaitProblem
from gaitopt.simulation import SimSettings
from gaitopt.simulation.perturbations import PerturbationRanges, draw_perturbations, only_factor, play_operator
from gaitopt.verify import verify_design


def test_verify_reports_the_model_form_check_and_each_factor():
    """verify's other-contact-model walk is exactly the gait walked under that setting, its changes are
    the differences, and the weakest factor is the one with the lowest feasible rate."""
    settings = SimSettings()
    v = verify_design(GaitProblem(foot="flat", settings=settings), DEFAULT_GAIT, draws=2, seed=5, factor_draws=2)
    other = GaitProblem(foot="flat", settings=settings.other_contact_model()).evaluate(DEFAULT_GAIT)
    assert v["contact_model"]["forward_mm"] == other["forward_mm"]
    assert v["contact_model_change"]["yaw_deg"] == abs(other["yaw_deg"] - v["nominal"]["yaw_deg"])
    assert set(v["by_factor"]) == {"design", "friction", "mass", "delay", "gain", "trim", "backlash", "torque"}
    assert v["by_factor"][v["weakest_factor"]] == min(v["by_factor"].values())
    assert v["push_impulse_survived_ns"] >= 0.0
    if not (v["dt_half_within_tolerance"] and v["contact_model_within_tolerance"]):
        assert v["verdict"] == "fragile"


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
