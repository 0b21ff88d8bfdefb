"""Sequential approximate optimization (the paper's Fig. 4): ANN surrogate + Differential Evolution.

1. Initial design: a Latin hypercube over the box, part of it in a small box around the
   centre (for the gait: the crouch pose with small amplitudes, which stands), simulated.
2. Fit an MLP ensemble to the responses (for the gait: forward, lateral, yaw, CoM height,
   completion; the penalty is applied to the predictions, never modelled through its cliff).
3. Propose a batch: the optimum of the ensemble-mean objective found by scipy's
   `differential_evolution` (vectorised: the whole population in one network call); the
   optimum of a lower confidence bound (mean - kappa * ensemble spread) for exploration;
   points near the best feasible design for exploitation; the rest where the ensemble
   disagrees most. Simulate the batch, add it to the data, refit, repeat until the budget is spent.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import differential_evolution
from scipy.stats import qmc

from .evaluator import BudgetExhausted, Evaluator
from .surrogate import MLPEnsemble, SurrogateOptions

#: Responses are clipped to these ranges before fitting: a fallen robot's spin (hundreds of deg)
#: or slide says nothing more than "fallen", and outliers would swamp the fit.
RESPONSE_CLIP = {
    "forward_mm": (-300.0, 400.0),
    "lateral_mm": (-150.0, 150.0),
    "yaw_deg": (-60.0, 60.0),
    "com_height_mm": (0.0, 300.0),
    "completion": (0.0, 1.0),
}


@dataclass(frozen=True)
class SaoOptions:
    """Settings of the approximated optimization; defaults chosen by benchmarks/sample_efficiency.py."""

    #: Initial design size as a fraction of the budget (at least `min_initial`).
    initial_fraction: float = 0.2
    min_initial: int = 20
    #: Fraction of the initial design drawn in a box shrunk around the centre of the bounds.
    near_centre_fraction: float = 0.4
    #: Size of that box as a fraction of the full range (amplitudes near zero, offsets near the crouch).
    near_centre_scale: float = 0.3
    #: Simulations per round.
    batch_size: int = 8
    #: Points per round around the best feasible design, and their spread (fraction of range).
    local_points: int = 3
    local_radius: float = 0.04
    #: Exploration weight of the lower confidence bound.
    kappa: float = 1.0
    de_popsize: int = 10
    de_maxiter: int = 60
    surrogate: SurrogateOptions = field(default_factory=SurrogateOptions)


def _scaled(problem, X):
    b = problem.bounds
    return (np.asarray(X) - b[:, 0]) / (b[:, 1] - b[:, 0])


def _unscaled(problem, U):
    b = problem.bounds
    return b[:, 0] + np.clip(U, 0.0, 1.0) * (b[:, 1] - b[:, 0])


def initial_design(dim: int, n: int, options: SaoOptions, rng: np.random.Generator) -> np.ndarray:
    """Unit-box initial design: LHS over the box plus an LHS in a box around the centre."""
    n_near = int(round(n * options.near_centre_fraction))
    full = qmc.LatinHypercube(d=dim, seed=rng).random(n - n_near)
    near = 0.5 + (qmc.LatinHypercube(d=dim, seed=rng).random(n_near) - 0.5) * options.near_centre_scale
    return np.vstack([near, full]) if n_near else full


class _SurrogateObjective:
    """F predicted by each ensemble member, from responses through the problem's penalty."""

    def __init__(self, problem, ensemble: MLPEnsemble):
        self.problem = problem
        self.ensemble = ensemble

    def members(self, U: np.ndarray) -> np.ndarray:
        """(n_models, n) predicted F at unit-box points U (n, d)."""
        preds = self.ensemble.predict(U)
        if not self.problem.responses:
            return preds[..., 0]
        flat = preds.reshape(-1, preds.shape[-1])
        return self.problem.objective_from_responses(flat).reshape(preds.shape[:2])

    def mean_and_spread(self, U):
        f = self.members(U)
        return f.mean(axis=0), f.std(axis=0)


def _responses(problem, evaluations) -> np.ndarray:
    if not problem.responses:
        y = np.array([e.objective for e in evaluations], dtype=float)
        finite = np.isfinite(y)
        cap = np.max(y[finite]) if finite.any() else 0.0
        return np.where(finite, y, cap)[:, None]
    cols = []
    for name in problem.responses:
        lo, hi = RESPONSE_CLIP.get(name, (-np.inf, np.inf))
        values = np.array([e.metrics.get(name, lo) if e.status == "ok" else lo for e in evaluations], dtype=float)
        cols.append(np.clip(np.nan_to_num(values, nan=lo), lo, hi))
    return np.column_stack(cols)


def _de_minimum(fun, dim, rng, options: SaoOptions, seeds: np.ndarray) -> np.ndarray:
    """Minimum of a vectorised unit-box function by scipy DE, its population seeded with `seeds`."""
    pop = options.de_popsize * dim
    init = qmc.LatinHypercube(d=dim, seed=rng).random(pop)
    k = min(len(seeds), pop // 3)
    init[:k] = seeds[:k]
    result = differential_evolution(
        lambda U: fun(U.T), [(0.0, 1.0)] * dim, init=init, maxiter=options.de_maxiter, vectorized=True,
        updating="deferred", polish=False, tol=1e-8, rng=rng, mutation=(0.5, 1.0), recombination=0.9,
    )
    return np.clip(result.x, 0.0, 1.0)


def _far_enough(u, chosen, data, min_dist=1e-3) -> bool:
    pts = [*chosen, *data]
    return not pts or np.min(np.linalg.norm(np.asarray(pts) - u, axis=1)) > min_dist


def propose_batch(problem, evaluations, ensemble, options: SaoOptions, rng, size: int) -> tuple[np.ndarray, list[str]]:
    """Next batch on the unit box, with a tag naming where each point came from."""
    dim = problem.dim
    data_u = _scaled(problem, np.array([e.x for e in evaluations]))
    objective = np.array([e.objective for e in evaluations])
    feasible = np.array([e.feasible for e in evaluations])
    order = np.argsort(np.where(feasible, objective, objective + 1e12))
    seeds = data_u[order]
    surrogate = _SurrogateObjective(problem, ensemble)
    chosen, tags = [], []

    def add(u, tag):
        if len(chosen) < size and _far_enough(u, chosen, data_u):
            chosen.append(u)
            tags.append(tag)

    add(_de_minimum(lambda U: surrogate.mean_and_spread(U)[0], dim, rng, options, seeds), "surrogate-optimum")
    if options.kappa > 0:
        def lcb(U):
            mean, spread = surrogate.mean_and_spread(U)
            return mean - options.kappa * spread

        add(_de_minimum(lcb, dim, rng, options, seeds), "confidence-bound")
    best = data_u[order[0]]
    cloud = np.clip(best + rng.normal(0.0, options.local_radius, (200, dim)), 0.0, 1.0)
    cloud_mean = surrogate.mean_and_spread(cloud)[0]
    for j in np.argsort(cloud_mean):
        if sum(t == "local" for t in tags) >= options.local_points:
            break
        add(cloud[j], "local")
    candidates = qmc.LatinHypercube(d=dim, seed=rng).random(400)
    spread = surrogate.mean_and_spread(candidates)[1]
    for j in np.argsort(-spread):
        if len(chosen) >= size:
            break
        add(candidates[j], "disagreement")
    while len(chosen) < size:  # only when everything above collided with the data
        add(rng.random(dim), "random")
    return np.array(chosen), tags


def run_sao(evaluator: Evaluator, seed: int, options: SaoOptions | None = None, timings: dict | None = None) -> None:
    """Spend the evaluator's budget on approximated optimization.

    The method keeps its own list of what it has seen, in the order it asked, so that a resumed
    run (answered from the database) replays exactly the decisions of the interrupted one.
    """
    options = options or SaoOptions()
    problem = evaluator.problem
    rng = np.random.default_rng(seed)
    n_init = min(evaluator.budget, max(options.min_initial, int(options.initial_fraction * evaluator.budget)))
    U0 = initial_design(problem.dim, n_init, options, rng)
    timings = timings if timings is not None else {}
    timings.setdefault("surrogate_s", [])
    timings.setdefault("simulate_s", [])
    seen: dict[int, object] = {}

    def ask(U, tags):
        for ev in evaluator.evaluate(_unscaled(problem, U), tag=tags):
            seen.setdefault(ev.seq, ev)

    try:
        start = time.perf_counter()
        for k in range(0, len(U0), options.batch_size):
            ask(U0[k : k + options.batch_size], "initial")
        timings["initial_s"] = time.perf_counter() - start
        ensemble = MLPEnsemble(options.surrogate, seed=seed)
        round_index = 0
        while len(seen) < evaluator.budget:
            start = time.perf_counter()
            evaluations = list(seen.values())
            X = _scaled(problem, np.array([e.x for e in evaluations]))
            ensemble.fit(X, _responses(problem, evaluations))
            size = min(options.batch_size, evaluator.budget - len(seen))
            U, tags = propose_batch(problem, evaluations, ensemble, options, np.random.default_rng([seed, round_index]), size)
            mid = time.perf_counter()
            ask(U, [f"round-{round_index}:{t}" for t in tags])
            timings["surrogate_s"].append(mid - start)
            timings["simulate_s"].append(time.perf_counter() - mid)
            round_index += 1
    except BudgetExhausted:
        return
