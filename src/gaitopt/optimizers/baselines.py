"""Baselines at the same simulation budget: DE on the simulator, CMA-ES, random (LHS) sampling."""

from __future__ import annotations

from dataclasses import dataclass

import cma
import numpy as np
from scipy.optimize import differential_evolution
from scipy.stats import qmc

from .evaluator import BudgetExhausted, Evaluator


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


def run_de(evaluator: Evaluator, seed: int, options: DeOptions | None = None) -> None:
    """scipy DE directly on the simulator; each generation is one batch through the executor.

    DE's `workers` map is handed the evaluator, so a generation is simulated in parallel. When DE
    stops before the budget is spent (converged), it restarts from a fresh population.
    """
    options = options or DeOptions()
    problem = evaluator.problem

    def generation(_func, population):
        return [e.objective for e in evaluator.evaluate(list(population), tag="de")]

    restart = 0
    try:
        while True:
            differential_evolution(
                _unused, problem.bounds, workers=generation, updating="deferred", polish=False,
                popsize=options.popsize, mutation=options.mutation, recombination=options.recombination,
                strategy=options.strategy, init="latinhypercube", maxiter=100000, tol=0.0, atol=0.0,
                rng=np.random.default_rng([seed, restart]),
            )
            restart += 1
    except BudgetExhausted:
        return


def _unused(x):  # DE's own function slot; the workers map evaluates instead
    raise AssertionError("evaluated through the workers map")


def run_cmaes(evaluator: Evaluator, seed: int, options: CmaesOptions | None = None) -> None:
    """CMA-ES (the `cma` package) by ask/tell on the unit box, restarting when it stops."""
    options = options or CmaesOptions()
    problem = evaluator.problem
    b = problem.bounds
    dim = problem.dim
    restart = 0
    try:
        while True:
            opts = {"bounds": [0.0, 1.0], "seed": int(np.random.default_rng([seed, restart]).integers(1, 2**31 - 1)),
                    "verbose": -9, "maxfevals": float("inf")}
            if options.popsize:
                opts["popsize"] = options.popsize
            es = cma.CMAEvolutionStrategy(np.full(dim, 0.5), options.sigma0, opts)
            while not es.stop():
                U = np.clip(np.array(es.ask()), 0.0, 1.0)
                evs = evaluator.evaluate(b[:, 0] + U * (b[:, 1] - b[:, 0]), tag="cmaes")
                values = [e.objective if np.isfinite(e.objective) else 1e30 for e in evs]
                es.tell(list(U), values)
            restart += 1
    except BudgetExhausted:
        return


def run_random(evaluator: Evaluator, seed: int, options: RandomOptions | None = None) -> None:
    """Latin hypercube sampling, one LHS block per batch (each drawn from its own seed).

    Blocks make a larger budget extend a smaller one: resuming a run with more budget keeps
    every design the shorter run had.
    """
    options = options or RandomOptions()
    problem = evaluator.problem
    b = problem.bounds
    try:
        for block in range(-(-evaluator.budget // options.batch_size)):
            U = qmc.LatinHypercube(d=problem.dim, seed=np.random.default_rng([seed, block])).random(options.batch_size)
            evaluator.evaluate(b[:, 0] + U * (b[:, 1] - b[:, 0]), tag="random")
    except BudgetExhausted:
        return
