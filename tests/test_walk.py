"""The 4.8 s walk: stands, falls when it should, deterministic, diverges gracefully."""

import numpy as np
from conftest import hold_home_controls
import pytest

from gaitopt.gait import crouch_design
from gaitopt.problem.defaults import DEFAULT_GAIT
from gaitopt.simulation import FULL_SAMPLES, SimSettings, WalkSimulator




def test_standing_pose_stays_up_for_the_whole_walk(toed_sim, flat_sim):
    for sim in (toed_sim, flat_sim):
        r = sim.simulate(hold_home_controls(sim))
        assert r.completed and r.samples == FULL_SAMPLES == 240
        assert r.com_mm[:, 2].min() > 243.0
        assert r.com_height_mm > 243.0
        assert abs(r.forward_mm) < 2 and abs(r.lateral_mm) < 2 and abs(r.yaw_deg) < 0.5
        assert r.steps == 0 and r.double_support_fraction > 0.995


def test_zero_design_crouches_and_recovers(toed_sim):
    r = toed_sim.walk(np.zeros(16))
    assert r.completed and r.com_mm[:, 2].min() > 243.0 and r.com_height_mm > 243.0


def test_violent_gait_falls(toed_sim):
    x = crouch_design()
    x[[1, 5, 9, 13]] = [12.0, 40.0, 50.0, 40.0]
    r = toed_sim.walk(x)
    assert r.com_height_mm < 243.0


def test_default_gait_walks_forward_and_stays_up(toed_sim, flat_sim):
    for sim in (toed_sim, flat_sim):
        r = sim.walk(DEFAULT_GAIT)
        assert r.completed
        assert r.forward_mm > 20.0
        assert r.com_height_mm > 243.0
        assert abs(r.lateral_mm) < 20.0 and abs(r.yaw_deg) < 5.0


def test_same_design_gives_bit_identical_results(toed_sim):
    a = toed_sim.walk(DEFAULT_GAIT)
    b = toed_sim.walk(DEFAULT_GAIT.copy())
    assert a.metrics() | {"wall_s": 0} == b.metrics() | {"wall_s": 0}
    for name, value in a.trajectories().items():
        assert np.array_equal(value, b.trajectories()[name], equal_nan=True), name


def test_result_keeps_trajectories_at_every_sample(toed_sim):
    r = toed_sim.walk(DEFAULT_GAIT)
    n = FULL_SAMPLES + 1  # t = 0 plus 240 samples
    assert r.time_s.shape == (n,) and r.time_s[-1] == pytest.approx(4.8)
    assert r.com_mm.shape == (n, 3)
    assert r.commanded_deg.shape == r.measured_deg.shape == (n, 10)
    # The servos track their commands within a few degrees while the robot walks.
    assert np.abs(r.commanded_deg - r.measured_deg).mean() < 3.0


def test_positive_sway_moves_the_com_sideways(toed_sim):
    """Roll convention: a pelvis roll (b1 > 0) shifts the CoM in one lateral direction, b1 < 0 the other."""
    shifts = []
    for b1 in (4.0, -4.0):
        x = crouch_design()
        x[1] = b1
        r = toed_sim.walk(x)
        i = np.searchsorted(r.time_s, 1.2)  # cos(w t) = 1: the roll is at its extreme
        shifts.append(r.com_mm[i, 1] - r.com_mm[0, 1])
    assert shifts[0] * shifts[1] < 0 and abs(shifts[0]) > 3.0


def test_diverging_simulation_is_a_result_not_a_crash():
    settings = SimSettings(timestep_s=0.005, integrator="euler")
    sim = WalkSimulator("toed", settings)
    sim.model.dof_armature[:] = 0.0  # remove the regularisation: stiff toes at a 5 ms Euler step blow up
    sim.model.actuator_gainprm[:, 0] *= 50
    sim.model.actuator_biasprm[:, 1] *= 50
    sim.model.actuator_forcerange[:] *= 1000
    r = sim.walk(DEFAULT_GAIT)
    assert not r.completed
    assert r.samples < 240
    assert r.failure.startswith("diverged")
    assert np.isfinite([r.forward_mm, r.lateral_mm, r.yaw_deg, r.com_height_mm]).all()
