"""Threaded rollout batches (`--workers threads:N`): same outcomes as the serial walk, through the evaluator."""

import math

import numpy as np
import pytest
from scipy.stats import qmc

import gaitopt
from gaitopt.errors import InputError
from gaitopt.executors import SerialExecutor, make_executor
from gaitopt.executors.batch import ThreadedRolloutExecutor
from gaitopt.optimizers.baselines import RandomOptions
from gaitopt.problem.defaults import DEFAULT_GAIT
from gaitopt.problem.problem import FunctionProblem, GaitProblem, evaluate_task
from gaitopt.storage import RunDatabase

PROBLEM = GaitProblem()
#: The first block `random` proposes for seed 0 with batch_size 8 (mostly falls), plus the default gait.
BLOCK = 8


def first_random_block(problem, seed=0, size=BLOCK):
    """The designs `run_random` proposes first (problem units, deg)."""
    b = problem.bounds
    U = qmc.LatinHypercube(d=problem.dim, seed=np.random.default_rng([seed, 0])).random(size)
    return list(b[:, 0] + U * (b[:, 1] - b[:, 0]))


@pytest.fixture(scope="module")
def designs():
    """The default gait (feasible) and the first random block (mostly falls), deg."""
    return [np.asarray(DEFAULT_GAIT, dtype=float), *first_random_block(PROBLEM)]


@pytest.fixture(scope="module")
def serial_outcomes(designs):
    """evaluate_task, one design at a time in this process: the reference."""
    return [evaluate_task(PROBLEM, x) for x in designs]


def same_outcome(a: dict, b: dict) -> list[str]:
    """Keys whose values differ between two outcomes (wall_s aside; NaN equals NaN)."""
    diff = sorted(set(a) ^ set(b))
    for k in set(a) & set(b):
        if k == "wall_s":
            continue
        va, vb = a[k], b[k]
        if isinstance(va, float) and isinstance(vb, float) and math.isnan(va) and math.isnan(vb):
            continue
        if va != vb:
            diff.append(k)
    return diff


def test_threaded_batch_gives_the_serial_metrics(designs, serial_outcomes):
    # chunk=4 splits the 9 designs over three rollout calls (4, 4, 1), each on 2 threads.
    ex = ThreadedRolloutExecutor(2, chunk=4)
    try:
        threaded = ex.evaluate_batch(PROBLEM, designs)
    finally:
        ex.shutdown()
    assert len(threaded) == len(designs)
    assert {o["status"] for o in threaded} == {"ok"}
    # The set holds walks that stand (the default gait is feasible) and walks that fall.
    assert serial_outcomes[0]["feasible"] and not all(o["feasible"] for o in serial_outcomes)
    for i, (t, s) in enumerate(zip(threaded, serial_outcomes)):
        assert same_outcome(t, s) == [], f"design {i}: {same_outcome(t, s)} differ"
        assert t["wall_s"] > 0


def test_threads_executor_through_minimize(tmp_path, monkeypatch):
    ex = make_executor("threads:2")
    assert isinstance(ex, ThreadedRolloutExecutor) and ex.nthread == 2

    def no_single_tasks(*args, **kwargs):
        """Fails the test if the evaluator sends single tasks."""
        raise AssertionError("the evaluator should hand whole batches to evaluate_batch")

    monkeypatch.setattr(ex, "submit", no_single_tasks)
    store = RunDatabase.in_directory(tmp_path)
    try:
        r = gaitopt.minimize(PROBLEM, method="random", budget=BLOCK, seed=0, executor=ex, store=store,
                             options=RandomOptions(batch_size=BLOCK))
        rows = store.rows()
    finally:
        ex.shutdown()
        store.close()
    assert r.n_walks == BLOCK == len(rows) == len(r.history)
    assert [row.seq for row in rows] == list(range(BLOCK))
    assert {row.status for row in rows} == {"ok"}
    for row in rows:  # each stored outcome is what the design gives walked alone, in this process
        ref = evaluate_task(PROBLEM, row.x)
        assert row.objective == ref["objective"]
        assert row.metrics["forward_mm"] == ref["forward_mm"]


def test_a_design_that_raises_fails_alone(designs, serial_outcomes):
    bad = np.zeros(PROBLEM.dim - 1)  # 15 numbers: the gait needs 16
    ex = ThreadedRolloutExecutor(2)
    try:
        out = ex.evaluate_batch(PROBLEM, [designs[0], bad])
    finally:
        ex.shutdown()
    assert out[1]["status"] == "failed" and out[1]["objective"] == math.inf and out[1]["error"]
    assert out[0]["status"] == "ok"
    assert same_outcome(out[0], serial_outcomes[0]) == []


def sphere(x):
    """Minimum 0 at x = 1."""
    return float(np.sum((np.asarray(x) - 1.0) ** 2))


def test_other_problems_run_one_by_one_with_the_same_result():
    problem = FunctionProblem(sphere, [(-5.0, 5.0)] * 4)
    ex = ThreadedRolloutExecutor(2)
    try:
        threaded = gaitopt.minimize(problem, method="cmaes", budget=60, seed=3, executor=ex)
    finally:
        ex.shutdown()
    serial = gaitopt.minimize(problem, method="cmaes", budget=60, seed=3, executor=SerialExecutor())
    np.testing.assert_array_equal(threaded.history, serial.history)
    np.testing.assert_array_equal(threaded.x, serial.x)


def test_submit_runs_and_shutdown_stops_it():
    ex = ThreadedRolloutExecutor(1)
    assert ex.submit(sphere, np.ones(3)).result() == 0.0
    ex.shutdown()
    with pytest.raises(RuntimeError):
        ex.submit(sphere, np.ones(3))
    with pytest.raises(RuntimeError):
        ex.evaluate_batch(PROBLEM, [DEFAULT_GAIT])


@pytest.mark.parametrize("spec", ["threads:0", "threads:x", "threads:-1", "threads:100000"])
def test_bad_thread_counts_are_input_errors(spec):
    with pytest.raises(InputError, match="threads:N"):
        make_executor(spec)
