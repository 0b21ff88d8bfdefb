"""Eq. 11-16 on hand-computed cases: each constraint at, just inside and just outside its limit,
the paper's sign slip fixed (gaitopt.problem.problem's module docstring), and F = -Z_f + 1000 P.

Limits (mm, deg, samples): |X_f| <= 20, |R_f| <= 5, Y_f >= 243, N = 240. Every expected number
below is worked out by hand from those limits, not from the code.
"""

import numpy as np
import pytest

from gaitopt.problem.problem import (
    COM_HEIGHT_MIN_MM,
    GAMMA,
    LATERAL_LIMIT_MM,
    YAW_LIMIT_DEG,
    GaitProblem,
    penalised_objective,
    violations,
)

#: A robot that walked straight, stood up and completed every sample: every v_i = 0.
GOOD = dict(lateral_mm=0.0, yaw_deg=0.0, com_height_mm=260.0, samples=240)


def v(**changes):
    """Violations (v1, v2, v3, v4) of GOOD with some metrics changed."""
    return violations(**{**GOOD, **changes}).tolist()


def test_the_limits_are_the_papers():
    assert (LATERAL_LIMIT_MM, YAW_LIMIT_DEG, COM_HEIGHT_MIN_MM, GAMMA) == (20.0, 5.0, 243.0, 1000.0)


@pytest.mark.parametrize("lateral_mm,expected", [
    (0.0, 0.0), (19.9, 0.0), (20.0, 0.0), (-20.0, 0.0), (20.5, 0.5), (-20.5, 0.5), (35.0, 15.0),
])
def test_v1_lateral_deviation(lateral_mm, expected):
    assert v(lateral_mm=lateral_mm) == pytest.approx([expected, 0.0, 0.0, 0.0], abs=1e-12)


@pytest.mark.parametrize("yaw_deg,expected", [
    (0.0, 0.0), (4.9, 0.0), (5.0, 0.0), (-5.0, 0.0), (5.25, 0.25), (-5.25, 0.25), (-30.0, 25.0),
])
def test_v2_yaw(yaw_deg, expected):
    assert v(yaw_deg=yaw_deg) == pytest.approx([0.0, expected, 0.0, 0.0], abs=1e-12)


@pytest.mark.parametrize("com_height_mm,expected", [
    (300.0, 0.0), (243.1, 0.0), (243.0, 0.0), (242.5, 0.5), (200.0, 43.0), (80.0, 163.0),
])
def test_v3_com_height(com_height_mm, expected):
    assert v(com_height_mm=com_height_mm) == pytest.approx([0.0, 0.0, expected, 0.0], abs=1e-12)


@pytest.mark.parametrize("samples,expected", [(240, 0.0), (239, 1.0), (120, 120.0), (0, 240.0)])
def test_v4_samples(samples, expected):
    assert v(samples=samples) == [0.0, 0.0, 0.0, expected]


def test_the_papers_sign_slip_is_fixed():
    """The paper's g1 = 20 - |X_f|, g3 = Y_f - 243, g4 = N - 240 summed as max(g, 0) would
    penalise a straight walk (g1 = 20) and a robot standing tall (g3 = 17), and let a fallen one
    through. Fixed: a robot above 243 mm with N = 240, straight, is not penalised at all; a fallen
    one is."""
    upright = violations(lateral_mm=0.0, yaw_deg=0.0, com_height_mm=260.0, samples=240)
    assert upright.tolist() == [0.0, 0.0, 0.0, 0.0]
    fallen = violations(lateral_mm=0.0, yaw_deg=0.0, com_height_mm=80.0, samples=240)
    assert fallen.sum() == pytest.approx(163.0)  # 243 - 80
    diverged = violations(lateral_mm=0.0, yaw_deg=0.0, com_height_mm=80.0, samples=150)
    assert diverged.sum() == pytest.approx(163.0 + 90.0)


def test_violations_broadcast_over_arrays():
    out = violations(np.array([0.0, 25.0]), 6.0, np.array([250.0, 240.0]), 240)
    assert out.shape == (2, 4)
    np.testing.assert_allclose(out, [[0.0, 1.0, 0.0, 0.0], [5.0, 1.0, 3.0, 0.0]], atol=1e-12)


def test_slip_constraint_v5_only_when_a_limit_is_set():
    assert violations(0.0, 0.0, 260.0, 240, slip_mm=100.0).shape == (4,)  # no limit: no v5, slip ignored
    assert violations(0.0, 0.0, 260.0, 240, slip_mm=40.0, max_slip_mm=40.0).tolist() == [0.0] * 5
    assert violations(0.0, 0.0, 260.0, 240, slip_mm=45.0, max_slip_mm=40.0)[4] == pytest.approx(5.0)


@pytest.mark.parametrize("forward_mm,penalty,expected", [
    (177.96, 0.0, -177.96),        # the paper's gait, feasible: F = -Z_f
    (300.0, 0.5, 200.0),           # -300 + 1000 * 0.5
    (0.0, 163.0, 163000.0),        # a fall in place
    (-20.0, 0.0, 20.0),            # walking backwards costs
])
def test_f_is_minus_z_plus_1000_p(forward_mm, penalty, expected):
    assert float(penalised_objective(forward_mm, penalty)) == pytest.approx(expected)


def test_any_violation_costs_more_than_any_distance():
    """1 mm over a limit (1000) outweighs a 900 mm walk: a feasible standing robot (F = 0) beats it."""
    assert float(penalised_objective(900.0, 1.0)) > float(penalised_objective(0.0, 0.0))


def test_objective_from_responses_by_hand():
    """Responses in GaitProblem's order: forward, lateral, yaw, CoM height, completion (N / 240).
    Heights of 300 mm are above the problem's CoM bound however it is set (the paper's 243 mm, or
    a drop from the model's standing height), so these rows are exact by hand."""
    responses = np.array([
        [178.0, 0.0, 0.0, 300.0, 1.0],       # feasible: -178
        [178.0, 20.0, -5.0, 300.0, 1.0],     # lateral and yaw exactly at their limits: -178
        [300.0, 21.0, 0.0, 300.0, 1.0],      # 1 mm lateral: -300 + 1000
        [100.0, 0.0, -6.0, 300.0, 1.0],      # 1 deg yaw: -100 + 1000
        [50.0, 0.0, 0.0, 300.0, 0.5],        # half the samples: -50 + 1000 * 120
        [10.0, 0.0, 0.0, 300.0, 1.2],        # completion above 1 is 240 samples, not 288: -10
        [10.0, 0.0, 0.0, 300.0, -0.1],       # below 0 is 0 samples: -10 + 1000 * 240
    ])
    F = GaitProblem().objective_from_responses(responses)
    assert F.shape == (7,)
    assert F.tolist() == pytest.approx([-178.0, -178.0, 700.0, 900.0, 119950.0, -10.0, 239990.0])


def test_objective_from_responses_penalises_a_fall_by_1000_per_mm():
    """A fallen robot (CoM at 100 or 99 mm, far below any bound) pays gamma for each mm below the
    bound; the same walk standing tall pays nothing (the sign slip, through the problem)."""
    tall, fallen, lower = GaitProblem().objective_from_responses(np.array([
        [50.0, 0.0, 0.0, 300.0, 1.0], [50.0, 0.0, 0.0, 100.0, 1.0], [50.0, 0.0, 0.0, 99.0, 1.0]]))
    assert tall == pytest.approx(-50.0)
    assert fallen > -50.0 + 1000.0 * 100.0  # bound above 200 mm: more than 100 mm below it
    assert lower - fallen == pytest.approx(1000.0)
