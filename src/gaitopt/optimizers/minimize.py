"""One entry point for every method: `minimize(problem, method=..., budget=..., seed=...)`."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..errors import check_choice
from ..executors import SerialExecutor
from ..problem import ranking
from ..problem.problem import FunctionProblem, Problem
from ..storage.rundb import RunDatabase
from .baselines import CmaesOptions, DeOptions, RandomOptions, run_cmaes, run_de, run_random
from .evaluator import Evaluator
from .peers import NevergradOptions, OptunaGpOptions, OptunaTpeOptions, run_nevergrad, run_optuna
from .sao import SaoOptions, run_sao

METHODS = ("sao", "de", "cmaes", "random", "optuna-tpe", "optuna-gp", "nevergrad")
_OPTION_TYPES = {"sao": SaoOptions, "de": DeOptions, "cmaes": CmaesOptions, "random": RandomOptions,
                 "optuna-tpe": OptunaTpeOptions, "optuna-gp": OptunaGpOptions, "nevergrad": NevergradOptions}


@dataclass
class Result:
    """Outcome of `minimize`: the best design and how the run got there."""

    #: Best design found (feasible if any was), in problem units (deg for the gait).
    x: np.ndarray
    #: Its objective F.
    fun: float
    #: Every metric of that design.
    metrics: dict
    #: Walks run for this result (every walk of every evaluation: what the budget counts).
    n_walks: int
    #: Evaluations (candidates, rows of the run database) they were spent on.
    n_evaluations: int
    #: Best feasible F after each evaluation, in the order they were proposed (inf before the first).
    history: np.ndarray
    #: Whether x satisfies every constraint.
    feasible: bool
    method: str = ""
    seed: int = 0
    wall_s: float = 0.0


def minimize(problem, method: str = "sao", budget: int = 200, seed: int = 0, executor=None,
             store: RunDatabase | None = None, callback=None, bounds=None, options=None, prior: bool = True) -> Result:
    """Minimise `problem` (a Problem, or a callable f(x) -> float with `bounds`) within `budget` walks.

    `executor` is any concurrent.futures.Executor (default: in this process); `store` a
    RunDatabase that keeps every simulation and lets an interrupted run resume; `callback`
    is called with a Progress after each batch; `options` the method's options dataclass;
    `prior` offers the problem's prior designs (if it has any) to the method first, the same
    designs for every method (optimizers/initial.py); False starts every method blind.
    """
    check_choice("method", method, METHODS)
    if not isinstance(budget, (int, np.integer)) or budget < 1:
        raise ValueError(f"budget: {budget!r} must be a whole number >= 1")
    if not isinstance(problem, Problem):
        if not callable(problem) or bounds is None:
            raise ValueError("problem: expected a Problem, or a callable f(x) -> float together with bounds=")
        problem = FunctionProblem(problem, bounds)
    if options is None:
        options = _OPTION_TYPES[method]()
    elif not isinstance(options, _OPTION_TYPES[method]):
        raise ValueError(f"options: expected {_OPTION_TYPES[method].__name__} for method '{method}'")
    evaluator = Evaluator(problem, int(budget), executor or SerialExecutor(), store, callback)
    start = time.perf_counter()
    if method == "sao":
        run_sao(evaluator, seed, options, prior=prior)
    elif method == "de":
        run_de(evaluator, seed, options, prior)
    elif method == "cmaes":
        run_cmaes(evaluator, seed, options, prior)
    elif method == "random":
        run_random(evaluator, seed, options, prior)
    elif method == "nevergrad":
        run_nevergrad(evaluator, seed, options, prior)
    else:
        run_optuna(evaluator, seed, method, options, prior)
    evaluations = evaluator.evaluations()
    best = evaluator.best()
    if best is None:
        raise RuntimeError("no simulation finished")
    return Result(x=best.x, fun=best.objective, metrics=best.metrics, n_walks=evaluator.n_walks,
                  n_evaluations=len(evaluations), history=ranking.best_so_far(evaluations), feasible=best.feasible, method=method, seed=seed,
                  wall_s=time.perf_counter() - start)
