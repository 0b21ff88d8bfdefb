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


def test_a_stopped_candidates_skipped_walks_count_as_its_nominal_or_as_its_perturbed_walks():
    # Stopped after 4 of 16 walks, one of its 3 perturbed walks failed (P = 3). "nominal": the 12
    # skipped walks count as the feasible nominal one, so 15 of 16 are feasible and P_chance is 0.
    p, z = [0.0, 0.0, 3.0, 0.0], [90.0, 80.0, 70.0, 60.0]
    s = robust_score(p, z, 16, 0.2, 0.8)
    assert s["chance_penalty"] == 0.0 and s["objective"] == -s["forward_q_mm"] and not s["feasible"]
    # "observed": they repeat the perturbed walks (0, 3, 0) four times: 3 + 8 = 11 feasible walks of
    # 16, and the 13 smallest penalties are 11 zeros and two 3s.
    s = robust_score(p, z, 16, 0.2, 0.8, skipped="observed")
    assert s["chance_penalty"] == pytest.approx(6.0 / 13.0) and not s["feasible"]
    assert s["objective"] == pytest.approx(-s["forward_q_mm"] + GAMMA * 6.0 / 13.0)
    assert s["forward_q_mm"] == robust_score(p, z, 16, 0.2, 0.8)["forward_q_mm"]  # over the walks run
    # With only the nominal walk run, or every walk, the two agree.
    for walks in (([2.0], [50.0]), ([0.0, 1.0, 0.0, 0.0, 0.0], [50.0, 40.0, 30.0, 20.0, 10.0])):
        assert robust_score(*walks, 5, 0.2, 0.8, skipped="observed") == robust_score(*walks, 5, 0.2, 0.8)
    with pytest.raises(ValueError, match="skipped"):
        robust_score(p, z, 16, 0.2, 0.8, skipped="optimistic")


def test_skipped_walks_reaches_the_problem_and_stays_out_of_old_runs_identity():
    from dataclasses import replace

    from gaitopt.config import RunConfig, load_config
    from gaitopt.errors import InputError

    default = RunConfig()
    assert "skipped_walks" not in default.identity()["robust"]
    assert "skipped_walks" not in default.problem("search").key()
    observed = load_config(None, {"robust.skipped_walks": "observed"})
    assert observed.problem("search").skipped_walks == "observed"
    assert observed.identity()["robust"]["skipped_walks"] == "observed"
    assert observed.problem("verify").key()["skipped_walks"] == "observed"
    with pytest.raises(InputError, match="robust.skipped_walks"):
        load_config(None, {"robust.skipped_walks": "optimistic"})
    with pytest.raises(ValueError, match="skipped_walks"):
        replace(default.problem("search"), skipped_walks="optimistic")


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
