"""Foot co-design (issue 21, item 4): the foot's variables in the design vector, set per walk as model fields.

Known truths: a co-designed foot's model fields equal those of a model compiled from the same
FootParams, and a walk on them is the compiled model's walk; the neutral foot is the paper's; a
best.json carries its foot; without co-design nothing about a run changes.
"""

import argparse
import json

import mujoco
import numpy as np
import pytest

from gaitopt.config import RunConfig, SEARCH_SETTINGS, load_config
from gaitopt.errors import InputError
from gaitopt.gait.space import PAPER_SPACE, GaitSpace
from gaitopt.params_io import gait_space_of, load_params, save_params
from gaitopt.problem.defaults import DEFAULT_GAIT
from gaitopt.robot import RobotParams, load_model
from gaitopt.robot.foot_design import (FOOT_NEUTRAL, FOOT_RANGES, FOOT_STARTS, FOOT_VARIABLE_NAMES, FOOT_VARIABLES,
                                       SHORT_HEEL_RATIO, describe_foot, foot_params, foot_values)
from gaitopt.robot.foot_fields import FOOT_MODEL_FIELDS, FootFields
from gaitopt.robot.parameters import toed_foot
from gaitopt.simulation.metrics import walk_metrics
from gaitopt.simulation.perturbations import draw_perturbations
from gaitopt.simulation.rollout import WalkSimulator
from gaitopt.simulation.settings import apply_settings

CODESIGN = GaitSpace(codesign="foot")
#: A foot far from the paper's in every variable, and a corner of the default bounds.
FEET = [(0.38, 0.034, 0.79, 0.30, 2.0), tuple(lo for _, _, (lo, _), _ in FOOT_VARIABLES)]
#: What only the viewer reads (robot.foot_fields leaves it the nominal model's).
VIEWER_ONLY = {"stat.extent", "stat.center", "stat.meansize", "stat.meanmass"}


def model_arrays(model: mujoco.MjModel) -> dict:
    """Every numeric array of a model, and its statistics, by name."""
    out = {}
    for name in dir(model):
        if name.startswith("_"):
            continue
        try:
            value = getattr(model, name)
        except Exception:  # noqa: BLE001 - properties that need arguments
            continue
        if isinstance(value, np.ndarray) and value.dtype.kind in "fiub":
            out[name] = value
    for name in ("meaninertia", "meanmass", "meansize", "extent", "center"):
        out[f"stat.{name}"] = np.asarray(getattr(model.stat, name))
    return out


@pytest.fixture(scope="module")
def simulator():
    return WalkSimulator(space=CODESIGN, settings=SEARCH_SETTINGS)


@pytest.mark.parametrize("values", FEET)
def test_codesigned_foot_fields_equal_a_compiled_model(simulator, values):
    foot = foot_params(values)
    compiled = load_model(params=RobotParams(foot=foot))
    apply_settings(compiled, simulator.settings)
    field_set = model_arrays(simulator.foot_model(foot))
    nominal = model_arrays(simulator.model)
    expected = model_arrays(compiled)
    assert set(field_set) == set(expected)
    changed = {name for name in expected if name not in VIEWER_ONLY and not np.array_equal(expected[name], nominal[name])}
    assert set(FOOT_MODEL_FIELDS) - {"bvh_aabb"} <= changed  # the foot really is another foot
    for name in sorted(set(expected) - VIEWER_ONLY):
        # Both paths read the numbers at the MJCF's 6 digits: what is left is the order of floating-point operations.
        np.testing.assert_allclose(field_set[name], expected[name], rtol=1e-12, atol=1e-15, err_msg=name)


def test_neutral_foot_is_the_papers(simulator):
    assert np.allclose(foot_values(toed_foot()), FOOT_NEUTRAL, rtol=1e-12)
    fields = simulator.foot_fields.fields(foot_params(FOOT_NEUTRAL))
    for name in FOOT_MODEL_FIELDS:
        # The bounding boxes of the toes' capsules pass a rotation: equal to its rounding (1e-18 m).
        atol = 1e-17 if name == "bvh_aabb" else 0.0
        np.testing.assert_allclose(fields[name], getattr(simulator.model, name), rtol=0, atol=atol, err_msg=name)
    assert CODESIGN.names[-5:] == FOOT_VARIABLE_NAMES and CODESIGN.units[-5:] == ("-", "m", "-", "-", "-")


def test_codesigned_walk_is_the_compiled_models_walk(simulator):
    foot = foot_params(FEET[0])
    compiled = WalkSimulator(settings=SEARCH_SETTINGS, params=RobotParams(foot=foot))
    x = np.concatenate([DEFAULT_GAIT, FEET[0]])
    draws = [None] + draw_perturbations(1, compiled.model.nbody, compiled.model.nu, 3)
    ours = simulator.walk_batch([x, x], perturbations=draws)
    theirs = compiled.walk_batch([DEFAULT_GAIT, DEFAULT_GAIT], perturbations=draws)
    for a, b in zip(ours, theirs):
        assert a.foot_params == foot
        assert a.samples == b.samples and a.samples > 0
        np.testing.assert_array_equal(a.qpos, b.qpos)  # the same physics, bit for bit
        ma, mb = walk_metrics(a), walk_metrics(b)
        assert {k: v for k, v in ma.items() if k != "wall_s"} == {k: v for k, v in mb.items() if k != "wall_s"}
    # ... and another foot walks differently (the fields reach the rollout).
    paper = simulator.walk_batch([CODESIGN.widen(DEFAULT_GAIT)])[0]
    assert not np.array_equal(paper.qpos[: ours[0].samples], ours[0].qpos[: paper.samples])


def test_a_foot_out_of_range_is_not_simulated(simulator):
    x = np.concatenate([DEFAULT_GAIT, (0.3, 0.03, 0.75, 0.80, 1.0)])  # the ankle behind the heel plate's end
    walk = simulator.walk_batch([x])[0]
    assert walk.samples == 0 and "ankle_position_ratio" in walk.failure


def test_best_json_round_trips_its_foot(tmp_path):
    x = np.concatenate([DEFAULT_GAIT, FEET[0]])
    path = save_params(tmp_path / "best.json", x, space=CODESIGN, foot="toed")
    y, data = load_params(path)
    space = gait_space_of(data)
    assert space == CODESIGN and np.array_equal(x, y)
    assert space.foot_params(y) == foot_params(FEET[0])
    assert data["foot_params"] == describe_foot(foot_params(FEET[0]))  # JSON keeps a float exactly
    assert data["names"][-5:] == list(FOOT_VARIABLE_NAMES)


def test_commands_walk_a_best_json_on_its_foot(tmp_path):
    from gaitopt.cli.common import load_gait

    x = np.concatenate([DEFAULT_GAIT, FEET[0]])
    save_params(tmp_path / "best.json", x, space=CODESIGN, foot="toed")
    args = argparse.Namespace(run_dir=None, params=str(tmp_path / "best.json"), foot=None, config=None, servo=None)
    y, problem, source = load_gait(args)
    assert problem.space == CODESIGN and "co-designed" in source
    assert problem.space.foot_params(y) == foot_params(FEET[0])
    args.foot = "flat"
    with pytest.raises(InputError, match="co-designs the toed foot"):
        load_gait(args)


def test_bad_foot_in_a_params_file_is_an_input_error(tmp_path):
    x = np.concatenate([DEFAULT_GAIT, (0.3, 0.5, 0.75, 0.3, 1.0)])  # toes of 0.5 m
    (tmp_path / "bad.json").write_text(json.dumps({"x": x.tolist(), "space": CODESIGN.as_dict()}))
    with pytest.raises(InputError, match=r"foot: toe_length_m = 0.5 is outside the allowed range 0\.01\.\.0\.08"):
        load_params(tmp_path / "bad.json")


def test_config_codesign_bounds_and_errors():
    config = load_config(overrides={"gait.codesign": "foot", "robot.foot.toe_length_m": [0.025, 0.035]})
    b = config.bounds_array()
    assert b.shape == (21, 2)
    assert tuple(b[16 + FOOT_VARIABLE_NAMES.index("toe_length_m")]) == (0.025, 0.035)
    assert tuple(b[16 + FOOT_VARIABLE_NAMES.index("heel_ratio")]) == FOOT_VARIABLES[2][2]
    problem = config.problem("search")
    assert problem.space.codesign == "foot" and problem.bounds.shape == (21, 2)
    with pytest.raises(InputError, match=r"robot\.foot\.heel_ratio\[0\] = 0.3 is outside the allowed range 0.5\.\.0.9"):
        load_config(overrides={"gait.codesign": "foot", "robot.foot.heel_ratio": [0.3, 0.8]})
    with pytest.raises(InputError, match="gait.codesign = 'hand' is not one of none, foot"):
        load_config(overrides={"gait.codesign": "hand"})
    with pytest.raises(InputError, match="low < high"):
        load_config(overrides={"robot.foot.toe_length_m": [0.03, 0.02]})
    with pytest.raises(InputError, match="has no toes"):
        load_config(overrides={"gait.codesign": "foot", "foot": "flat"})
    lo, hi = FOOT_RANGES["ankle_position_ratio"]
    with pytest.raises(InputError, match="ankle sits on the heel plate"):
        load_config(overrides={"robot.foot.ankle_position_ratio": [lo, 0.8]})


def test_without_codesign_nothing_changes():
    identity = RunConfig(gait=PAPER_SPACE).identity()
    assert "robot" not in identity and set(identity["gait"]) == {"clearance", "free_cycle", "stabilizer"}
    assert PAPER_SPACE.as_dict() == {"clearance": False, "free_cycle": False, "stabilizer": "none"}
    assert RunConfig(gait=PAPER_SPACE).problem().key()["space"] == PAPER_SPACE.as_dict()
    assert "robot" not in RunConfig().identity()  # the walk engine (the default) has no foot to co-design
    assert PAPER_SPACE.foot_params(DEFAULT_GAIT) is None and PAPER_SPACE.dim == 16
    on = RunConfig(gait=CODESIGN).identity()
    assert on["gait"]["codesign"] == "foot" and on["robot"]["foot"]["toe_length_m"] == list(FOOT_VARIABLES[1][2])


def test_the_codesign_prior_starts_at_the_short_foot_unless_told_the_papers():
    heel = 16 + FOOT_VARIABLE_NAMES.index("heel_ratio")
    short = load_config(overrides={"gait.codesign": "foot"})
    centre = short.problem("search").prior_centre()
    assert centre[heel] == SHORT_HEEL_RATIO == FOOT_VARIABLES[2][2][0]
    assert np.array_equal(np.delete(centre, heel), np.delete(CODESIGN.widen(DEFAULT_GAIT), heel))
    assert foot_params(FOOT_STARTS["short"]).length_m == pytest.approx(0.100)  # 28 mm of toes / (1 - 0.72)
    paper = load_config(overrides={"gait.codesign": "foot", "robot.foot_start": "paper"})
    assert np.array_equal(paper.problem("search").prior_centre(), CODESIGN.widen(DEFAULT_GAIT))
    # The paper's start is the one co-design runs were stored with: their identity is unchanged.
    assert "foot_start" not in paper.identity()["robot"] and short.identity()["robot"]["foot_start"] == "short"
    assert short.problem().key() == paper.problem().key()  # where the search starts, not what a walk is
    # The start is clipped into the bounds like any centre; without co-design there is no foot to start.
    held = load_config(overrides={"gait.codesign": "foot", "robot.foot.heel_ratio": [0.75, 0.8]})
    assert held.problem("search").prior_centre()[heel] == 0.75
    assert np.array_equal(load_config(None, {"gait.family": "paper"}).problem("search").prior_centre(), DEFAULT_GAIT)
    with pytest.raises(InputError, match="robot.foot_start = 'long' is not one of paper, short"):
        load_config(overrides={"gait.codesign": "foot", "robot.foot_start": "long"})


def test_replay_and_video_draw_the_walks_foot():
    from gaitopt.robot.model import foot_robot_params, load_foot_model, robot_params

    foot = foot_params(FEET[0])
    model = load_foot_model("toed", foot)
    assert model.geom("left_heel").size[0] == pytest.approx(foot.heel_length_m / 2, rel=1e-6)
    assert foot_robot_params("toed", toed_foot()) == robot_params("toed")  # the named foot: its cached MJCF
