"""Budgeted, memoised, stored evaluation of design batches through an executor.

Every optimizer asks for whole batches and gets results back in the order it asked, so a run
is reproducible whatever the worker count (synchronous batches in a fixed order). A design
already stored (or seen in this run) is answered from memory and costs no budget. A row left
`running` by a crash is evaluated again when the resumed optimizer proposes it again, which it
does: methods are deterministic given the seed and the earlier results.

The budget counts walks (`budget_walks`): every walk an evaluation ran (`ranking.n_walks`).
Each admitted batch has a number (the seq of its first new row), stored with its rows; the
problem is told it and the incumbent (the best feasible F of the batches before it) through
`Problem.for_batch`, so a robust problem draws fresh perturbations per batch and races its
candidates against the incumbent, and a resumed row is walked again under its own batch.
"""

from __future__ import annotations

import math
from concurrent.futures import Executor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field

import numpy as np

from ..problem import ranking
from ..problem.problem import Problem, evaluate_task
from ..storage.rundb import RunDatabase, design_hash

#: Times a batch is re-sent after its worker pool broke (a worker process died).
POOL_RETRIES = 2


class BudgetExhausted(Exception):
    """Raised when the walk budget is spent; what fitted in the budget was evaluated."""


@dataclass
class Evaluation:
    """One evaluated design: x (problem units), F, feasibility and every metric."""

    x: np.ndarray
    objective: float
    feasible: bool
    metrics: dict
    seq: int
    status: str = "ok"
    #: The batch it was admitted in.
    batch: int = 0


@dataclass
class Progress:
    """What a progress callback is told after each batch."""

    #: Evaluations recorded, and the walks they cost.
    n_evaluations: int
    n_walks: int
    #: Budget, walks.
    budget_walks: int
    best_objective: float
    best_forward_mm: float
    best_feasible: bool
    batch: list = field(default_factory=list)


class Evaluator:
    """Evaluates batches of designs within a budget, through an executor, into a run database."""

    def __init__(self, problem: Problem, budget: int, executor: Executor, store: RunDatabase | None = None,
                 callback=None):
        #: K: the most walks one evaluation costs (a robust problem's last stage), else 1. A racing
        #: problem may stop a candidate's walks early; it reports the walks run as metrics["n_walks"].
        self.walks_per_evaluation = int(getattr(problem, "walks_per_evaluation", 1))
        if budget < self.walks_per_evaluation:
            raise ValueError(f"budget: {budget} must be at least {self.walks_per_evaluation} "
                             "(the walks of one evaluation)")
        self.problem = problem
        #: Budget, walks.
        self.budget_walks = int(budget)
        self.executor = executor
        self.store = store
        self.callback = callback
        self._memory: dict[str, Evaluation] = {}
        self._order: list[Evaluation] = []
        if store is not None:
            for row in store.rows():
                if row.status != "running":
                    ev = Evaluation(row.x, row.objective, row.feasible, row.metrics, row.seq, row.status, row.batch)
                    self._memory[design_hash(row.x)] = ev
        self._next_seq = 0 if store is None else store.count()

    @property
    def n_evaluations(self) -> int:
        """Distinct evaluations recorded for this run (stored rows, or this run's in memory)."""
        return self.store.count() if self.store is not None else len(self._memory)

    @property
    def n_walks(self) -> int:
        """Walks run for the recorded evaluations, as each reported them."""
        return ranking.total_walks(e.metrics for e in self._memory.values())

    @property
    def evaluation_cap(self) -> int:
        """Evaluations the budget allows: those made plus the full-cost ones the walks left still pay for."""
        left = max(self.budget_walks - self.n_walks, 0)
        return self.n_evaluations + left // self.walks_per_evaluation

    @property
    def remaining(self) -> int:
        """Evaluations left in the budget (each counted at its full cost)."""
        return max(self.evaluation_cap - self.n_evaluations, 0)

    def evaluations(self) -> list[Evaluation]:
        """All finished evaluations of the run, in the order they were proposed."""
        return sorted(self._memory.values(), key=lambda e: e.seq)

    def best(self) -> Evaluation | None:
        """The best evaluation by `ranking.rank_key`; None before any."""
        return ranking.best(self._memory.values())

    def incumbent(self, batch: int) -> float:
        """Best feasible F of the batches admitted before `batch` (inf when none)."""
        return min((e.objective for e in self._memory.values() if e.batch < batch and e.feasible
                    and math.isfinite(e.objective)), default=math.inf)

    def evaluate(self, X, tag: str | list[str] = "") -> list[Evaluation]:
        """Evaluate the rows of X (problem units); raises BudgetExhausted once the budget is spent.

        `tag` (one for all, or one per row) records which part of a method proposed each design.
        """
        X = [np.asarray(x, dtype=float) for x in X]
        tags = [tag] * len(X) if isinstance(tag, str) else list(tag)
        hashes = [design_hash(x) for x in X]
        done: list[tuple[str, int, np.ndarray, int]] = []
        while True:  # a racing problem may spend less than it was admitted for: admit the rest then
            pending, exhausted = self._admit(X, hashes, tags)
            self._finish(pending)
            done += pending
            if not (exhausted and pending and self.remaining > 0):
                break
        out = [self._memory.get(h) for h in hashes]
        if self.callback is not None and done:
            self.callback(self.progress([self._memory[h] for h, *_ in done]))
        if exhausted or (self.remaining == 0 and any(o is None for o in out)):
            raise BudgetExhausted(f"budget of {self.budget_walks} walks spent")
        return out  # type: ignore[return-value]

    def _admit(self, X, hashes, tags) -> tuple[list, bool]:
        """Rows for the designs not yet evaluated, as far as the budget allows: ([(hash, seq, x, batch)], exhausted).

        New rows form one batch, numbered by the seq of its first row; a row left running by a
        crash keeps the batch it was admitted in.
        """
        pending: list[tuple[str, int, np.ndarray, int]] = []
        planned: set = set()
        used, cap, new_rows = self.n_evaluations, self.evaluation_cap, 0
        batch = None
        for i, (x, h) in enumerate(zip(X, hashes)):
            if h in self._memory or h in planned:  # done, or twice in one batch: evaluate once
                continue
            row = self.store.lookup(x) if self.store is not None else None
            if row is not None and row.status == "running":
                seq, row_batch = row.seq, row.batch  # left by a crash: evaluate again under the same row
            else:
                if used + new_rows >= cap:
                    return pending, True
                new_rows += 1
                if batch is None:
                    batch = self.store.count() if self.store is not None else self._next_seq
                seq = self.store.insert_running(x, tags[i], batch) if self.store is not None else self._next_seq
                self._next_seq = max(self._next_seq, seq + 1)
                row_batch = batch
            planned.add(h)
            pending.append((h, seq, x, row_batch))
        return pending, False

    def _finish(self, pending) -> None:
        """Evaluate the admitted designs, batch by batch, and record their outcomes."""
        for batch in sorted({b for *_, b in pending}):
            group = [p for p in pending if p[3] == batch]
            problem = self.problem.for_batch(batch, self.incumbent(batch))
            outcomes = self._run(problem, [x for _, _, x, _ in group])
            for (h, seq, x, _), outcome in zip(group, outcomes):
                ev = Evaluation(x=x, objective=float(outcome.get("objective", math.inf)),
                                feasible=bool(outcome.get("feasible", False)), metrics=outcome, seq=seq,
                                status=outcome.get("status", "ok"), batch=batch)
                if self.store is not None:
                    self.store.finish(seq, outcome)
                self._memory[h] = ev

    def progress(self, batch=()) -> Progress:
        """Current progress summary."""
        best = self.best()
        return Progress(
            n_evaluations=self.n_evaluations,
            n_walks=self.n_walks,
            budget_walks=self.budget_walks,
            best_objective=best.objective if best else math.inf,
            best_forward_mm=float(best.metrics.get("forward_mm", math.nan)) if best and best.feasible else math.nan,
            best_feasible=bool(best and best.feasible),
            batch=list(batch),
        )

    def _run(self, problem: Problem, xs: list[np.ndarray]) -> list[dict]:
        """Outcomes of xs, in order, through the executor (retrying after a broken process pool)."""
        if not xs:
            return []
        batch = getattr(self.executor, "evaluate_batch", None)
        if batch is not None:
            return batch(problem, xs)
        for attempt in range(POOL_RETRIES + 1):
            futures = [self.executor.submit(evaluate_task, problem, x) for x in xs]
            try:
                return [f.result() for f in futures]
            except BrokenProcessPool:
                if attempt == POOL_RETRIES:
                    raise
                self._replace_broken_pool()
        raise AssertionError("unreachable")

    def _replace_broken_pool(self) -> None:
        from ..executors import process_pool

        workers = getattr(self.executor, "_max_workers", 1)
        self.executor.shutdown(wait=False, cancel_futures=True)
        self.executor = process_pool(workers)
