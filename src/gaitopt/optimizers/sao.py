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

import json
import pickle
import time
from dataclasses import dataclass, field

import numpy as np
import sklearn
from scipy.optimize import differential_evolution
from scipy.stats import qmc

from ..problem import ranking
from .evaluator import BudgetExhausted, Evaluator
from .initial import (INITIAL_FRACTION, MIN_INITIAL, PRIOR_FRACTION, PRIOR_SCALE, from_unit, initial_size,
                      planned_evaluations, to_unit)
from .initial import initial_design as _initial_design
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


#: The ways of picking the local points (`SaoOptions.local_choice`).
LOCAL_CHOICES = ("lcb", "thompson", "ei")


@dataclass(frozen=True)
class SaoOptions:
    """Settings of the approximated optimization; defaults chosen by benchmarks/sample_efficiency.py.

    The ablation of sao (benchmarks/sample_efficiency.py) switches off one part at a time:
    `trust_region=False` (searches and local steps over the whole box, no adaptive box),
    `local_points=0` (no local perturbations of the best design: their slots go to exploration),
    `kappa=0` (no lower confidence bound: no such point, local points ranked by the mean) and
    `surrogate.n_models=1` (a single network: no ensemble, hence no spread to explore by).
    """

    #: Initial design size as a fraction of the budget (at least `min_initial`).
    initial_fraction: float = INITIAL_FRACTION
    min_initial: int = MIN_INITIAL
    #: Fraction of the initial design drawn in a box shrunk around the centre of the bounds (the
    #: problem's prior designs; none when the run's prior is off).
    near_centre_fraction: float = PRIOR_FRACTION
    #: Size of that box as a fraction of the full range (amplitudes near zero, offsets near the crouch).
    near_centre_scale: float = PRIOR_SCALE
    #: Simulations per round.
    batch_size: int = 8
    #: Points per round from local perturbations of the best design.
    local_points: int = 5
    #: Points per round where the ensemble disagrees most (pure exploration; rarely feasible here).
    explore_points: int = 0
    #: Trust region around the best design: initial, smallest and largest side (fraction of range).
    trust_initial: float = 0.2
    trust_min: float = 0.0125
    trust_max: float = 0.8
    #: Adapt a trust region around the best design; False: the bounded searches cover the whole box
    #: and local steps keep the scale `trust_initial`.
    trust_region: bool = True
    #: Exploration weight of the lower confidence bound.
    kappa: float = 1.0
    #: How the local points are picked from the perturbations of the best design: "lcb", the best
    #: by the lower confidence bound (by the mean when kappa is 0); "thompson", one ensemble member
    #: after another, each point the best of the cloud by that member alone (Thompson sampling over
    #: the ensemble: the points spread where the members disagree on where the optimum is); "ei",
    #: the best by expected improvement with the constraints over the ensemble
    #: (`expected_improvement`), ties (no member predicts a gain) broken by the confidence bound.
    local_choice: str = "lcb"
    #: Least distance between two local points of one round (unit box), as a fraction of the trust
    #: region's side. 0: none (the default), and the best by the score sit close together (0.09 of
    #: the unit box apart in the median, a stored paper-objective run, seed 2). Above 0, a point of
    #: the cloud that near a local point already chosen is passed over for the next best, so the
    #: round's local points spread out (a batch chosen for diversity); slots it leaves empty are
    #: filled as before, without the spacing.
    local_spacing: float = 0.0
    #: Refit the ensemble once at least this many evaluations have come in since its last fit (1:
    #: every round; a round of a racing run keeps its `batch_size` to the end of the budget, see
    #: `round_size`, so this is every `refit_every / batch_size` rounds there too).
    refit_every: int = 1
    de_popsize: int = 8
    de_maxiter: int = 40
    surrogate: SurrogateOptions = field(default_factory=SurrogateOptions)


def initial_design(problem, n: int, options: SaoOptions, seed, prior: bool = True) -> np.ndarray:
    """Unit-box initial design: the prior designs (an LHS around the centre, see initial.py), then an LHS over the box."""
    near, full = _initial_design(problem, n, seed, prior, options.near_centre_fraction, options.near_centre_scale)
    return np.vstack([near, full])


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


def _de_minimum(fun, lower, upper, rng, options: SaoOptions, seeds: np.ndarray) -> np.ndarray:
    """Minimum of a vectorised function on the box [lower, upper] (unit-box coordinates) by scipy DE.

    Part of the initial population is the best designs seen so far that lie inside the box.
    """
    dim = len(lower)
    pop = options.de_popsize * dim
    init = lower + qmc.LatinHypercube(d=dim, seed=rng).random(pop) * (upper - lower)
    inside = seeds[np.all((seeds >= lower) & (seeds <= upper), axis=1)]
    k = min(len(inside), pop // 3)
    init[:k] = inside[:k]
    result = differential_evolution(
        lambda U: fun(U.T), list(zip(lower, upper)), init=init, maxiter=options.de_maxiter, vectorized=True,
        updating="deferred", polish=False, tol=1e-8, rng=rng, mutation=(0.5, 1.0), recombination=0.9,
    )
    return np.clip(result.x, lower, upper)


def expected_improvement(members: np.ndarray, incumbent: float) -> np.ndarray:
    """(n,) expected improvement on `incumbent` of F as the ensemble predicts it (pure).

    `members`: (n_models, n) F predicted by each member (lower is better), taken as draws of the
    posterior. The result is the members' mean of max(0, incumbent - F_k). F = -Z_f + gamma * P
    (Eq. 16) carries the constraints' penalty P (Eq. 15), so a member that predicts a violation
    predicts no gain: the mean is the expected improvement with the constraints, their probability
    counted by the members.
    """
    return np.maximum(incumbent - np.asarray(members, dtype=float), 0.0).mean(axis=0)


def _far_enough(u, chosen, data, min_dist=1e-3) -> bool:
    pts = [*chosen, *data]
    return not pts or np.min(np.linalg.norm(np.asarray(pts) - u, axis=1)) > min_dist


def _perturb_subsets(centre, length, n, rng) -> np.ndarray:
    """n candidates around `centre`: each perturbs a random subset of coordinates (about 4 of them)
    by a normal step of scale `length` / 2, the DYCORS way of searching locally in many dimensions."""
    dim = len(centre)
    prob = min(1.0, 4.0 / dim)
    mask = rng.random((n, dim)) < prob
    mask[np.arange(n), rng.integers(0, dim, n)] = True  # at least one coordinate moves
    steps = rng.normal(0.0, length / 2.0, (n, dim)) * mask
    return np.clip(centre + steps, 0.0, 1.0)


def propose_batch(problem, evaluations, ensemble, options: SaoOptions, rng, size: int,
                  trust_length: float) -> tuple[np.ndarray, list[str]]:
    """Next batch on the unit box, with a tag naming where each point came from.

    In order: the surrogate's global optimum; its optimum and its lower confidence bound inside
    the trust region (a box of side `trust_length` around the best design); the surrogate's
    best of many local perturbations of the best design; then the point of most disagreement.
    """
    dim = problem.dim
    data_u = to_unit(problem, np.array([e.x for e in evaluations]))
    order = sorted(range(len(evaluations)), key=lambda i: ranking.key_of(evaluations[i]))
    seeds = data_u[order]
    best = seeds[0]
    surrogate = _SurrogateObjective(problem, ensemble)
    chosen, tags = [], []
    zero, one = np.zeros(dim), np.ones(dim)
    if options.trust_region:
        lo = np.clip(best - trust_length / 2, 0.0, 1.0)
        hi = np.clip(best + trust_length / 2, 0.0, 1.0)
    else:
        lo, hi = zero, one

    def add(u, tag):
        if len(chosen) < size and _far_enough(u, chosen, data_u):
            chosen.append(u)
            tags.append(tag)

    def mean(U):
        return surrogate.mean_and_spread(U)[0]

    def lcb(U):
        m, spread = surrogate.mean_and_spread(U)
        return m - options.kappa * spread

    add(_de_minimum(mean, zero, one, rng, options, seeds), "surrogate-optimum")
    add(_de_minimum(mean, lo, hi, rng, options, seeds), "trust-region")
    if options.kappa > 0:
        add(_de_minimum(lcb, lo, hi, rng, options, seeds), "confidence-bound")
    cloud = _perturb_subsets(best, trust_length, 500, rng)
    members = surrogate.members(cloud)
    cloud_score = members.mean(axis=0) - options.kappa * members.std(axis=0)  # lcb; the mean at kappa 0
    if options.local_choice == "thompson":
        queues = [iter(np.argsort(members[k])) for k in rng.permutation(len(members))]
    elif options.local_choice == "ei":
        incumbent = float(np.min(mean(data_u)))  # the best the ensemble's mean gives a walked design
        queues = [iter(np.lexsort((cloud_score, -expected_improvement(members, incumbent))))]
    else:
        queues = [iter(np.argsort(cloud_score))]
    n_local, turn, local = 0, 0, []
    spacing = options.local_spacing * trust_length
    while n_local < options.local_points and len(chosen) < size - options.explore_points and queues:
        queue = queues[turn % len(queues)]
        j = next(queue, None)
        if j is None:
            queues.remove(queue)
            continue
        if spacing > 0 and not _far_enough(cloud[j], local, (), spacing):
            continue
        before = len(chosen)
        add(cloud[j], "local")
        if len(chosen) > before:
            local.append(cloud[j])
            n_local += 1
            turn += 1
    candidates = qmc.LatinHypercube(d=dim, seed=rng).random(400)
    spread = surrogate.mean_and_spread(candidates)[1]
    for j in np.argsort(-spread):
        if len(chosen) >= size:
            break
        add(candidates[j], "disagreement")
    for j in np.argsort(cloud_score):  # slots left when points collided with the data
        if len(chosen) >= size:
            break
        add(cloud[j], "local")
    while len(chosen) < size:  # only when everything above collided with the data
        add(rng.random(dim), "random")
    return np.array(chosen), tags


def next_trust_length(length: float, improved: bool, successes: int, failures: int, options: SaoOptions):
    """Trust-region update: double after 2 improving rounds, halve after 3 without; restart when tiny."""
    successes, failures = (successes + 1, 0) if improved else (0, failures + 1)
    if successes >= 2:
        length, successes = min(2.0 * length, options.trust_max), 0
    elif failures >= 3:
        length, failures = length / 2.0, 0
        if length < options.trust_min:
            length = options.trust_initial
    return length, successes, failures


def _best_key(evaluations) -> tuple:
    """The rank key (ranking.rank_key) of the best of evaluations, ignoring when it was proposed."""
    best = ranking.best(evaluations)
    return (True, True, 0.0) if best is None else ranking.key_of(best)[:3]


def round_size(evaluator: Evaluator, walks_left: int, batch_size: int) -> int:
    """Candidates of the next round when `walks_left` walks are left: 0 ends the run.

    `batch_size` while a candidate fits at its full cost K (the evaluator admits as many at a time
    as the walks pay for in full, and the rest as a racing problem's walks come back: no smaller
    round, no refit for it); at most the candidates the walks pay for at the least a candidate
    costs (K, or a racing problem's first stage). Below K walks, the one last round: as many
    candidates as the walks pay for at the cost of their first stage (0 for a problem that does not
    race in stages), which spends the budget to the walk. With K = 1: min(batch_size, walks_left).
    """
    least = evaluator.first_stage_walks or evaluator.walks_per_evaluation
    if walks_left >= evaluator.walks_per_evaluation:
        return min(batch_size, walks_left // least)
    return evaluator.admits(walks_left)


#: The name sao's state is saved under in the run database (`RunDatabase.save_state`), and its format.
STATE_NAME = "sao"
STATE_FORMAT = 1


def _state_key(problem, options: SaoOptions, seed, prior: bool, budget_walks: int, n_init: int) -> str:
    """What a saved state must have been saved under to stand in for replaying the rounds before it:
    the same method settings, seed, prior, budget and problem (`Problem.key`), and the same numpy
    and scikit-learn (whose networks it holds)."""
    return json.dumps({"format": STATE_FORMAT, "options": repr(options), "seed": seed, "prior": bool(prior),
                       "budget_walks": int(budget_walks), "n_init": int(n_init), "dim": int(problem.dim),
                       "problem": problem.key(), "numpy": np.__version__, "sklearn": sklearn.__version__},
                      default=str)


def _save_state(evaluator: Evaluator, key: str, state: dict) -> None:
    """Save sao's state at the start of a round into the run's database (none without one)."""
    if evaluator.store is not None:
        evaluator.store.save_state(STATE_NAME, pickle.dumps({"key": key, **state}, protocol=pickle.HIGHEST_PROTOCOL))


def _load_state(evaluator: Evaluator, key: str) -> dict | None:
    """The state this run saved last, if it was saved under `key` and every evaluation it had seen
    is stored finished; else None, and the rounds are replayed from the stored evaluations. The
    pickle is read only from the run's own database, by a resume of that run."""
    blob = evaluator.store.load_state(STATE_NAME) if evaluator.store is not None else None
    if blob is None:
        return None
    try:
        state = pickle.loads(blob)
    except Exception:  # written by another version of the classes it holds: replay instead
        return None
    by_seq = {e.seq: e for e in evaluator.evaluations()}
    if state.get("key") != key or not all(seq in by_seq for seq in state["seen"]):
        return None
    return {**state, "seen": {seq: by_seq[seq] for seq in state["seen"]}}


def run_sao(evaluator: Evaluator, seed: int, options: SaoOptions | None = None, timings: dict | None = None,
            prior: bool = True) -> None:
    """Spend the evaluator's budget on approximated optimization.

    `prior`: start from the problem's prior designs (initial.py); off, from a blind LHS. The
    method keeps its own list of what it has seen, in the order it asked, so that a resumed run
    (answered from the database) replays exactly the decisions of the interrupted one.
    """
    options = options or SaoOptions()
    problem = evaluator.problem
    n_init = initial_size(planned_evaluations(evaluator), options.initial_fraction, options.min_initial)
    U0 = initial_design(problem, n_init, options, seed, prior)
    timings = timings if timings is not None else {}
    for name in ("surrogate_s", "fit_s", "propose_s", "simulate_s"):
        timings.setdefault(name, [])
    seen: dict[int, object] = {}

    def ask(U, tags):
        for ev in evaluator.evaluate(from_unit(problem, U), tag=tags):
            seen.setdefault(ev.seq, ev)

    try:
        start = time.perf_counter()
        for k in range(0, len(U0), options.batch_size):
            ask(U0[k : k + options.batch_size], "initial")
        timings["initial_s"] = time.perf_counter() - start
        ensemble = MLPEnsemble(options.surrogate, seed=seed)
        round_index = 0
        trust, successes, failures = options.trust_initial, 0, 0
        fitted_on = 0  # evaluations the ensemble was last fitted on
        key = _state_key(problem, options, seed, prior, evaluator.budget_walks, n_init)
        state = _load_state(evaluator, key)
        if state is not None:
            seen.clear()
            seen.update(state["seen"])
            ensemble, round_index, fitted_on = state["ensemble"], state["round_index"], state["fitted_on"]
            trust, successes, failures = state["trust"], state["successes"], state["failures"]
        timings["resumed_from_round"] = round_index
        while True:
            # The walks left at this point of the run, from what the method has seen (in a resumed
            # run, the store also holds the rows still to be replayed): rounds replay as they were.
            size = round_size(evaluator, evaluator.budget_walks - ranking.total_walks(e.metrics for e in seen.values()),
                              options.batch_size)
            if size <= 0:
                break
            best_before = _best_key(seen.values())
            start = time.perf_counter()
            evaluations = list(seen.values())
            if options.refit_every <= 1 or not fitted_on or len(evaluations) - fitted_on >= options.refit_every:
                X = to_unit(problem, np.array([e.x for e in evaluations]))
                ensemble.fit(X, _responses(problem, evaluations))
                fitted_on = len(evaluations)
            fitted = time.perf_counter()
            U, tags = propose_batch(problem, evaluations, ensemble, options, np.random.default_rng([seed, round_index]), size,
                                    trust)
            mid = time.perf_counter()
            ask(U, [f"round-{round_index}:{t}" for t in tags])
            if options.trust_region:
                trust, successes, failures = next_trust_length(trust, _best_key(seen.values()) < best_before,
                                                               successes, failures, options)
            timings["surrogate_s"].append(mid - start)
            timings["fit_s"].append(fitted - start)
            timings["propose_s"].append(mid - fitted)
            timings["simulate_s"].append(time.perf_counter() - mid)
            round_index += 1
            _save_state(evaluator, key, {"round_index": round_index, "trust": trust, "successes": successes,
                                         "failures": failures, "fitted_on": fitted_on, "ensemble": ensemble,
                                         "seen": list(seen)})
    except BudgetExhausted:
        return
