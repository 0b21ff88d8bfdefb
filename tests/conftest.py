"""Shared fixtures: simulators are built once per session (model compile ~50 ms)."""

import pytest

from gaitopt.simulation import WalkSimulator


@pytest.fixture(scope="session")
def toed_sim():
    return WalkSimulator("toed")


@pytest.fixture(scope="session")
def flat_sim():
    return WalkSimulator("flat")
