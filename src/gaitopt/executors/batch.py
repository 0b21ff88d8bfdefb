"""Whole batches of walks in this process: one `mujoco.rollout` call spread over N threads.

`--workers threads:N` gives a `ThreadedRolloutExecutor`. The evaluator hands it every batch a
method asks for (a DE generation, a CMA-ES population, a surrogate round) through
`evaluate_batch`; the batch is cut into chunks of at most `chunk` designs (each walk records
about 6.5 MB of state and sensor data), and each chunk is one `WalkSimulator.walk_batch` call,
whose physics runs in C on N threads without the GIL. Building the controls before and the
metrics after each chunk stay in this process's Python thread.

The outcome of each design is exactly what `evaluate_task` gives for it (MuJoCo is
deterministic and every rollout starts from the same state), except `wall_s`, which here is
the design's share of its chunk's wall time, s.

Only the plain gait problem is batched. Any other problem (a plain function, a problem that
overrides `evaluate`) is evaluated one design at a time through `evaluate_task`, and so is
every design of a chunk whose rollout raised, so one bad design is recorded as failed and the
rest of the batch still counts.
"""

from __future__ import annotations

import threading
import time
from concurrent.futures import Executor, Future, ThreadPoolExecutor

import numpy as np

from ..problem.problem import GaitProblem, Problem, evaluate_task, simulator_for

#: Designs per rollout call by default (bounds the memory of one call to about 100 MB).
DEFAULT_CHUNK = 16


def batchable(problem: Problem) -> bool:
    """Whether `problem` is the plain gait problem, whose walks can share one rollout call."""
    return isinstance(problem, GaitProblem) and type(problem).evaluate is GaitProblem.evaluate


def outcome_from_walk(problem: GaitProblem, result, wall_s: float) -> dict:
    """The outcome dict of one walk, as `evaluate_task(problem, x)` would return it; wall_s in s."""
    out = problem.score_walk(result)
    out["status"] = "ok"
    out["wall_s"] = wall_s
    return out


class ThreadedRolloutExecutor(Executor):
    """Executor that simulates whole gait batches with `mujoco.rollout` on `nthread` threads."""

    def __init__(self, nthread: int, chunk: int = DEFAULT_CHUNK):
        if int(nthread) < 1:
            raise ValueError(f"nthread: {nthread} must be at least 1")
        if int(chunk) < 1:
            raise ValueError(f"chunk: {chunk} must be at least 1")
        self.nthread = int(nthread)
        self.chunk = max(int(chunk), self.nthread)
        # Single tasks go to one background thread: the per-process simulator is not thread-safe.
        self._single = ThreadPoolExecutor(max_workers=1, thread_name_prefix="gaitopt-single")
        self._lock = threading.Lock()
        self._closed = False

    def __repr__(self) -> str:
        return f"ThreadedRolloutExecutor(nthread={self.nthread}, chunk={self.chunk})"

    def submit(self, fn, /, *args, **kwargs) -> Future:
        """Run one task on the executor's background thread (not batched)."""
        if self._closed:
            raise RuntimeError("cannot submit to a ThreadedRolloutExecutor after shutdown")
        return self._single.submit(self._locked, fn, *args, **kwargs)

    def _locked(self, fn, *args, **kwargs):
        with self._lock:
            return fn(*args, **kwargs)

    def evaluate_batch(self, problem: Problem, xs) -> list[dict]:
        """Outcomes of every design in xs (problem units, deg), in order, as `evaluate_task` gives them."""
        if self._closed:
            raise RuntimeError("cannot evaluate on a ThreadedRolloutExecutor after shutdown")
        xs = [np.asarray(x, dtype=float) for x in xs]
        with self._lock:
            if not batchable(problem):
                return [evaluate_task(problem, x) for x in xs]
            out: list[dict] = []
            for start in range(0, len(xs), self.chunk):
                out.extend(self._chunk(problem, xs[start : start + self.chunk]))
            return out

    def _chunk(self, problem: GaitProblem, xs: list[np.ndarray]) -> list[dict]:
        start = time.perf_counter()
        try:
            results = simulator_for(problem.foot, problem.settings).walk_batch(xs, nthread=self.nthread)
        except Exception:  # noqa: BLE001 - find the design at fault: each alone, failures recorded
            return [evaluate_task(problem, x) for x in xs]
        outcomes = [outcome_from_walk(problem, r, 0.0) for r in results]
        share = (time.perf_counter() - start) / len(xs)
        for o in outcomes:
            o["wall_s"] = share
        return outcomes

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        """Stop accepting work; with `wait`, let a running task finish first."""
        self._closed = True
        self._single.shutdown(wait=wait, cancel_futures=cancel_futures)


__all__ = ["DEFAULT_CHUNK", "ThreadedRolloutExecutor", "batchable", "outcome_from_walk"]
