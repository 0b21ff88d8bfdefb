"""Where every method starts: the initial design, and the problem's prior designs offered to all alike.

A problem may know where good designs lie: `problem.prior_designs(X)` maps designs (problem units)
to its own idea of them (the gait problem makes the sole parallel to the pelvis, DESIGN.md section 7).
The prior designs of a run are that map applied to a Latin hypercube in a box around the problem's
prior centre (`problem.prior_centre()`, problem units), the centre itself first; without one,
around the centre of the bounds (for the gait: the crouch pose with small amplitudes, which
stands). A centre the user gave (`problem.prior_centre_is_given`: a found gait to go on from, a
ZMP fit) is walked first exactly as given, not through the map: a found gait's ankles are part of
what makes it walk, and the sole-flat map would undo them. A problem that requires walking
centres its prior on a gait that steps. They are the first part of sao's initial design, and
every other method is handed the very same designs first:

- de: the first rows of its initial population;
- cmaes, nevergrad: simulated first; the best becomes the mean (nevergrad: the parametrization's
  start) and their spread the initial step;
- random: its first block;
- optuna-tpe, optuna-gp: their first trials (enqueued).

With `prior=False` no method gets them: every method starts blind, from its own initial design
over the whole box (Latin hypercubes for sao, de and random, Optuna's random trials, cmaes and
nevergrad at the box's centre). A problem without `prior_designs` offers none (sao then keeps
its near-centre Latin hypercube as part of its own initial design).

Designs move between problem units and the unit box [0, 1]^d with `to_unit` and `from_unit`.
"""

from __future__ import annotations

import numpy as np
from scipy.stats import qmc

#: sao's initial design: this fraction of the budget, at least MIN_INITIAL designs.
INITIAL_FRACTION = 0.1
MIN_INITIAL = 20
#: Share of the initial design that is prior designs.
PRIOR_FRACTION = 0.4
#: Side of the box around the centre where the prior designs are drawn, as a fraction of each range.
PRIOR_SCALE = 0.3


def to_unit(problem, X) -> np.ndarray:
    """Designs X (problem units, (n, d)) on the unit box (not clipped)."""
    b = problem.bounds
    return (np.asarray(X, dtype=float) - b[:, 0]) / (b[:, 1] - b[:, 0])


def from_unit(problem, U) -> np.ndarray:
    """Unit-box points U ((n, d), clipped to [0, 1]) in problem units."""
    b = problem.bounds
    return b[:, 0] + np.clip(U, 0.0, 1.0) * (b[:, 1] - b[:, 0])


def planned_evaluations(evaluator) -> int:
    """Evaluations the run's budget plans for at full cost (walks // walks per evaluation).

    Fixed for the whole run, resumes included: a racing problem makes evaluations cheaper as it
    goes, which raises `evaluator.evaluation_cap`, so start-of-run sizes (initial design, prior designs,
    a peer's planned budget) are taken from this instead.
    """
    walks = getattr(evaluator, "budget_walks", None)
    if walks is None:
        return int(evaluator.evaluation_cap)
    return int(walks) // int(getattr(evaluator, "walks_per_evaluation", 1))


def initial_size(budget: int, fraction: float = INITIAL_FRACTION, minimum: int = MIN_INITIAL) -> int:
    """Designs in sao's initial design for `budget` evaluations."""
    return min(int(budget), max(int(minimum), int(fraction * budget)))


def initial_design(problem, n: int, seed, prior: bool = True, prior_fraction: float = PRIOR_FRACTION,
                   prior_scale: float = PRIOR_SCALE) -> tuple[np.ndarray, np.ndarray]:
    """sao's initial design of n points on the unit box: (prior part, space-filling part).

    The prior part (round(n * prior_fraction) points, none when `prior` is off) is a Latin
    hypercube in a box of side `prior_scale` around the centre, mapped through the problem's
    `prior_designs` when it has one (all but a centre the user gave, which comes first as it is);
    the rest is a Latin hypercube over the whole box.
    """
    rng = np.random.default_rng(seed)
    dim = problem.dim
    n_prior = int(round(n * prior_fraction)) if prior else 0
    fill = qmc.LatinHypercube(d=dim, seed=rng).random(n - n_prior)
    if n_prior == 0:
        return np.empty((0, dim)), fill
    centre_of = getattr(problem, "prior_centre", None)
    centre = centre_of() if centre_of is not None else None
    centre_u = np.full(dim, 0.5) if centre is None else np.clip(to_unit(problem, centre), 0.0, 1.0)
    near = centre_u + (qmc.LatinHypercube(d=dim, seed=rng).random(n_prior) - 0.5) * prior_scale
    if centre is not None:
        near[0] = centre_u
    mapping = getattr(problem, "prior_designs", None)
    if mapping is not None:
        near = to_unit(problem, mapping(from_unit(problem, near)))
        if centre is not None and getattr(problem, "prior_centre_is_given", False):
            near[0] = centre_u
    return near, fill


def prior_designs(problem, budget: int, seed, prior: bool = True) -> np.ndarray:
    """The prior designs a method is offered first, on the unit box ((k, d); k = 0 without a prior).

    The same designs for every method at the same budget (evaluations) and seed: the prior part
    of sao's default initial design.
    """
    if not prior or getattr(problem, "prior_designs", None) is None:
        return np.empty((0, problem.dim))
    return initial_design(problem, initial_size(budget), seed, prior=True)[0]



def spread(U) -> float:
    """Typical spread of unit-box points U (n, d): the median over coordinates of their standard deviation."""
    return float(np.median(np.std(np.asarray(U, dtype=float), axis=0)))
