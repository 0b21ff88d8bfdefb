"""Where simulations run: any `concurrent.futures.Executor`.

`make_executor` turns a user's spec into one:
- `serial` or `1`: in this process, one at a time;
- an integer N: a `ProcessPoolExecutor` of N processes, kept for the whole run;
- `threads:N`: whole batches through `mujoco.batch.Batch` on N threads in this process (see
  `gaitopt.executors.batch`);
- `local:N` or `tcp://HOST:PORT`: a Dask cluster (see `gaitopt.executors.dask`).
"""

from __future__ import annotations

import multiprocessing
from concurrent.futures import Executor, Future, ProcessPoolExecutor

from ..errors import InputError
from .cores import available_cores, max_sensible_workers


class SerialExecutor(Executor):
    """Runs each task at submit time in this process (deterministic, for tests and debugging)."""

    def submit(self, fn, /, *args, **kwargs) -> Future:
        future: Future = Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except BaseException as exc:  # noqa: BLE001 - handed to the caller through the future
            future.set_exception(exc)
        return future


def _ignore_sigint() -> None:
    """Worker initializer: Ctrl-C stops the client, which stores what finished; workers just end."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


def process_pool(workers: int) -> ProcessPoolExecutor:
    """A pool of `workers` processes started with 'spawn' (no inherited threads or locks)."""
    return ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
                               initializer=_ignore_sigint)


def parse_workers(spec: str | int | None) -> str | int:
    """Validate a --workers value: 'serial', a positive int, or 'threads:N'."""
    if spec is None:
        return available_cores()
    if isinstance(spec, int):
        text = str(spec)
    else:
        text = str(spec).strip()
    if text == "serial":
        return "serial"
    if text.startswith("threads:"):
        n = text.split(":", 1)[1]
        if not n.isdigit() or not 1 <= int(n) <= max_sensible_workers():
            raise InputError(f"workers: '{text}' needs threads:N with N in 1..{max_sensible_workers()}")
        return text
    if not text.lstrip("-").isdigit():
        raise InputError(f"workers: '{text}' is not a number, 'serial' or 'threads:N'")
    n = int(text)
    if not 1 <= n <= max_sensible_workers():
        raise InputError(f"workers: {n} is outside 1..{max_sensible_workers()} (4 per core on this machine)")
    return n


def make_executor(workers: str | int | None = None, scheduler: str | None = None) -> Executor:
    """The executor for a run: a Dask cluster if `scheduler` is given, else per `workers`."""
    if scheduler:
        from .dask import dask_executor

        return dask_executor(scheduler)
    workers = parse_workers(workers)
    if workers == "serial" or workers == 1:
        return SerialExecutor()
    if isinstance(workers, str) and workers.startswith("threads:"):
        from .batch import ThreadedRolloutExecutor

        return ThreadedRolloutExecutor(int(workers.split(":")[1]))
    return process_pool(int(workers))


__all__ = ["SerialExecutor", "available_cores", "make_executor", "max_sensible_workers", "parse_workers", "process_pool"]
