"""The end of a walk budget under racing: the last candidates are admitted in one batch at the cost of
their first stage, the run ends at exactly its budget, sao's rounds keep their size (no refit for a
few points), and a run killed there resumes to the same rows without a walk lost or repeated."""

from dataclasses import dataclass, field

import numpy as np
import pytest

import gaitopt
from gaitopt.executors import SerialExecutor
from gaitopt.executors.batch import ThreadedRolloutExecutor
from gaitopt.optimizers import SaoOptions
from gaitopt.optimizers.initial import initial_size
from gaitopt.optimizers.surrogate import MLPEnsemble, SurrogateOptions
from gaitopt.problem.problem import RobustGaitProblem
from gaitopt.simulation import SimSettings
from gaitopt.storage import RunDatabase

STAGES = (1, 4, 16)
K = STAGES[-1]
TINY_SAO = SaoOptions(batch_size=8, de_maxiter=10, min_initial=16,
                      surrogate=SurrogateOptions(n_models=2, first_epochs=50, refit_epochs=10))


class _BowlWalker:
    """Stands in for the simulator: a walk of design x (deg) under perturbation p (a float, None
    nominal) goes further and holds better the nearer x lies to 0.6 of each range."""

    def __init__(self, lower, upper, calls):
        self.lower, self.upper, self.calls = np.asarray(lower), np.asarray(upper), calls

    def walk_batch(self, xs, nthread=1, perturbations=None):
        perturbations = perturbations or [None] * len(xs)
        self.calls.append(len(xs))
        if self.calls[0] is not None and len(self.calls) - 1 > self.calls[0]:
            raise KeyboardInterrupt  # a kill: nothing of this call is recorded
        walks = []
        for x, p in zip(xs, perturbations):
            d = float(np.mean(((np.asarray(x) - self.lower) / (self.upper - self.lower) - 0.6) ** 2))
            p = 0.0 if p is None else p
            forward = 150.0 - 600.0 * d + 15.0 * p
            penalty = max(0.0, 40.0 * (d - 0.07) + 0.6 * p)
            walks.append({"forward_mm": forward, "penalty": penalty, "feasible": penalty == 0.0,
                          "objective": -forward + 1e3 * penalty, "slip_mm": 0.0, "steps": 4})
        return walks


@dataclass(frozen=True)
class RacingBowl(RobustGaitProblem):
    """RobustGaitProblem's own racing (evaluate_batch, its stages, scores and incumbent) on a walk
    that costs no physics. `calls` (shared by every batch's copy) records the designs of each walk
    call; its first item, if not None, is the number of calls after which the walker is killed."""

    calls: list = field(default_factory=lambda: [None], compare=False)

    def simulator(self):
        return _BowlWalker(self.lower, self.upper, self.calls)

    def score_walks(self, trajectories):
        return list(trajectories)

    def _draws(self, n, seed):
        return [float(v) for v in np.random.default_rng(seed).normal(size=n)]


def bowl(kill_after=None):
    return RacingBowl(foot="flat", stages=STAGES, calls=[kill_after])


def walks_run(problem) -> int:
    """Walks the problem's walker ran (every design of every call)."""
    return sum(problem.calls[1:])


def run(problem, method, budget, store=None, executor=None, options=None, seed=3):
    return gaitopt.minimize(problem, method=method, budget=budget, seed=seed, store=store, executor=executor,
                            options=options)


def batches(rows) -> dict:
    """batch number -> its rows, in seq order."""
    out: dict = {}
    for r in sorted(rows, key=lambda r: r.seq):
        out.setdefault(r.batch, []).append(r)
    return out


def rows_of(directory):
    with RunDatabase.in_directory(directory, readonly=True) as db:
        return db.rows()


def signature(rows) -> list:
    """What a run did: each row's seq, design, batch, walks and score."""
    return [(r.seq, tuple(r.x), r.batch, r.metrics["n_walks"], r.objective, r.feasible) for r in rows]


@pytest.mark.parametrize("method", ["random", "de", "cmaes"])
def test_a_racing_run_spends_its_budget_to_the_walk_its_last_batch_all_at_once(method, tmp_path):
    budget = 301
    problem = bowl()
    with RunDatabase.in_directory(tmp_path) as store:
        result = run(problem, method, budget, store=store)
        rows = store.rows()
    assert result.n_walks == budget == sum(r.metrics["n_walks"] for r in rows) == walks_run(problem)
    groups = batches(rows)
    last = groups[max(groups)]
    # A batch runs its candidates' first stage only exactly when the walks before it paid for no
    # full candidate; each such candidate walks once and cannot be feasible (that needs all K walks).
    for b, group in groups.items():
        left = budget - sum(r.metrics["n_walks"] for r in rows if r.batch < b)
        cut = left < K
        assert all(bool(r.metrics.get("first_stage_only")) == cut for r in group), (b, left)
        assert not cut or all(r.metrics["n_walks"] == 1 and not r.feasible for r in group)
    # The last batch holds more than one candidate, all of them walked once.
    assert len(last) > 1 and all(r.metrics["first_stage_only"] for r in last)
    # Some candidate raced to its last stage, so the cut is not vacuous.
    assert any(r.metrics["n_walks"] == K for r in rows)


def test_sao_keeps_full_rounds_to_the_end_of_a_racing_budget(monkeypatch):
    """sao's rounds used to shrink to the candidates the walks left paid for at full cost (here 6,
    then 1 at a time: 8 of the run's 10 fits were for fewer than 8 new points). Now every round but
    the last is `batch_size` candidates, so every refit is for a whole round (3 fits), and the last
    round spends the budget to the walk. Counted on the real fit (wrapped, not replaced)."""
    sizes = []
    real_fit = MLPEnsemble.fit

    def counted(self, X, Y):
        sizes.append(len(X))
        return real_fit(self, X, Y)

    monkeypatch.setattr(MLPEnsemble, "fit", counted)
    budget = 16 * 20 + 5
    problem = bowl()
    result = run(problem, "sao", budget, options=TINY_SAO)
    assert sizes[0] == initial_size(budget // K, TINY_SAO.initial_fraction, TINY_SAO.min_initial)
    assert np.all(np.diff(sizes) == TINY_SAO.batch_size), sizes  # no refit for a shrunk round
    assert 1 < result.n_evaluations - sizes[-1] <= max(TINY_SAO.batch_size, K - 1)  # the last round, all at once
    assert result.n_walks == budget == walks_run(problem)


def test_same_seed_same_racing_run_whatever_the_batching():
    """A run is a function of its seed and config: twice serially, and with threaded batches of 3
    (the problem's evaluate_batch on chunks), the same rows, batches and walks."""
    budget = 16 * 6 + 7
    reference = run(bowl(), "sao", budget, options=TINY_SAO)
    for executor in (SerialExecutor(), ThreadedRolloutExecutor(1, chunk=3)):
        try:
            again = run(bowl(), "sao", budget, options=TINY_SAO, executor=executor)
        finally:
            executor.shutdown()
        assert again.n_walks == budget == reference.n_walks
        assert np.array_equal(again.x, reference.x) and np.array_equal(again.history, reference.history)
    other = run(bowl(), "sao", budget, options=TINY_SAO, seed=4)
    assert other.n_walks == budget and not np.array_equal(other.x, reference.x)


@pytest.mark.parametrize("method,back", [("random", 1), ("random", 3), ("random", 6), ("random", 9), ("sao", 1),
                                         ("sao", 4)])
def test_a_run_killed_at_the_end_of_its_budget_resumes_to_the_same_rows(method, back, tmp_path):
    """Killed `back` walk calls before its end (inside the last batch, or a batch the budget cut
    short), the resumed run walks only the rows left running, under their own batches, and ends
    with the rows of the uninterrupted run, at exactly its budget."""
    budget = 16 * 8 + 9
    options = TINY_SAO if method == "sao" else None
    whole_problem = bowl()
    (tmp_path / "whole").mkdir()
    (tmp_path / "cut").mkdir()
    with RunDatabase.in_directory(tmp_path / "whole") as store:
        run(whole_problem, method, budget, store=store, options=options)
    whole = rows_of(tmp_path / "whole")
    n_calls = len(whole_problem.calls) - 1
    with RunDatabase.in_directory(tmp_path / "cut") as store:
        with pytest.raises(KeyboardInterrupt):
            run(bowl(kill_after=n_calls - back), method, budget, store=store, options=options)
        cut = store.rows()
    finished = {r.seq: r for r in cut if r.status != "running"}
    running = [r for r in cut if r.status == "running"]
    assert running and len(finished) < len(whole)
    resumed_problem = bowl()
    with RunDatabase.in_directory(tmp_path / "cut") as store:
        result = run(resumed_problem, method, budget, store=store, options=options)
        after = store.rows()
    assert signature(after) == signature(whole)
    assert all(signature([r]) == signature([finished[r.seq]]) and r.finished_at == finished[r.seq].finished_at
               for r in after if r.seq in finished)  # not walked again
    # Walked once more: exactly the rows left running and the rows never admitted before the kill.
    assert walks_run(resumed_problem) == sum(r.metrics["n_walks"] for r in after if r.seq not in finished)
    assert result.n_walks == budget


def test_a_real_robust_run_ends_at_its_budget_with_its_last_batch_at_once(tmp_path):
    """The robust gait problem itself (MuJoCo, fast physics, stages 1 and 4): 12 walks, all spent."""
    problem = RobustGaitProblem(foot="flat", stages=(1, 4), settings=SimSettings(integrator="implicitfast",
                                                                                  timestep_s=0.002))
    with RunDatabase.in_directory(tmp_path) as store:
        result = gaitopt.minimize(problem, method="random", budget=12, seed=0, store=store)
        rows = store.rows()
    assert result.n_walks == 12 == sum(r.metrics["n_walks"] for r in rows)
    assert all(len(r.metrics["walk_forward_mm"]) == r.metrics["n_walks"] for r in rows)
    last = batches(rows)[max(r.batch for r in rows)]
    assert len(last) > 1 and all(r.metrics["n_walks"] == 1 and r.metrics["first_stage_only"] for r in last)


def test_a_problem_that_does_not_race_in_stages_keeps_the_full_cost_rule():
    """Without stages the evaluator cannot stop a candidate early: it admits none it cannot pay for
    in full, and leaves the rest of the budget (fewer than K walks) unspent."""
    from gaitopt.optimizers import Evaluator
    from gaitopt.problem import FunctionProblem

    class TwoWalks(FunctionProblem):
        walks_per_evaluation = 2

        def evaluate(self, x):
            return {"objective": float(np.sum(x ** 2)), "feasible": True, "n_walks": 2}

    ev = Evaluator(TwoWalks(lambda x: 0.0, [(-1.0, 1.0)] * 3), budget=5, executor=SerialExecutor())
    assert ev.first_stage_walks is None
    with pytest.raises(gaitopt.optimizers.BudgetExhausted):
        ev.evaluate(np.linspace(-1.0, 1.0, 12).reshape(4, 3))
    assert ev.n_walks == 4 and ev.n_evaluations == 2 and ev.admissible == 0

