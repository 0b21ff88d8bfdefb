"""Whole batches of walks in this process: one `mujoco.batch.Batch` stepped on N threads.

`--workers threads:N` gives a `ThreadedRolloutExecutor`. The evaluator hands it every batch a
method asks for (a DE generation, a CMA-ES population, a surrogate round) through
`evaluate_batch`; the batch is cut into chunks of at most `chunk` designs (each walk records
a few MB of state and sensor data at the physics rate), and each chunk goes to the problem's
own `evaluate_batch(xs, nthread)`: for a gait problem, one `mujoco.batch.Batch` whose physics
runs in C on N threads without the GIL. Any other problem evaluates one design at a time.

The outcome of each design is exactly what `evaluate_task` gives for it (MuJoCo is
deterministic and every walk starts from the same state), except `wall_s`, which here is
the design's share of its chunk's wall time, s.
"""

from __future__ import annotations

import threading
from concurrent.futures import Executor, Future, ThreadPoolExecutor

import numpy as np

#: Designs per batched call by default (bounds the memory of one call to about 100 MB).
DEFAULT_CHUNK = 16


class ThreadedRolloutExecutor(Executor):
    """Executor that simulates whole batches of a problem on `nthread` threads."""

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

    def evaluate_batch(self, problem, xs) -> list[dict]:
        """Outcomes of every design in xs (problem units, deg), in order, as `evaluate_task` gives them."""
        if self._closed:
            raise RuntimeError("cannot evaluate on a ThreadedRolloutExecutor after shutdown")
        xs = [np.asarray(x, dtype=float) for x in xs]
        out: list[dict] = []
        with self._lock:
            for start in range(0, len(xs), self.chunk):
                out.extend(problem.evaluate_batch(xs[start : start + self.chunk], nthread=self.nthread))
        return out

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        """Stop accepting work; with `wait`, let a running task finish first."""
        self._closed = True
        self._single.shutdown(wait=wait, cancel_futures=cancel_futures)


__all__ = ["DEFAULT_CHUNK", "ThreadedRolloutExecutor"]
