"""Shared fixtures: simulators are built once per session (model compile ~50 ms)."""

import pytest

from gaitopt.simulation import WalkSimulator


@pytest.fixture(scope="session")
def toed_sim():
    return WalkSimulator("toed")


@pytest.fixture(scope="session")
def flat_sim():
    return WalkSimulator("flat")


def hold_home_controls(sim):
    """Actuator targets that hold the home pose (legs straight) for a whole walk, rad."""
    import numpy as np

    ctrl = sim.controls(np.zeros(16))
    ctrl[:, sim._leg_actuators] = 0.0
    return ctrl
