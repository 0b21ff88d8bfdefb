"""Foot slip, contact phases and the centre of pressure, on cases whose answer is known."""

import numpy as np
from conftest import hold_home_controls
import pytest

from gaitopt.simulation import Perturbation
from gaitopt.simulation.metrics import centre_of_pressure, sliding_mm, support_margin_mm, touchdowns




def test_slip_is_zero_for_a_robot_standing_still(toed_sim, flat_sim):
    for sim in (toed_sim, flat_sim):
        r = sim.simulate(hold_home_controls(sim))
        # Zero up to the creep that MuJoCo's soft contacts allow (about 0.1 mm/s per foot here),
        # against 50-100 mm for a walk.
        assert r.slip_mm < 2.0
        assert r.steps == 0


def test_slip_is_positive_for_a_robot_dragged_along_the_floor(flat_sim):
    """Low friction and a sideways pull: the feet slide about as far as the body moves."""
    drag = Perturbation(floor_friction_scale=0.05, push_n=4.0, push_start_s=1.0, push_duration_s=1.0)
    r = flat_sim.simulate(hold_home_controls(flat_sim), drag)
    assert r.lateral_mm > 20.0
    # Both feet slide with the body: summed slip is about twice the body's displacement.
    assert r.slip_mm > 1.5 * r.lateral_mm


def test_cop_lies_inside_the_support_polygon_for_a_robot_standing_still(toed_sim, flat_sim):
    for sim in (toed_sim, flat_sim):
        r = sim.simulate(hold_home_controls(sim))
        assert r.cop_margin_mm > 15.0
        # Standing symmetric: CoP between the feet, under the CoM.
        cop = r.cop_mm[-1]
        assert abs(cop[1] - r.com_mm[-1, 1]) < 5.0 and abs(cop[0] - r.com_mm[-1, 0]) < 10.0


def test_metric_functions_on_known_inputs():
    v = np.array([[0.1, 0.0]] * 100)  # 0.1 m/s for 100 steps of 1 ms in contact: 10 mm
    assert sliding_mm(v, np.ones(100, bool), 0.001) == pytest.approx(10.0)
    assert sliding_mm(v, np.zeros(100, bool), 0.001) == 0.0
    assert touchdowns(np.array([1, 1, 0, 0, 0, 1, 1, 0, 1]), min_gap_steps=2) == 1
    square = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    assert support_margin_mm(np.array([0.5, 0.5]), square) == pytest.approx(500.0)
    assert support_margin_mm(np.array([1.5, 0.5]), square) == pytest.approx(-500.0)
    cop = centre_of_pressure(np.array([[0.0, 0.0], [1.0, 0.0]]), np.array([1.0, 3.0]))
    assert np.allclose(cop, [0.75, 0.0])
