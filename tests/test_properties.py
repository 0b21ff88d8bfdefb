"""Property-based tests: the walk and the problem never crash, whatever the design; bad configs never pass."""

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gaitopt.config import RunConfig, RANGES, load_config
from gaitopt.errors import InputError
from gaitopt.gait.space import CODESIGNS, STABILIZERS, GaitSpace
from gaitopt.hardware.krs import PERIOD_RANGE_S, check_period
from gaitopt.hardware.player import SPEED_RANGE, check_speed
from gaitopt.problem import DEFAULT_BOUNDS, GaitProblem
from gaitopt.problem.problem import SKIPPED_WALKS, robust_score
from gaitopt.robot.foot_design import FOOT_NEUTRAL, FOOT_RANGES, FOOT_VARIABLE_NAMES, foot_params
from gaitopt.robot.model import robot_params
from gaitopt.robot.parameters import FOOT_NAMES
from gaitopt.simulation.settings import CONES, INTEGRATORS, SimSettings
from gaitopt.simulation.settings import RANGES as SIM_RANGES
from gaitopt.zmp.plan import ZmpParams

PROBLEM = GaitProblem("toed")
LOW, HIGH = DEFAULT_BOUNDS[:, 0], DEFAULT_BOUNDS[:, 1]

in_bounds = st.lists(st.floats(0.0, 1.0), min_size=16, max_size=16).map(lambda u: LOW + np.array(u) * (HIGH - LOW))
far_beyond = st.lists(st.floats(-1e4, 1e4, allow_nan=False), min_size=16, max_size=16).map(np.array)
anything = st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=16, max_size=16).map(np.array)


def check_outcome(x):
    out = PROBLEM.evaluate(x)
    assert out["penalty"] >= 0.0
    if out["completed"]:
        for key in ("forward_mm", "lateral_mm", "yaw_deg", "com_height_mm", "slip_mm", "peak_torque_nm"):
            assert math.isfinite(out[key]), key
    else:
        assert out["samples"] < 240 and out["failure"]
        assert out["penalty"] >= 1.0  # an incomplete walk is never feasible
    assert out["feasible"] == (out["penalty"] == 0.0)


FAST = settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
LONG = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@FAST
@given(in_bounds)
def test_walk_in_bounds_never_raises(x):
    check_outcome(x)


@FAST
@given(far_beyond)
def test_walk_far_beyond_bounds_never_raises(x):
    check_outcome(x)


@FAST
@given(anything)
def test_walk_of_any_floats_never_raises(x):
    check_outcome(x)


@pytest.mark.slow
@LONG
@given(st.one_of(in_bounds, far_beyond))
def test_walk_never_raises_long(x):
    check_outcome(x)


numeric_fields = sorted(k for k, (lo, hi) in RANGES.items() if lo != hi)


def _set(path, value):
    *parents, leaf = path.split(".")
    data = node = {}
    for p in parents:
        node = node.setdefault(p, {})
    node[leaf] = value
    return data


@st.composite
def invalid_config(draw):
    path = draw(st.sampled_from(numeric_fields))
    lo, hi = RANGES[path]
    bad = draw(st.one_of(
        st.floats(max_value=lo, exclude_max=True, allow_nan=False, allow_infinity=False, min_value=-1e12),
        st.floats(min_value=hi, exclude_min=True, allow_nan=False, allow_infinity=False, max_value=1e12),
        st.just(float("nan")), st.just(float("inf")), st.text(max_size=5), st.booleans(),
    ))
    return path, bad


@settings(max_examples=200, deadline=None)
@given(invalid_config())
def test_every_invalid_config_value_is_rejected(case):
    path, bad = case
    with pytest.raises(InputError) as err:
        load_config(None, _flatten(_set(path, bad)))
    assert path.split(".")[-1] in str(err.value)


@settings(max_examples=100, deadline=None)
@given(st.text(alphabet="abcdefghijklmnopqrstuvwxyz_", min_size=1, max_size=12))
def test_unknown_keys_are_rejected(name):
    known = {f.name for f in dataclasses.fields(RunConfig)}
    if name in known:
        return
    with pytest.raises(InputError, match="unknown key"):
        load_config(None, {name: 1})


def _flatten(d, prefix=""):
    out = {}
    for k, v in d.items():
        key = f"{prefix}.{k}" if prefix else k
        if isinstance(v, dict):
            out.update(_flatten(v, key))
        else:
            out[key] = v
    return out


#: Choice fields checked by errors.check_choice: (field, its choices, a call that sets it).
CHOICE_FIELDS = [
    ("integrator", INTEGRATORS, lambda v: SimSettings(integrator=v)),
    ("cone", CONES, lambda v: SimSettings(cone=v)),
    ("stabilizer", STABILIZERS, lambda v: GaitSpace(stabilizer=v)),
    ("codesign", CODESIGNS, lambda v: GaitSpace(codesign=v)),
    ("foot", FOOT_NAMES, robot_params),
    ("skipped", SKIPPED_WALKS, lambda v: robust_score([0.0], [100.0], 1, 0.5, 0.8, skipped=v)),
]


@settings(max_examples=60, deadline=None)
@given(st.sampled_from(CHOICE_FIELDS), st.text(max_size=8))
def test_a_choice_outside_its_choices_is_one_line_naming_them(field, value):
    name, choices, make = field
    if value in choices:
        make(value)  # every allowed value is accepted
        return
    with pytest.raises(InputError) as err:
        make(value)
    message = str(err.value)
    assert "\n" not in message and message.startswith(f"{name}: {value!r} is not one of ")
    assert message.endswith(", ".join(choices))


#: Bounded fields checked by errors.check_number: (field, low, high, unit, a call that sets it).
RANGE_FIELDS = [
    ("floor_friction", *SIM_RANGES["floor_friction"], "", lambda v: SimSettings(floor_friction=v)),
    ("impratio", *SIM_RANGES["impratio"], "", lambda v: SimSettings(impratio=v)),
    ("foot: toe_length_m", *FOOT_RANGES["toe_length_m"], "",
     lambda v: foot_params([v if n == "toe_length_m" else x for n, x in zip(FOOT_VARIABLE_NAMES, FOOT_NEUTRAL)])),
    ("step_length_mm", *ZmpParams.RANGES["step_length_mm"], lambda v: ZmpParams(step_length_mm=v)),
    ("period_s", *PERIOD_RANGE_S, "s", check_period),
    ("speed", *SPEED_RANGE, "x real time", check_speed),
]


@settings(max_examples=80, deadline=None)
@given(st.sampled_from(RANGE_FIELDS), st.floats(-1e6, 1e6, allow_nan=False))
def test_a_number_outside_its_range_is_one_line_naming_the_range(field, value):
    name, low, high, unit, make = field
    if low <= value <= high:
        make(value)  # every value in the range is accepted
        return
    with pytest.raises(InputError) as err:
        make(value)
    message = str(err.value)
    assert "\n" not in message and message.startswith(f"{name} = ")
    assert message.endswith(f"is outside the allowed range {low:g}..{high:g}" + (f" {unit}" if unit else ""))
    assert float(message.split(" = ")[1].split(" ")[0]) == value  # the value as given, every digit
