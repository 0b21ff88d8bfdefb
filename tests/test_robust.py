"""The robust objective: chance constraint and quantile, racing, common random numbers, batching."""

import numpy as np
import pytest

import gaitopt
from gaitopt.gait import crouch_design
from gaitopt.problem.defaults import DEFAULT_GAIT
from gaitopt.problem.problem import GAMMA, RobustGaitProblem, robust_score
from gaitopt.simulation import walk_metrics
from gaitopt.storage import RunDatabase


def test_chance_constraint_and_quantile_on_known_cases():
    # 5 walks, chance 0.8: the 4 smallest penalties must be 0. Two infeasible walks: P = mean(0, 0, 0, 2) = 0.5.
    s = robust_score([0.0, 0.0, 2.0, 0.0, 3.0], [100.0, 90.0, 80.0, 70.0, 60.0], 5, 0.2, 0.8)
    assert s["chance_penalty"] == pytest.approx(0.5) and not s["feasible"]
    assert s["forward_q_mm"] == 60.0  # 20th percentile of 5 values (inverted CDF): the smallest
    assert s["objective"] == pytest.approx(-60.0 + GAMMA * 0.5)
    assert s["walks_feasible_share"] == pytest.approx(0.6)
    # One infeasible walk of five is allowed.
    s = robust_score([0.0, 0.0, 0.0, 7.0, 0.0], [50.0, 40.0, 30.0, 20.0, 10.0], 5, 0.4, 0.8)
    assert s["feasible"] and s["chance_penalty"] == 0.0 and s["forward_q_mm"] == 20.0
    assert s["objective"] == -20.0
    # Racing: only the nominal walk was run; the skipped walks count as bad as it, so P is its P.
    s = robust_score([4.0], [120.0], 5, 0.2, 0.8)
    assert s["n_walks"] == 1 and s["chance_penalty"] == 4.0 and s["walks_feasible_share"] == 0.0


@pytest.fixture(scope="module")
def problem():
    return RobustGaitProblem(foot="flat", stages=(1, 3))


def test_common_random_numbers_are_the_same_for_every_candidate(problem):
    again = RobustGaitProblem(foot="flat", stages=(1, 3))
    assert problem.perturbations() == again.perturbations()
    other = RobustGaitProblem(foot="flat", stages=(1, 3), perturbation_seed=7)
    assert problem.perturbations() != other.perturbations()


def test_batched_walks_equal_separate_walks(problem):
    """A candidate's K walks in one batch give the metrics of K walks made one by one."""
    out = problem.evaluate_batch([DEFAULT_GAIT])[0]
    assert out["nominal_feasible"] and out["n_walks"] == 3
    sim = problem.simulator()
    alone = [walk_metrics(sim.walk(DEFAULT_GAIT))] + [walk_metrics(sim.walk(DEFAULT_GAIT, p))
                                                       for p in problem.perturbations()]
    assert out["walk_forward_mm"] == [m["forward_mm"] for m in alone]


def test_racing_counts_every_walk_it_ran_and_no_more(tmp_path, problem):
    falls = crouch_design()
    falls[[1, 5, 9, 13]] = [12.0, 40.0, 50.0, 40.0]
    raced = problem.evaluate_batch([falls, DEFAULT_GAIT])
    assert raced[0]["n_walks"] == 1 and not raced[0]["nominal_feasible"]  # stopped after its nominal walk
    assert raced[1]["n_walks"] == 3
    store = RunDatabase.in_directory(tmp_path)
    try:
        r = gaitopt.minimize(problem, method="random", budget=12, seed=0, store=store)
        rows = store.rows()
    finally:
        store.close()
    walks = [row.metrics["n_walks"] for row in rows]
    assert all(w == len(row.metrics["walk_forward_mm"]) for w, row in zip(walks, rows))
    assert r.n_walks == sum(walks) <= 12
    # Racing spent less than K per candidate on the ones that fell, so more than 12 / 3 candidates fit.
    assert len(rows) > 4 or all(w == 3 for w in walks)


def test_resume_gives_the_same_perturbed_walks(tmp_path, problem):
    store = RunDatabase.in_directory(tmp_path)
    try:
        gaitopt.minimize(problem, method="random", budget=9, seed=1, store=store)
        first = {tuple(row.x): (row.batch, row.metrics["walk_forward_mm"]) for row in store.rows()}
    finally:
        store.close()
    fresh = RobustGaitProblem(foot="flat", stages=(1, 3))
    for x, (batch, stored) in first.items():
        # The same batch gives the same draws; without an incumbent every stage runs, so the stored
        # walks (raced against the run's incumbent) are the first walks of the fresh evaluation.
        again = fresh.for_batch(batch, float("inf")).evaluate(np.array(x))["walk_forward_mm"]
        assert again[: len(stored)] == stored
