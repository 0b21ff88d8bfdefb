"""The peers a researcher would try instead: Optuna's TPE and GP samplers, Nevergrad's NGOpt.

Each runs by ask/tell on the unit box through the same Evaluator as gaitopt's own methods (the
same budget accounting, run database, batches and resume), asking `batch_size` designs at a time
(sao's batch by default). The problem's prior designs (initial.py) are their first trials:
enqueued in Optuna; in Nevergrad walked first, its start then set at the best of them
(run_nevergrad). Samplers are seeded from the run's seed, so a resumed run, answered from the
run database, asks the same designs again and ends at exactly its budget. Optuna keeps its trials in
memory only: the run database is the record.

The packages are optional (`pip install 'gaitopt[peers]'`); Optuna's GP sampler also needs torch
(`pip install 'gaitopt[gp]'`, which adds greenlet for its batched acquisition search).
A missing one is a one-line InputError.
"""

from __future__ import annotations

import contextlib
import importlib
import logging
import math
import warnings
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .evaluator import BudgetExhausted, Evaluator
from ..problem.ranking import best as best_evaluation
from .initial import from_unit, planned_evaluations, prior_designs, spread, to_unit
from .sao import SaoOptions

PEERS_INSTALL = "pip install 'gaitopt[peers]'"
GP_INSTALL = "pip install 'gaitopt[gp]'"
#: Loss told to Nevergrad for a failed simulation (objective inf); Nevergrad clips anything above 5e20.
FAILED_LOSS = 1e20


@dataclass(frozen=True)
class OptunaTpeOptions:
    """Optuna's TPESampler (multivariate): designs per ask/tell batch, random trials before TPE starts."""

    batch_size: int = SaoOptions.batch_size
    n_startup_trials: int = 10


@dataclass(frozen=True)
class OptunaGpOptions:
    """Optuna's GPSampler: designs per ask/tell batch, random trials before the GP starts."""

    batch_size: int = SaoOptions.batch_size
    n_startup_trials: int = 10


@dataclass(frozen=True)
class NevergradOptions:
    """A Nevergrad optimizer (by registry name, NGOpt by default): designs per ask/tell batch."""

    batch_size: int = SaoOptions.batch_size
    optimizer: str = "NGOpt"


def require(package: str, method: str, install: str = PEERS_INSTALL):
    """The imported package, or a one-line InputError naming it and how to install it."""
    try:
        return importlib.import_module(package)
    except ImportError:
        raise InputError(f"method {method}: needs the package '{package}', which is not installed; "
                         f"{install}") from None


def constraint_violation(evaluation) -> float:
    """One constraint value for a sampler, <= 0 when feasible: the problem's penalty P, else 0 or 1."""
    penalty = evaluation.metrics.get("penalty")
    if penalty is not None and math.isfinite(float(penalty)):
        return float(penalty)
    return 0.0 if evaluation.feasible else 1.0


def _parameter_names(problem) -> list[str]:
    names = list(getattr(problem, "names", ()) or ())
    return names if len(names) == problem.dim and len(set(names)) == len(names) else [f"x{i}" for i in range(problem.dim)]


@contextlib.contextmanager
def _quiet_optuna(optuna):
    """Optuna's per-trial INFO lines and experimental-feature warnings off, for this run only."""
    before = optuna.logging.get_verbosity()
    optuna.logging.set_verbosity(logging.WARNING)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
            yield
    finally:
        optuna.logging.set_verbosity(before)


def make_optuna_sampler(method: str, seed: int, options):
    """The seeded Optuna sampler of `method` ('optuna-tpe' or 'optuna-gp')."""
    optuna = require("optuna", method)
    if method == "optuna-tpe":
        return optuna.samplers.TPESampler(seed=seed, multivariate=True, n_startup_trials=options.n_startup_trials)
    require("torch", method, GP_INSTALL)
    return optuna.samplers.GPSampler(seed=seed, n_startup_trials=options.n_startup_trials)


def run_optuna(evaluator: Evaluator, seed: int, method: str, options, prior: bool = True) -> None:
    """Optuna study (in-memory storage) by ask/tell in batches, with the constraint on each trial.

    Each trial is told the objective F, and its constraint value (the penalty P, > 0 infeasible)
    is set with `Trial.set_constraint`, which both samplers read (Optuna 5 deprecates the
    samplers' `constraints_func` for it). A failed simulation is a failed trial.
    """
    optuna = require("optuna", method)
    problem = evaluator.problem
    names = _parameter_names(problem)
    with _quiet_optuna(optuna):
        sampler = make_optuna_sampler(method, seed, options)
        study = optuna.create_study(storage=optuna.storages.InMemoryStorage(), sampler=sampler,
                                    direction="minimize")
        for u in prior_designs(problem, planned_evaluations(evaluator), seed, prior):
            study.enqueue_trial(dict(zip(names, map(float, u))))
        space = {name: optuna.distributions.FloatDistribution(0.0, 1.0) for name in names}
        try:
            while True:
                trials = [study.ask(space) for _ in range(options.batch_size)]
                U = np.array([[t.params[name] for name in names] for t in trials])
                for trial, ev in zip(trials, evaluator.evaluate(from_unit(problem, U), tag=method)):
                    if math.isfinite(ev.objective):
                        trial.set_constraint("penalty", constraint_violation(ev))
                        study.tell(trial, ev.objective)
                    else:
                        study.tell(trial, state=optuna.trial.TrialState.FAIL)
        except BudgetExhausted:
            return


@contextlib.contextmanager
def _metamodel_failures_fall_back(ng):
    """Nevergrad 1.0.12's metamodel step under numpy 2: its TypeError becomes a MetaModelFailure.

    The metamodel (which NGOpt picks in 16-D for budgets of about 300-600) calls float() on a
    one-element array, which numpy 2 refuses (nevergrad issue 1612). Nevergrad treats any
    MetaModelFailure by asking its base optimizer instead; this makes the numpy error take that
    path, for this run only, instead of ending the run. The cost: where the metamodel's proposal
    would have been used under numpy 1, the base optimizer's is.
    """
    lib = ng.optimization.optimizerlib
    original = lib.learn_on_k_best

    def learn_on_k_best(*args, **kwargs):
        try:
            return original(*args, **kwargs)
        except TypeError as exc:
            raise lib.MetaModelFailure(f"metamodel under numpy 2: {exc}") from None

    lib.learn_on_k_best = learn_on_k_best
    try:
        yield
    finally:
        lib.learn_on_k_best = original


def run_nevergrad(evaluator: Evaluator, seed: int, options: NevergradOptions | None = None, prior: bool = True) -> None:
    """A Nevergrad optimizer (NGOpt) on the unit box by ask/tell in batches, told the objective F.

    Its budget is the run's planned evaluations less the prior designs, and `num_workers` the batch
    size, which is what NGOpt chooses its algorithm by; the parametrization's random state is seeded
    from `seed`. With prior designs, they are simulated first (one batch) and the parametrization
    starts at the best of them with their spread (initial.spread, unit box) as its step, the start
    run_cmaes gives CMA-ES; otherwise at the box's centre with Nevergrad's own step (a sixth of it).

    The prior is not handed over by `optimizer.suggest`: NGOpt walks the suggested designs, but the
    CMA-ES it runs in 16-D drops them (pycma refuses a second `tell` in one iteration and Nevergrad
    discards that generation), so its search is then the no-prior search, a batch or three later.
    """
    options = options or NevergradOptions()
    ng = require("nevergrad", "nevergrad")
    if options.optimizer not in ng.optimizers.registry:
        raise InputError(f"nevergrad.optimizer: '{options.optimizer}' is not a Nevergrad optimizer")
    problem = evaluator.problem
    planned = planned_evaluations(evaluator)
    prior_u = prior_designs(problem, planned, seed, prior)
    try:
        parametrization = ng.p.Array(shape=(problem.dim,), lower=0.0, upper=1.0)
        if len(prior_u):
            best = best_evaluation(evaluator.evaluate(from_unit(problem, prior_u), tag="nevergrad:prior"))
            start = np.clip(to_unit(problem, best.x[None, :])[0], 0.0, 1.0)
            parametrization = ng.p.Array(init=start, lower=0.0, upper=1.0).set_mutation(
                sigma=max(spread(prior_u), 1e-3))
        parametrization.random_state = np.random.RandomState(seed)
        optimizer = ng.optimizers.registry[options.optimizer](
            parametrization=parametrization, budget=max(planned - len(prior_u), 1), num_workers=options.batch_size)
        with _metamodel_failures_fall_back(ng):
            while True:
                candidates = [optimizer.ask() for _ in range(options.batch_size)]
                U = np.array([c.value for c in candidates])
                for candidate, ev in zip(candidates, evaluator.evaluate(from_unit(problem, U), tag="nevergrad")):
                    optimizer.tell(candidate, ev.objective if math.isfinite(ev.objective) else FAILED_LOSS)
    except BudgetExhausted:
        return
