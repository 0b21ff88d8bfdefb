"""Budgeted, memoised, stored evaluation of design batches through an executor.

Every optimizer asks for whole batches and gets results back in the order it asked, so a run
is reproducible whatever the worker count (synchronous batches in a fixed order). A design
already stored (or seen in this run) is answered from memory and costs no budget. A row left
`running` by a crash is evaluated again when the resumed optimizer proposes it again, which it
does: methods are deterministic given the seed and the earlier results. Such rows are walked
before any new design of the same call is admitted, so the new ones are admitted on the walks
left after them, as they were in the interrupted run.

The budget counts walks (`budget_walks`): every walk an evaluation ran (`ranking.n_walks`).
Each admitted batch has a number (the seq of its first new row), stored with its rows; the
problem is told it and the incumbent (the best feasible F of the batches before it) through
`Problem.for_batch`, so a robust problem draws fresh perturbations per batch and races its
candidates against the incumbent, and a resumed row is walked again under its own batch.

Admission. A candidate is admitted at its full cost, K = `walks_per_evaluation` walks, while the
walks left pay for one: a batch takes as many as they pay for in full, and when a racing problem
spends less, the rest of the batch is admitted then, as its own batch (a sub-batch: fresh draws,
the incumbent updated), within the same call. The end of the budget: once fewer than K walks are
left, a racing problem's candidates (one with `stages`, cumulative walks) are admitted at the
cost of their first stage, as many in one batch as the walks left pay for, and that batch is told
the incumbent `FIRST_STAGE_ONLY`, which no F beats, so each runs its first stage only (its nominal
walk: `stages[0]` walks, never feasible, since a feasible robust score needs all K). The budget
is then spent to the walk when the method asks for enough designs, and never exceeded. Whether a
batch was admitted so is a function of the walks of the rows before it (`first_stage_only`), so a
resumed run walks a row left running exactly as the interrupted one would have. A problem
without stages keeps the full-cost rule to the end (up to K - 1 walks left unused).
"""

from __future__ import annotations

import math
import sys
from concurrent.futures import Executor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field

import numpy as np

from ..problem import ranking
from ..problem.problem import Problem, evaluate_task
from ..storage.rundb import RunDatabase, design_hash

#: Times a batch is re-sent after its worker pool broke (a worker process died).
POOL_RETRIES = 2
#: The incumbent a racing problem is told for a batch the budget pays only the first stage of: no
#: F is below it, so every candidate stops after its first stage. Finite on purpose: an infinite
#: incumbent means "none yet", and lets every candidate race to its last stage.
FIRST_STAGE_ONLY = -sys.float_info.max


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
    #: The best evaluation's walks run and the share of them feasible (a robust problem's; None otherwise, or
    #: before any evaluation): what the best so far lacks while none is feasible.
    best_walks: int | None = None
    best_walks_feasible_share: float | None = None


class Evaluator:
    """Evaluates batches of designs within a budget, through an executor, into a run database."""

    def __init__(self, problem: Problem, budget: int, executor: Executor, store: RunDatabase | None = None,
                 callback=None):
        #: K: the most walks one evaluation costs (a robust problem's last stage), else 1. A racing
        #: problem may stop a candidate's walks early; it reports the walks run as metrics["n_walks"].
        self.walks_per_evaluation = int(getattr(problem, "walks_per_evaluation", 1))
        #: Walks of a racing problem's first stage (stages[0]), what a candidate admitted at the end
        #: of the budget costs; None for a problem without stages (its candidates always cost K).
        stages = tuple(getattr(problem, "stages", ()) or ())
        self.first_stage_walks = int(stages[0]) if len(stages) > 1 and int(stages[0]) < self.walks_per_evaluation \
            else None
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
    def walks_left(self) -> int:
        """Walks of the budget not yet run by the recorded evaluations."""
        return max(self.budget_walks - self.n_walks, 0)

    def admits(self, walks_left: int) -> int:
        """New candidates `walks_left` walks admit in one batch: at full cost (K each) while one fits;
        below K, a racing problem's at the cost of their first stage; else none."""
        if walks_left >= self.walks_per_evaluation:
            return walks_left // self.walks_per_evaluation
        return walks_left // self.first_stage_walks if self.first_stage_walks else 0

    @property
    def admissible(self) -> int:
        """New candidates the walks left admit now (`admits`): 0 when the budget is spent."""
        return self.admits(self.walks_left)

    def first_stage_only(self, batch: int) -> bool:
        """Whether batch number `batch` runs its candidates' first stage only: the problem races in
        stages and the rows before the batch left fewer than K walks (a function of stored rows, so
        a resumed run decides it as the interrupted one did)."""
        if not self.first_stage_walks:
            return False
        before = ranking.total_walks(e.metrics for e in self._memory.values() if e.seq < batch)
        return self.budget_walks - before < self.walks_per_evaluation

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
            pending, left_out = self._admit(X, hashes, tags)
            if not pending:
                break
            self._finish(pending)
            done += pending
            if not left_out:
                break
        out = [self._memory.get(h) for h in hashes]
        if self.callback is not None and done:
            self.callback(self.progress([self._memory[h] for h, *_ in done]))
        if any(o is None for o in out):
            raise BudgetExhausted(f"budget of {self.budget_walks} walks spent")
        return out  # type: ignore[return-value]

    def _admit(self, X, hashes, tags) -> tuple[list, int]:
        """The next rows to evaluate, and how many new designs of X wait: ([(hash, seq, x, batch)], waiting).

        Rows left running by a crash come first and alone: they keep their seq and batch, and the
        designs after them are admitted once they are done, on the walks they leave, as in the run
        that was interrupted. Otherwise the new designs, in order, as many as the walks left admit
        (`admits`), form one batch numbered by the seq of its first row.
        """
        pending: list[tuple[str, int, np.ndarray, int]] = []
        new: list[int] = []
        planned: set = set()
        for i, (x, h) in enumerate(zip(X, hashes)):
            if h in self._memory or h in planned:  # done, or twice in one batch: evaluate once
                continue
            planned.add(h)
            row = self.store.lookup(x) if self.store is not None else None
            if row is not None and row.status == "running":  # left by a crash: evaluate again under the same row
                pending.append((h, row.seq, x, row.batch))
            else:
                new.append(i)
        if pending:
            return pending, len(new)
        admitted = new[: self.admissible]
        batch = self.store.count() if self.store is not None else self._next_seq
        for i in admitted:
            x = X[i]
            seq = self.store.insert_running(x, tags[i], batch) if self.store is not None else self._next_seq
            self._next_seq = max(self._next_seq, seq + 1)
            pending.append((hashes[i], seq, x, batch))
        return pending, len(new) - len(admitted)

    def _finish(self, pending) -> None:
        """Evaluate the admitted designs, batch by batch, and record their outcomes."""
        for batch in sorted({b for *_, b in pending}):
            group = [p for p in pending if p[3] == batch]
            first_stage_only = self.first_stage_only(batch)
            problem = self.problem.for_batch(batch, FIRST_STAGE_ONLY if first_stage_only else self.incumbent(batch))
            outcomes = self._run(problem, [x for _, _, x, _ in group])
            for (h, seq, x, _), outcome in zip(group, outcomes):
                if first_stage_only:  # admitted at the cost of its first stage: a failure ran no more
                    outcome = {**outcome, "first_stage_only": True}
                    if outcome.get("status") == "failed":
                        outcome["n_walks"] = min(ranking.n_walks(outcome), self.first_stage_walks)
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
            best_walks=best.metrics.get("n_walks") if best else None,
            best_walks_feasible_share=best.metrics.get("walks_feasible_share") if best else None,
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
