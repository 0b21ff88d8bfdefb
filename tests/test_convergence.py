"""The default simulation setting stays converged: halving the time step barely moves the metrics.

Tolerances of issue 7: forward 5 mm, lateral 5 mm, yaw 1 deg, for the fixed gaits (the default
gait and gaits that stood up in a fixed random sample, tests/fixtures/convergence_gaits.json).
If someone changes the default integrator, step or contact settings and this fails, rerun
benchmarks/convergence.py and read docs/convergence.md before loosening anything.
"""

import json
from pathlib import Path

import numpy as np
import pytest

from gaitopt.problem.defaults import DEFAULT_GAIT
from gaitopt.simulation import SimSettings, WalkSimulator

GAITS = {"default": DEFAULT_GAIT, **{k: np.array(v) for k, v in json.loads(
    (Path(__file__).parent / "fixtures" / "convergence_gaits.json").read_text())["gaits"].items()}}
TOLERANCE = {"forward_mm": 5.0, "lateral_mm": 5.0, "yaw_deg": 1.0}


@pytest.fixture(scope="module")
def simulators():
    base = SimSettings()
    return WalkSimulator("toed", base), WalkSimulator("toed", base.halved())


@pytest.mark.parametrize("name", sorted(GAITS))
def test_halving_the_default_time_step_changes_metrics_within_tolerance(simulators, name):
    full, half = (sim.walk(GAITS[name]) for sim in simulators)
    assert full.completed and half.completed
    for key, tol in TOLERANCE.items():
        assert abs(getattr(full, key) - getattr(half, key)) <= tol, (key, getattr(full, key), getattr(half, key))
