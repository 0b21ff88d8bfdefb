"""Which evaluation is best, and what a run's evaluations cost: one rule each, used everywhere.

Every user of "best" (the evaluator, every optimizer, the report, the command line) ranks with
`rank_key`: feasible before infeasible, then the lower objective F, then the earlier proposal;
an evaluation whose F is not finite (a failed or diverged one) ranks after every finite one of
its kind. `best_so_far` is the one history of a run: the best feasible F after each evaluation.

Cost: an evaluation's metrics say how many walks it ran (`n_walks`); `n_walks` reads it, and
`total_walks` adds a run's up.
"""

from __future__ import annotations

import math

import numpy as np


def rank_key(feasible: bool, objective: float, seq: int) -> tuple:
    """Sort key of an evaluation: feasible first, then finite F ascending, then order proposed."""
    finite = math.isfinite(objective)
    return (not feasible, not finite, objective if finite else 0.0, seq)


def key_of(evaluation) -> tuple:
    """`rank_key` of anything with `feasible`, `objective` and `seq` attributes."""
    return rank_key(bool(evaluation.feasible), float(evaluation.objective), int(evaluation.seq))


def best(evaluations):
    """The best of evaluations by `rank_key`; None when there are none."""
    evaluations = list(evaluations)
    return min(evaluations, key=key_of) if evaluations else None


def ranked(evaluations) -> list:
    """Evaluations from best to worst by `rank_key`."""
    return sorted(evaluations, key=key_of)


def best_so_far(evaluations) -> np.ndarray:
    """Best feasible F after each evaluation, in the order given (inf until the first feasible one)."""
    out = np.empty(len(evaluations))
    running = math.inf
    for k, e in enumerate(evaluations):
        if e.feasible and math.isfinite(e.objective) and e.objective < running:
            running = float(e.objective)
        out[k] = running
    return out


def n_walks(metrics: dict) -> int:
    """Walks an evaluation ran, from its metrics (1 when it does not say: a plain function or one walk)."""
    return int(metrics.get("n_walks", metrics.get("walks", 1)))


def total_walks(metrics_list) -> int:
    """Walks run by all these evaluations."""
    return sum(n_walks(m) for m in metrics_list)
