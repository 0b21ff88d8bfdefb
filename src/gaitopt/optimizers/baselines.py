"""Baselines at the same simulation budget: DE on the simulator, CMA-ES, random (LHS) sampling.

Each starts from the problem's prior designs when `prior` is on and the problem has them
(initial.py: the same designs for every method), else blind.
"""

from __future__ import annotations

from dataclasses import dataclass

import cma
import numpy as np
from scipy.optimize import differential_evolution
from scipy.stats import qmc

from .evaluator import BudgetExhausted, Evaluator
from ..problem.ranking import best as best_evaluation
from .initial import from_unit, planned_evaluations, prior_designs, spread, to_unit


@dataclass(frozen=True)
class DeOptions:
    """scipy differential_evolution settings (population = popsize * dim)."""

    popsize: int = 5
    mutation: tuple = (0.5, 1.0)
    recombination: float = 0.7
    strategy: str = "best1bin"


@dataclass(frozen=True)
class CmaesOptions:
    """CMA-ES settings, on the unit box: initial step sigma0 (fraction of range), population (0: cma's default)."""

    sigma0: float = 0.25
    popsize: int = 0


@dataclass(frozen=True)
class RandomOptions:
    """Latin hypercube sampling, simulated in batches of `batch_size`."""

    batch_size: int = 16


def de_initial_population(problem, size: int, rng: np.random.Generator, prior_u: np.ndarray) -> np.ndarray:
    """DE's first population (problem units, (size, d)): the prior designs (at most `size`), then an LHS."""
    k = min(len(prior_u), size)
    fill = qmc.LatinHypercube(d=problem.dim, seed=rng).random(size - k)
    return from_unit(problem, np.vstack([prior_u[:k], fill]))


def run_de(evaluator: Evaluator, seed: int, options: DeOptions | None = None, prior: bool = True) -> None:
    """scipy DE directly on the simulator; each generation is one batch through the executor.

    DE's `workers` map is handed the evaluator, so a generation is simulated in parallel. The
    first population starts with the prior designs (when there are any). When DE stops before
    the budget is spent (converged), it restarts from a fresh Latin hypercube population.
    """
    options = options or DeOptions()
    problem = evaluator.problem
    prior_u = prior_designs(problem, planned_evaluations(evaluator), seed, prior)

    def generation(_func, population):
        return [e.objective for e in evaluator.evaluate(list(population), tag="de")]

    restart = 0
    try:
        while True:
            rng = np.random.default_rng([seed, restart])
            init = "latinhypercube"
            if restart == 0 and len(prior_u):
                init = de_initial_population(problem, options.popsize * problem.dim, rng, prior_u)
            differential_evolution(
                _unused, problem.bounds, workers=generation, updating="deferred", polish=False,
                popsize=options.popsize, mutation=options.mutation, recombination=options.recombination,
                strategy=options.strategy, init=init, maxiter=100000, tol=0.0, atol=0.0, rng=rng,
            )
            restart += 1
    except BudgetExhausted:
        return


def _unused(x):  # DE's own function slot; the workers map evaluates instead
    raise AssertionError("evaluated through the workers map")


def run_cmaes(evaluator: Evaluator, seed: int, options: CmaesOptions | None = None, prior: bool = True) -> None:
    """CMA-ES (the `cma` package) by ask/tell on the unit box, restarting when it stops.

    With prior designs, they are simulated first (one batch); the first CMA-ES then starts at the
    best of them, with their spread (initial.spread, unit box) as its step. Otherwise, and for
    every restart, it starts at the centre with step `sigma0`.
    """
    options = options or CmaesOptions()
    problem = evaluator.problem
    b = problem.bounds
    dim = problem.dim
    prior_u = prior_designs(problem, planned_evaluations(evaluator), seed, prior)
    restart = 0
    try:
        mean, sigma0 = np.full(dim, 0.5), options.sigma0
        if len(prior_u):
            best = best_evaluation(evaluator.evaluate(from_unit(problem, prior_u), tag="cmaes:prior"))
            mean, sigma0 = np.clip(to_unit(problem, best.x[None, :])[0], 0.0, 1.0), max(spread(prior_u), 1e-3)
        while True:
            opts = {"bounds": [0.0, 1.0], "seed": int(np.random.default_rng([seed, restart]).integers(1, 2**31 - 1)),
                    "verbose": -9, "maxfevals": float("inf")}
            if options.popsize:
                opts["popsize"] = options.popsize
            es = cma.CMAEvolutionStrategy(mean, sigma0, opts)
            while not es.stop():
                U = np.clip(np.array(es.ask()), 0.0, 1.0)
                evs = evaluator.evaluate(b[:, 0] + U * (b[:, 1] - b[:, 0]), tag="cmaes")
                values = [e.objective if np.isfinite(e.objective) else 1e30 for e in evs]
                es.tell(list(U), values)
            restart += 1
            mean, sigma0 = np.full(dim, 0.5), options.sigma0
    except BudgetExhausted:
        return


def run_random(evaluator: Evaluator, seed: int, options: RandomOptions | None = None, prior: bool = True) -> None:
    """Latin hypercube sampling, one LHS block per batch (each drawn from its own seed).

    The prior designs, when there are any, are the first block. Blocks make a larger budget
    extend a smaller one: resuming a run with more budget keeps every design the shorter run had
    (the prior designs then grow with the budget, as sao's initial design does).
    """
    options = options or RandomOptions()
    problem = evaluator.problem
    b = problem.bounds
    prior_u = prior_designs(problem, planned_evaluations(evaluator), seed, prior)
    try:
        if len(prior_u):
            evaluator.evaluate(from_unit(problem, prior_u), tag="random:prior")
        block = 0
        while evaluator.admissible > 0:  # a racing problem can leave budget for more blocks than planned
            U = qmc.LatinHypercube(d=problem.dim, seed=np.random.default_rng([seed, block])).random(options.batch_size)
            evaluator.evaluate(b[:, 0] + U * (b[:, 1] - b[:, 0]), tag="random")
            block += 1
    except BudgetExhausted:
        return
