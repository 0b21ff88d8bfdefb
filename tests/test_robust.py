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
    s = robust_score(p, z, 16, 0.2, 0.8, skipped="nominal")
    assert s["chance_penalty"] == 0.0 and s["objective"] == -s["forward_q_mm"] and not s["feasible"]
    # "observed": they repeat the perturbed walks (0, 3, 0) four times: 3 + 8 = 11 feasible walks of
    # 16, and the 13 smallest penalties are 11 zeros and two 3s.
    s = robust_score(p, z, 16, 0.2, 0.8, skipped="observed")
    assert s["chance_penalty"] == pytest.approx(6.0 / 13.0) and not s["feasible"]
    assert s["objective"] == pytest.approx(-s["forward_q_mm"] + GAMMA * 6.0 / 13.0)
    assert s["forward_q_mm"] == robust_score(p, z, 16, 0.2, 0.8, skipped="nominal")["forward_q_mm"]  # over the walks run
    # With only the nominal walk run, or every walk, the two agree.
    for walks in (([2.0], [50.0]), ([0.0, 1.0, 0.0, 0.0, 0.0], [50.0, 40.0, 30.0, 20.0, 10.0])):
        assert robust_score(*walks, 5, 0.2, 0.8, skipped="observed") == robust_score(*walks, 5, 0.2, 0.8, skipped="nominal")
    with pytest.raises(ValueError, match="skipped"):
        robust_score(p, z, 16, 0.2, 0.8, skipped="optimistic")


def test_the_share_rule_fills_skipped_walks_in_the_share_the_walks_run_failed():
    # Stopped after 4 of 16 walks, all 3 perturbed walks failed: "nominal" calls it feasible-like
    # (13 of 16 count feasible, P_chance 0); "share" repeats all 4 walks, so 4 of 16 are feasible and
    # the 13 smallest penalties are 4 zeros and nine 2s.
    p, z = [0.0, 2.0, 2.0, 2.0], [90.0, 80.0, 70.0, 60.0]
    assert robust_score(p, z, 16, 0.2, 0.8, skipped="nominal")["chance_penalty"] == 0.0
    s = robust_score(p, z, 16, 0.2, 0.8, skipped="share")
    assert robust_score(p, z, 16, 0.2, 0.8) == s  # the default since 2026-12-25
    assert s["chance_penalty"] == pytest.approx(9 * 2.0 / 13) and not s["feasible"]
    # A failed nominal walk alone is a share of none: every walk counts as it, as under "nominal".
    assert robust_score([0.3], [90.0], 16, 0.2, 0.8, skipped="share") == robust_score([0.3], [90.0], 16, 0.2, 0.8,
                                                                                      skipped="nominal")
    # Every walk run: nothing to fill, the rules agree.
    walks = ([0.0, 1.0, 0.0, 0.0, 0.0], [50.0, 40.0, 30.0, 20.0, 10.0])
    assert robust_score(*walks, 5, 0.2, 0.8, skipped="share") == robust_score(*walks, 5, 0.2, 0.8, skipped="nominal")


def test_the_count_measure_adds_a_cost_per_failed_walk_and_keeps_the_penalty_in_full():
    from gaitopt.problem.problem import FAILED_WALK_COST, failed_walk_weight

    assert list(failed_walk_weight([0.0, 1e-6, 2.0, 400.0])) == pytest.approx(
        [0.0, FAILED_WALK_COST + 1e-6, FAILED_WALK_COST + 2.0, FAILED_WALK_COST + 400.0])
    # The count measure is the penalty measure plus the cost times the failed share of the m walks
    # looked at: unbounded in P, so among walks that all fail the larger P still scores worse.
    for walks in (([0.0, 3.0, 0.0, 4.0, 0.0], [1.0] * 5), ([400.0], [489.0]), ([1.0], [100.0])):
        by_p, counted = (robust_score(*walks, 5, 0.2, 0.8, measure=m) for m in ("penalty", "count"))
        failed = np.sort(np.resize(walks[0], 5) if len(walks[0]) == 1 else walks[0])[:4] > 0
        assert counted["chance_penalty"] == pytest.approx(by_p["chance_penalty"] + FAILED_WALK_COST * failed.mean())
    far, near = (robust_score([p], [z], 16, 0.2, 0.8, measure="count") for p, z in ((400.0, 489.0), (1.0, 100.0)))
    assert near["objective"] < far["objective"]
    # A nominal walk failed by a hair (P 0.01) against a nominal walk that held and 3 perturbed walks
    # of which one slid far (P 20): by P the first is better; counted, the second (12 of its 16
    # walks count feasible, against none of the first's).
    hair = ([0.01], [100.0])
    slid = ([0.0, 20.0, 0.0, 0.0], [100.0, 100.0, 100.0, 100.0])
    by_p = [robust_score(*c, 16, 0.2, 0.8, skipped="share")["objective"] for c in (hair, slid)]
    counted = [robust_score(*c, 16, 0.2, 0.8, skipped="share", measure="count") for c in (hair, slid)]
    assert by_p[0] < by_p[1] and counted[1]["objective"] < counted[0]["objective"]
    assert counted[0]["chance_penalty"] == pytest.approx(0.01 + FAILED_WALK_COST)
    assert counted[1]["chance_penalty"] == pytest.approx((20.0 + FAILED_WALK_COST) / 13)
    # Feasibility does not depend on the measure, and a feasible score is the same under both.
    for walks in (([0.0, 0.0, 0.0, 7.0, 0.0], [50.0, 40.0, 30.0, 20.0, 10.0]), ([0.0, 3.0, 0.0, 4.0, 0.0], [1.0] * 5)):
        a, b = robust_score(*walks, 5, 0.2, 0.8), robust_score(*walks, 5, 0.2, 0.8, measure="count")
        assert a["feasible"] == b["feasible"] and (a == b) == a["feasible"]
    with pytest.raises(ValueError, match="measure"):
        robust_score(*hair, 16, 0.2, 0.8, measure="worst")


def test_skipped_walks_reaches_the_problem_and_stays_out_of_old_runs_identity():
    from dataclasses import replace

    from gaitopt.config import RunConfig, load_config
    from gaitopt.errors import InputError

    # The default ("share") is in a run's identity; "nominal", the rule stored runs were made under, is not.
    default = RunConfig()
    assert default.problem("search").skipped_walks == "share"
    assert default.identity()["robust"]["skipped_walks"] == "share"
    assert default.problem("search").key()["skipped_walks"] == "share"
    old = load_config(None, {"robust.skipped_walks": "nominal"})
    assert "skipped_walks" not in old.identity()["robust"]
    assert "skipped_walks" not in old.problem("search").key()
    observed = load_config(None, {"robust.skipped_walks": "observed"})
    assert observed.problem("search").skipped_walks == "observed"
    assert observed.identity()["robust"]["skipped_walks"] == "observed"
    assert observed.problem("verify").key()["skipped_walks"] == "observed"
    with pytest.raises(InputError, match="robust.skipped_walks"):
        load_config(None, {"robust.skipped_walks": "optimistic"})
    with pytest.raises(ValueError, match="skipped_walks"):
        replace(default.problem("search"), skipped_walks="optimistic")
    assert "chance_measure" not in default.identity()["robust"]
    assert "chance_measure" not in default.problem("search").key()
    counted = load_config(None, {"robust.chance_measure": "count", "robust.skipped_walks": "share"})
    assert counted.problem("search").chance_measure == "count"
    assert counted.problem("verify").key()["chance_measure"] == "count"
    assert counted.identity()["robust"]["chance_measure"] == "count"
    with pytest.raises(InputError, match="robust.chance_measure"):
        load_config(None, {"robust.chance_measure": "worst"})
    with pytest.raises(ValueError, match="chance_measure"):
        replace(default.problem("search"), chance_measure="worst")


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
