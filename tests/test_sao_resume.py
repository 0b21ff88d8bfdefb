"""sao's saved state: a resume starts from the last round saved, and decides as a replay would."""

import numpy as np
import pytest

from gaitopt.executors import SerialExecutor
from gaitopt.optimizers.evaluator import Evaluator
from gaitopt.optimizers.sao import STATE_NAME, SaoOptions, run_sao
from gaitopt.optimizers.surrogate import SurrogateOptions
from gaitopt.problem.problem import FunctionProblem
from gaitopt.storage import RunDatabase

#: Small and quick: 12 initial designs (initial_fraction 0: the designs do not depend on the budget),
#: then rounds of 4.
OPTIONS = SaoOptions(batch_size=4, min_initial=12, initial_fraction=0.0, de_maxiter=10,
                     surrogate=SurrogateOptions(n_models=2, first_epochs=60, refit_epochs=15))
BUDGET = 60
ROUNDS = (BUDGET - 12) // 4


def rosenbrock(x):
    return float(np.sum(100.0 * (x[1:] - x[:-1] ** 2) ** 2 + (1.0 - x[:-1]) ** 2))


PROBLEM = FunctionProblem(rosenbrock, [(-2.0, 2.0)] * 3)


class Crash(Exception):
    """Stands for the process dying once `after` evaluations are stored."""


def run(db_path, budget, crash_after=None):
    """run_sao on PROBLEM into the database at db_path; its timings."""
    def crash(progress):
        if crash_after is not None and progress.n_evaluations >= crash_after:
            raise Crash
    timings = {}
    with RunDatabase(db_path) as store:
        evaluator = Evaluator(PROBLEM, budget, SerialExecutor(), store, crash)
        try:
            run_sao(evaluator, seed=5, options=OPTIONS, timings=timings)
        except Crash:
            pass
    return timings


def designs(db_path):
    with RunDatabase(db_path, readonly=True) as store:
        return [(tuple(r.x), r.objective, r.status) for r in store.rows()]


@pytest.fixture(scope="module")
def whole(tmp_path_factory):
    path = tmp_path_factory.mktemp("whole") / "run.db"
    timings = run(path, BUDGET)
    assert timings["resumed_from_round"] == 0 and len(timings["fit_s"]) == ROUNDS
    return designs(path)


@pytest.mark.parametrize("case", ["state", "other budget", "unreadable state"])
def test_a_crashed_run_resumes_from_its_saved_round_to_the_uninterrupted_designs(tmp_path, whole, case):
    """Killed inside round 4 (after 12 + 4 x 4 + 4 stored rows), the run's state of round 4 is in its
    database. Resumed under the same budget, it starts there: it fits the ensemble only for the rounds
    left, and ends with the uninterrupted run's designs, in order, with the same objectives. A state
    saved under another budget, or one that cannot be read, is passed over: the rounds are replayed
    from the stored rows, to the same designs."""
    path = tmp_path / "run.db"
    crash_budget = BUDGET if case != "other budget" else 10 * BUDGET
    run(path, crash_budget, crash_after=12 + 5 * 4)
    stored = designs(path)
    assert len(stored) == 12 + 5 * 4 and stored == whole[:len(stored)]
    if case == "unreadable state":
        with RunDatabase(path) as store:
            store.save_state(STATE_NAME, b"not a pickle")
    timings = run(path, BUDGET)
    if case == "state":
        assert timings["resumed_from_round"] == 4 and len(timings["fit_s"]) == ROUNDS - 4
    else:
        assert timings["resumed_from_round"] == 0 and len(timings["fit_s"]) == ROUNDS
    assert designs(path) == whole


def test_a_finished_run_resumed_walks_nothing_and_fits_nothing(tmp_path, whole):
    path = tmp_path / "run.db"
    run(path, BUDGET)
    timings = run(path, BUDGET)
    assert timings["resumed_from_round"] == ROUNDS and timings["fit_s"] == []
    assert designs(path) == whole
