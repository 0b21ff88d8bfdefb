"""Walking required (issue 19): the walking metrics and constraints, the two settings, staged racing, fresh draws."""

import math
from dataclasses import replace

import numpy as np
import pytest

import gaitopt
from gaitopt.config import RunConfig, load_config
from gaitopt.gait import crouch_design
from gaitopt.gait.space import PAPER_SPACE
from gaitopt.problem.defaults import DEFAULT_GAIT
from gaitopt.problem.problem import (GaitProblem, RobustGaitProblem, WalkingConstraints, optimistic_objective,
                                     robust_score)
from gaitopt.simulation.metrics import air_fraction, air_phases, swing_clearance_mm, walk_metrics
from gaitopt.simulation.perturbations import draw_perturbations
from gaitopt.storage import RunDatabase

WALKING = WalkingConstraints()
#: A walk that meets every walking constraint: 8 steps, feet in the air 60 %, 12 mm clearance, slip a tenth of Z_f.
WALKS = dict(steps=8, air_fraction=0.6, clearance_mm=12.0, slip_mm=10.0, forward_mm=100.0)


def test_air_phases_clearance_and_air_fraction_on_known_arrays():
    contact = np.array([1, 1, 0, 0, 0, 1, 1, 0, 1, 0, 0, 0, 0], dtype=bool)
    assert [(p.start, p.stop) for p in air_phases(contact, 3)] == [(2, 5), (9, 13)]  # the 1-row gap is chatter
    height = np.array([0, 0, 0.004, 0.009, 0.002, 0, 0, 0.05, 0, 0.001, 0.006, 0.003, 0.001])
    assert swing_clearance_mm(height, contact, 3) == pytest.approx([9.0, 6.0])
    both = np.stack([contact, np.ones_like(contact)], axis=1)
    t = np.arange(len(contact)) * 0.1
    assert air_fraction(both, t, (0.0, 1.3)) == pytest.approx(8 / 13)
    assert air_fraction(both, t, (0.0, 0.2)) == 0.0  # both feet down in the first two rows
    assert air_fraction(both, t, (5.0, 6.0)) == 0.0  # an empty window


@pytest.mark.parametrize("field, bad, violation", [
    ("steps", 3, [2.0, 0, 0, 0]),                       # two landings short
    ("air_fraction", 0.4, [0, 10.0, 0, 0]),             # 10 percentage points short
    ("clearance_mm", 2.0, [0, 0, 3.0, 0]),              # 3 mm short
    ("slip_mm", 50.0, [0, 0, 0, 50.0 - 100.0 / 3]),     # slip over a third of Z_f
])
def test_each_walking_constraint_on_a_walk_that_violates_it_and_one_that_meets_it(field, bad, violation):
    assert WALKING.violations(**WALKS).tolist() == [0.0, 0.0, 0.0, 0.0]
    assert WALKING.violations(**{**WALKS, field: bad}).tolist() == pytest.approx(violation)


def test_a_backward_walk_may_not_slip_at_all():
    assert WALKING.violations(**{**WALKS, "forward_mm": -20.0})[3] == pytest.approx(10.0)


@pytest.mark.parametrize("forward_mm, steps, slip_mm, violation", [
    (30.0, 8, 20.0, 0.0),    # a short stride: Z_f / 3 = 10 mm, but 8 steps may slide 4 mm each, up to 2 Z_f / 3 = 20
    (30.0, 8, 21.0, 1.0),    # ... and no more than 2 Z_f / 3
    (30.0, 20, 25.0, 5.0),   # a shuffle of many steps: the floor stops at 2 Z_f / 3, slip comparable to Z_f fails
    (150.0, 8, 50.0, 0.0),   # a long stride: Z_f / 3 = 50 mm is the larger bound
    (60.0, 5, 21.0, 1.0),    # 5 steps x 4 mm = 20 mm = Z_f / 3
])
def test_the_slip_bound_is_a_third_of_z_f_or_4_mm_a_step_up_to_two_thirds(forward_mm, steps, slip_mm, violation):
    """slip <= max(Z_f / 3, min(4 mm x steps, 2 Z_f / 3)): the per-step floor of docs/benchmarks/slip.md."""
    v = WALKING.violations(**{**WALKS, "forward_mm": forward_mm, "steps": steps, "slip_mm": slip_mm})
    assert v[3] == pytest.approx(violation)
    off = WalkingConstraints(slip_per_step_mm=0.0)  # the rule before the floor: Z_f / 3 alone
    assert off.violations(**{**WALKS, "forward_mm": 30.0, "slip_mm": 20.0})[3] == pytest.approx(10.0)


def test_walking_is_in_the_default_problem_and_verify_and_not_in_the_papers(toed_sim):
    robust, paper = RunConfig().problem(), load_config(None, {"objective": "paper"}).problem()
    assert robust.walking == WALKING and paper.walking is None
    assert robust.single_walk().walking == WALKING  # what verify scores each walk with
    # The documented default gait steps (9 landings, 59 % in the air) and slides more than a third of its
    # Z_f, but under 4 mm a step (the slip bound's floor), and lifts its feet under 5 mm: feasible for the
    # paper, not for the walking problem, by its clearance alone.
    m = walk_metrics(toed_sim.walk(DEFAULT_GAIT))
    assert m["steps"] >= 5 and m["air_fraction"] >= 0.5
    assert m["forward_mm"] / 3 < m["slip_mm"] <= min(4.0 * m["steps"], 2 * m["forward_mm"] / 3)
    assert m["clearance_mm"] < 5.0
    plain = GaitProblem()
    assert plain.score(m)["feasible"]
    walking = replace(plain, walking=WALKING).score(m)
    assert not walking["feasible"]
    assert walking["penalty"] == pytest.approx(5.0 - m["clearance_mm"])


def test_a_robot_standing_still_is_not_walking(toed_sim):
    # Crouching and standing up again unloads a foot for a moment (a millimetre or two, tens of ms),
    # which is neither a step cycle nor a swing that clears the floor.
    m = walk_metrics(toed_sim.walk(crouch_design()))
    assert m["samples"] == 240 and m["steps"] < 5 and m["air_fraction"] < 0.1 and m["clearance_mm"] < 3.0
    v = WALKING.violations(m["steps"], m["air_fraction"], m["clearance_mm"], m["slip_mm"], m["forward_mm"])
    assert v[0] >= 1.0 and v[1] > 40.0 and v[2] > 2.0


def test_the_two_settings_are_the_run_configs_search_and_simulation():
    config = RunConfig()
    search, verify = config.problem("search"), config.problem("verify")
    assert search.settings == config.search and verify.settings == config.simulation
    assert search.settings.timestep_s == 0.0025 and verify.settings.timestep_s == 0.001
    assert replace(search, settings=verify.settings) == verify  # nothing else differs
    with pytest.raises(ValueError, match="setting"):
        config.problem("fast")


def test_optimistic_objective_bounds_the_final_score():
    p, z = [0.0, 0.0, 0.0, 0.0], [50.0, 40.0, 60.0, 45.0]
    best_case = optimistic_objective(p, z, 16, 0.2, 0.8)
    for rest in ([0.0] * 12, [1.0] * 3 + [0.0] * 9):
        final = robust_score(p + rest, z + [30.0] * 12, 16, 0.2, 0.8)["objective"]
        assert best_case <= final
    assert robust_score(p, z, 16, 0.2, 0.8)["feasible"] is False  # 4 of 16 walks: not yet feasible


@pytest.fixture(scope="module")
def staged():
    """A robust problem with three stages on the flat foot (the search setting), walking not required."""
    return replace(RunConfig(foot="flat", gait=PAPER_SPACE).problem("search"), walking=None, stages=(1, 2, 4))


def test_staged_racing_counts_exactly_the_walks_it_ran(staged):
    falls = crouch_design()
    falls[[1, 5, 9, 13]] = [12.0, 40.0, 50.0, 40.0]
    alone = staged.for_batch(0, math.inf).evaluate_batch([falls, DEFAULT_GAIT])
    assert alone[0]["n_walks"] == 1 and alone[1]["n_walks"] == 4
    # Against an incumbent it cannot beat, the standing gait stops at its nominal walk.
    beaten = staged.for_batch(0, -1e6).evaluate_batch([DEFAULT_GAIT])[0]
    assert beaten["n_walks"] == 1 and not beaten["feasible"]
    for out in alone + [beaten]:
        assert out["n_walks"] == len(out["walk_forward_mm"]) == len(out["walk_feasible"])


def test_staged_run_budget_is_every_walk_and_the_best_ran_all_stages(tmp_path, staged):
    store = RunDatabase.in_directory(tmp_path)
    try:
        r = gaitopt.minimize(staged, method="random", budget=40, seed=0, store=store)
        rows = store.rows()
    finally:
        store.close()
    assert r.n_walks == sum(row.metrics["n_walks"] for row in rows) <= 40
    assert r.n_evaluations == len(rows)
    assert all(row.metrics["n_walks"] == len(row.metrics["walk_forward_mm"]) for row in rows)
    if r.feasible:
        assert r.metrics["n_walks"] == 4


def test_fresh_draws_per_batch_and_no_verify_draw_was_seen_by_the_search(staged):
    a, b = staged.for_batch(0, math.inf).perturbations(), staged.for_batch(8, math.inf).perturbations()
    assert a == staged.for_batch(0, 5.0).perturbations()  # a batch's draws do not depend on the incumbent
    assert not set(a) & set(b)
    holdout = staged.holdout_perturbations(5)
    model = staged.simulator().model
    verify = draw_perturbations(50, model.nbody, model.nu, RunConfig().verify.seed)
    search = {p for batch in range(0, 400) for p in staged.for_batch(batch, math.inf).perturbations()}
    assert not search & set(holdout) and not search & set(verify) and not set(holdout) & set(verify)
    # Without fresh draws every batch shares the run's draws (common random numbers across the run).
    shared = replace(staged, fresh_draws=False)
    assert shared.for_batch(0, math.inf).perturbations() == shared.for_batch(8, math.inf).perturbations()


def test_stages_are_checked():
    with pytest.raises(ValueError, match="stages"):
        RobustGaitProblem(stages=(2, 4))
    from gaitopt.errors import InputError
    with pytest.raises(InputError, match="robust.stages"):
        load_config(None, {"robust.stages": [1, 4, 4]})


def test_a_finished_run_reports_again_without_walking(tmp_path):
    """Run the same command twice: the second finds the run finished, its verify.json belonging to the
    same result, and prints the results without a walk (no new row, verify.json untouched)."""
    import json

    from gaitopt.cli.main import main

    cfg = tmp_path / "cheap.toml"
    cfg.write_text('objective = "paper"\n[simulation]\nintegrator = "implicitfast"\ntimestep_s = 0.002\n'
                   '[search]\nintegrator = "implicitfast"\ntimestep_s = 0.002\n[verify]\ndraws = 1\n')
    out = tmp_path / "run"
    args = ["optimize", "--method", "random", "--budget", "4", "--workers", "serial", "--config", str(cfg),
            "--out", str(out), "--no-report", "--json"]
    assert main(args) == 0
    verify = out / "verify.json"
    first, stamp = json.loads(verify.read_text()), verify.stat().st_mtime_ns
    assert first["x"] == json.loads((out / "best.json").read_text())["x"]
    with RunDatabase.in_directory(out, readonly=True) as db:
        rows = [(r.seq, r.objective) for r in db.rows()]
    assert main(args) == 0
    assert verify.stat().st_mtime_ns == stamp
    with RunDatabase.in_directory(out, readonly=True) as db:
        assert [(r.seq, r.objective) for r in db.rows()] == rows
