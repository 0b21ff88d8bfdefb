"""Optimizers on 16-D test functions with known optima; walks counted, determinism, memo, budget."""

from dataclasses import replace

import numpy as np
import pytest

import gaitopt
from gaitopt.optimizers import SaoOptions
from gaitopt.optimizers.surrogate import SurrogateOptions

DIM = 16
BOUNDS = [(-5.0, 5.0)] * DIM
#: Small surrogate settings: these tests check the method, not its tuned defaults.
FAST_SAO = SaoOptions(batch_size=8, de_maxiter=30, surrogate=SurrogateOptions(n_models=3, first_epochs=200, refit_epochs=40))


def sphere(x):
    """Minimum 0 at x = 1."""
    return float(np.sum((np.asarray(x) - 1.0) ** 2))


def rosenbrock(x):
    """Minimum 0 at x = 1."""
    x = np.asarray(x)
    return float(np.sum(100.0 * (x[1:] - x[:-1] ** 2) ** 2 + (1.0 - x[:-1]) ** 2))


def constrained_linear(x):
    """min sum(x) s.t. |x|^2 <= 4 (penalty 1000): optimum -8 at x_i = -0.5."""
    x = np.asarray(x)
    return float(np.sum(x) + 1000.0 * max(np.dot(x, x) - 4.0, 0.0))


# (function, method, budget, tolerance on f - f*) — tolerances are what each method reaches
# reliably at that budget in 16-D; the optimum is known exactly.
CASES = [
    (sphere, "cmaes", 1500, 1e-3),
    (sphere, "de", 3000, 1.5),
    (sphere, "sao", 300, 3.0),
    (rosenbrock, "cmaes", 3000, 20.0),
    (rosenbrock, "sao", 250, 400.0),
    (constrained_linear, "cmaes", 2000, 0.5),
    (constrained_linear, "sao", 250, 4.5),
    (constrained_linear, "de", 8000, 0.5),
    # sao with its local points by Thompson sampling over the ensemble: the same tolerances
    (sphere, "sao-thompson", 300, 3.0),
    (constrained_linear, "sao-thompson", 250, 4.5),
    # sao with a round's local points at least a trust-region side apart: the same tolerances
    (sphere, "sao-spaced", 300, 3.0),
    (constrained_linear, "sao-spaced", 250, 4.5),
    # sao with its local points by expected improvement with the constraints: the same tolerances
    (sphere, "sao-ei", 300, 3.0),
    (constrained_linear, "sao-ei", 250, 4.5),
    # sao with the cheaper fit (a refit every other round, 64-row steps at each fit): the same tolerances
    (sphere, "sao-lean", 300, 3.0),
    (constrained_linear, "sao-lean", 250, 4.5),
]
#: The cheaper fit on the test functions: their rounds are always full, so a refit every 2 rounds.
LEAN_SAO = replace(FAST_SAO, refit_every=2 * FAST_SAO.batch_size,
                   surrogate=replace(FAST_SAO.surrogate, minibatch_at_first_fit=False))


def _case(function, method, budget, tol):
    """One case; sao's variants on the sphere run in the slow tier (each variant's constrained case stays in the
    default one: it runs the same code and the constraint handling as well)."""
    slow = method.startswith("sao-") and function is sphere
    return pytest.param(function, method, budget, tol, id=f"{function.__name__}-{method}",
                        marks=[pytest.mark.slow] if slow else [])


@pytest.mark.parametrize("function,method,budget,tol", [_case(*c) for c in CASES])
def test_method_finds_known_optimum(function, method, budget, tol):
    optimum = -8.0 if function is constrained_linear else 0.0
    options = FAST_SAO if method == "sao" else None
    if method == "sao-thompson":
        method, options = "sao", replace(FAST_SAO, local_choice="thompson")
    if method == "sao-ei":
        method, options = "sao", replace(FAST_SAO, local_choice="ei")
    if method == "sao-lean":
        method, options = "sao", LEAN_SAO
    if method == "sao-spaced":
        method, options = "sao", replace(FAST_SAO, local_spacing=1.0)
    r = gaitopt.minimize(function, method=method, budget=budget, seed=1, bounds=BOUNDS, options=options)
    assert r.n_walks == budget == len(r.history)
    assert r.fun - optimum <= tol
    assert r.fun == pytest.approx(function(r.x))
    assert np.all(np.diff(r.history[np.isfinite(r.history)]) <= 0)  # history never gets worse


def test_random_search_beats_what_100_uniform_points_give_and_is_the_best_of_its_points():
    """Measured (2026-12, 16-D sphere on [-5, 5]): the best of 100 uniform points has median 66.7
    over 2000 seeds (p5 46.5, p95 83.1), so the old tolerance of 80 passed with 100 points; random
    search with 1000 has median 49.2 over 300 seeds (p95 59.4; 49.4 at seed 1). 60 is beaten by
    95 % of budget-1000 runs and by 28 % of 5000 draws of 100 points: a weak separation, since
    random search gains slowly with budget, so the test also asserts what random search is."""
    calls = []

    def recorded(x):
        calls.append(sphere(x))
        return calls[-1]

    r = gaitopt.minimize(recorded, method="random", budget=1000, seed=1, bounds=BOUNDS)
    assert r.n_walks == 1000 == len(calls) == len(r.history)
    assert r.fun <= 60.0
    assert r.fun == min(calls) == r.history[-1] == sphere(r.x)  # its best is the best point it evaluated
    first = calls[:100]
    calls.clear()
    short = gaitopt.minimize(recorded, method="random", budget=100, seed=1, bounds=BOUNDS)
    assert calls == first  # a larger budget extends a smaller one, so it can only improve
    assert short.fun == min(first) > r.fun


@pytest.mark.parametrize("function", [sphere, constrained_linear])
def test_sao_beats_random_at_equal_budget(function):
    budget = 200
    sao = gaitopt.minimize(function, method="sao", budget=budget, seed=3, bounds=BOUNDS, options=FAST_SAO)
    rnd = gaitopt.minimize(function, method="random", budget=budget, seed=3, bounds=BOUNDS)
    assert sao.fun < rnd.fun


@pytest.mark.parametrize("method", ["sao", "de", "cmaes", "random"])
def test_same_seed_same_result_different_seed_differs(method):
    options = FAST_SAO if method == "sao" else None
    kw = dict(method=method, budget=60, bounds=BOUNDS, options=options)
    a = gaitopt.minimize(sphere, seed=5, **kw)
    b = gaitopt.minimize(sphere, seed=5, **kw)
    c = gaitopt.minimize(sphere, seed=6, **kw)
    assert np.array_equal(a.x, b.x) and a.fun == b.fun and np.array_equal(a.history, b.history)
    assert not np.array_equal(a.x, c.x)


def test_plain_callable_needs_bounds():
    with pytest.raises(ValueError, match="bounds"):
        gaitopt.minimize(sphere, method="random", budget=5)


def test_unknown_method_and_bad_budget_are_refused():
    with pytest.raises(ValueError, match="method"):
        gaitopt.minimize(sphere, method="nelder", budget=5, bounds=BOUNDS)
    with pytest.raises(ValueError, match="budget"):
        gaitopt.minimize(sphere, method="random", budget=0, bounds=BOUNDS)


def test_memo_never_simulates_a_design_twice():
    calls = []

    def counted(x):
        calls.append(tuple(x))
        return sphere(x)

    from gaitopt.executors import SerialExecutor
    from gaitopt.optimizers import Evaluator
    from gaitopt.problem import FunctionProblem

    ev = Evaluator(FunctionProblem(counted, BOUNDS), budget=10, executor=SerialExecutor())
    x = np.full(DIM, 0.5)
    first = ev.evaluate([x, x, x + 1])
    again = ev.evaluate([x + 1, x])
    assert len(calls) == 2 and ev.n_evaluations == 2
    assert first[0].objective == again[1].objective


#: sao at its smallest: the ablation tests check which parts propose points, not how well.
TINY_SAO = SaoOptions(batch_size=8, de_maxiter=10, min_initial=16,
                      surrogate=SurrogateOptions(n_models=2, first_epochs=50, refit_epochs=10))


def _sao_tags(options, tmp_path, budget=32):
    from gaitopt.storage import RunDatabase

    directory = tmp_path / str(abs(hash(options)))
    directory.mkdir()
    with RunDatabase.in_directory(directory) as store:
        result = gaitopt.minimize(sphere, method="sao", budget=budget, seed=4, bounds=BOUNDS, options=options, store=store)
        rows = sorted(store.rows(), key=lambda r: r.seq)
    tags = [r.tag.split(":", 1)[-1] for r in rows if r.tag != "initial"]
    assert result.n_walks == budget and len(tags) == budget - TINY_SAO.min_initial
    return tags, np.array([r.x for r in rows])


def test_sao_ablation_switches_remove_their_part(tmp_path):
    full, X = _sao_tags(TINY_SAO, tmp_path)
    assert "local" in full and "confidence-bound" in full
    no_local, _ = _sao_tags(replace(TINY_SAO, local_points=0), tmp_path)
    assert "local" not in no_local and "disagreement" in no_local
    no_bound, _ = _sao_tags(replace(TINY_SAO, kappa=0.0), tmp_path)
    assert "confidence-bound" not in no_bound and "local" in no_bound
    _, X_single = _sao_tags(replace(TINY_SAO, surrogate=replace(TINY_SAO.surrogate, n_models=1)), tmp_path)
    n = TINY_SAO.min_initial  # same initial design, then the single network proposes other points
    assert np.array_equal(X_single[:n], X[:n]) and not np.allclose(X_single[n:], X[n:])
    thompson, X_thompson = _sao_tags(replace(TINY_SAO, local_choice="thompson"), tmp_path)
    assert "local" in thompson and np.array_equal(X_thompson[:n], X[:n]) and not np.allclose(X_thompson[n:], X[n:])


def test_sao_refits_once_refit_every_new_evaluations_are_in(monkeypatch):
    """With refit_every = 2 rounds of 8 the ensemble is fitted after the initial design and then every
    other round; with 1, every round. Counted on the real fit (wrapped, not replaced)."""
    from gaitopt.optimizers.surrogate import MLPEnsemble

    sizes = []
    real_fit = MLPEnsemble.fit

    def counted(self, X, Y):
        sizes.append(len(X))
        return real_fit(self, X, Y)

    monkeypatch.setattr(MLPEnsemble, "fit", counted)
    budget, n0 = 64, TINY_SAO.min_initial  # 16 initial designs, then 6 rounds of 8
    gaitopt.minimize(sphere, method="sao", budget=budget, seed=4, bounds=BOUNDS, options=TINY_SAO)
    assert sizes == list(range(n0, budget, 8))
    sizes.clear()
    every_other = replace(TINY_SAO, refit_every=16)
    gaitopt.minimize(sphere, method="sao", budget=budget, seed=4, bounds=BOUNDS, options=every_other)
    assert sizes == list(range(n0, budget, 16))


def _sphere_round(surrogate=TINY_SAO.surrogate):
    """What one sao round is proposed from: the 16-D sphere problem, 30 uniform designs walked on it,
    their unit-box coordinates, and an ensemble fitted to them."""
    from gaitopt.executors import SerialExecutor
    from gaitopt.optimizers import Evaluator, MLPEnsemble
    from gaitopt.optimizers.initial import to_unit
    from gaitopt.problem import FunctionProblem

    problem = FunctionProblem(sphere, BOUNDS)
    evaluator = Evaluator(problem, budget=30, executor=SerialExecutor())
    evaluations = evaluator.evaluate(np.random.default_rng(0).uniform(-5.0, 5.0, (30, DIM)))
    U = to_unit(problem, np.array([e.x for e in evaluations]))
    ensemble = MLPEnsemble(surrogate, seed=0).fit(U, np.array([[e.objective] for e in evaluations]))
    return problem, evaluations, U, ensemble


@pytest.mark.parametrize("trust_region", [True, False])
def test_sao_bounded_searches_stay_in_the_trust_region_only_when_it_is_on(trust_region):
    from gaitopt.optimizers.sao import propose_batch

    problem, evaluations, U, ensemble = _sphere_round()
    best = U[int(np.argmin([e.objective for e in evaluations]))]
    length = 0.02
    options = replace(TINY_SAO, trust_region=trust_region)
    points, tags = propose_batch(problem, evaluations, ensemble, options, np.random.default_rng(1), 8, length)
    bounded = [p for p, t in zip(points, tags) if t in ("trust-region", "confidence-bound")]
    inside = [bool(np.all(np.abs(p - best) <= length / 2 + 1e-12)) for p in bounded]
    assert bounded
    assert all(inside) if trust_region else not any(inside)


@pytest.mark.parametrize("choice", ["lcb", "thompson", "ei"])
def test_sao_local_spacing_keeps_a_rounds_local_points_that_far_apart(choice):
    """With local_spacing s, every two local points of a round are at least s trust-region sides apart
    (unit box); without it the best of the cloud sit closer together than that."""
    from gaitopt.optimizers.sao import propose_batch

    problem, evaluations, _, ensemble = _sphere_round()
    length = 0.2

    def closest_local_pair(spacing):
        options = replace(TINY_SAO, local_choice=choice, local_spacing=spacing)
        points, tags = propose_batch(problem, evaluations, ensemble, options, np.random.default_rng(1), 8, length)
        local = np.array([p for p, t in zip(points, tags) if t == "local"])
        assert len(local) == options.local_points
        D = np.linalg.norm(local[:, None] - local[None], axis=-1)
        return D[np.triu_indices(len(local), 1)].min()

    # 1.5 sides: about the median distance of two points of the cloud, so the spacing binds here
    assert closest_local_pair(0.0) < 1.5 * length <= closest_local_pair(1.5)


def test_expected_improvement_is_the_members_mean_gain_and_a_predicted_violation_gains_nothing():
    from gaitopt.optimizers.sao import expected_improvement

    incumbent = -100.0  # F = -Z_f: the best walked design went 100 mm
    members = np.array([[-110.0, -90.0, -100.0, -130.0],  # each column: one design, five members' F
                        [-110.0, -90.0, -100.0, 5000.0],  # 5000: this member predicts a violation
                        [-110.0, -90.0, -100.0, 5000.0],
                        [-110.0, -90.0, -100.0, 5000.0],
                        [-110.0, -90.0, -100.0, 5000.0]])
    gain = expected_improvement(members, incumbent)
    # 10 mm further by every member; worse by every member; no better; 30 mm further, feasible by one in 5
    assert gain == pytest.approx([10.0, 0.0, 0.0, 30.0 / 5])
    # the gain falls as the probability of a violation rises, at the same predicted distance
    risky = np.array([[-130.0] * (5 - k) + [5000.0] * k for k in range(5)]).T  # k of 5 members predict one
    assert np.all(np.diff(expected_improvement(risky, incumbent)) < 0)


def test_sao_local_points_by_expected_improvement_are_those_of_most_gain(monkeypatch):
    """With local_choice "ei", the round's local points are the best of its cloud by the ensemble's
    expected improvement on the best walked design, in that order, and not the confidence bound's best.
    The cloud is recorded from the real perturbation function (wrapped, not replaced)."""
    from gaitopt.optimizers import sao

    clouds = []
    real_perturb = sao._perturb_subsets
    monkeypatch.setattr(sao, "_perturb_subsets", lambda *a: clouds.append(real_perturb(*a)) or clouds[-1])
    # five members, as the default has: with two, the best five by either score are the same here
    options = replace(TINY_SAO, local_choice="ei", surrogate=replace(TINY_SAO.surrogate, n_models=5))
    problem, evaluations, U, ensemble = _sphere_round(options.surrogate)
    points, tags = sao.propose_batch(problem, evaluations, ensemble, options, np.random.default_rng(1), 8, 0.2)
    local = np.array([p for p, t in zip(points, tags) if t == "local"])
    surrogate = sao._SurrogateObjective(problem, ensemble)
    members = surrogate.members(clouds[0])
    gain = sao.expected_improvement(members, surrogate.mean_and_spread(U)[0].min())
    lcb = members.mean(axis=0) - options.kappa * members.std(axis=0)
    k = options.local_points
    assert len(local) == k and np.all(gain[np.argsort(-gain)[:k]] > 0)
    np.testing.assert_array_equal(local, clouds[0][np.argsort(-gain, kind="stable")[:k]])
    assert not np.array_equal(local, clouds[0][np.argsort(lcb)[:k]])


def test_a_given_prior_centre_is_the_first_design_as_given_and_the_default_one_as_mapped():
    """A gait given to start from (`prior_centre`, e.g. a found gait whose ankles are not sole-flat) is
    the first prior design exactly; the other prior designs are made sole-flat. The default centre
    stays mapped (the map returns the sole-flat default gait to rounding), so stored runs replay."""
    from gaitopt.config import RunConfig
    from gaitopt.gait.functions import PARAMETER_NAMES
    from gaitopt.gait.space import PAPER_SPACE
    from gaitopt.optimizers.initial import from_unit, prior_designs

    default = RunConfig(gait=PAPER_SPACE).problem("search")
    centre = default.prior_centre()
    assert not default.prior_centre_is_given
    first = from_unit(default, prior_designs(default, 37, seed=0))[0]
    assert np.allclose(first, default.prior_designs(centre[None, :])[0], atol=1e-9)
    found = centre.copy()
    found[PARAMETER_NAMES.index("a4")] += 3.0  # an ankle pitch term: the sole-flat map would undo it
    given = RunConfig(gait=PAPER_SPACE, prior_centre=tuple(found)).problem("search")
    assert given.prior_centre_is_given
    assert not np.allclose(given.prior_designs(found[None, :])[0], found)
    designs = from_unit(given, prior_designs(given, 37, seed=0))
    assert np.allclose(designs[0], found, atol=1e-9)
    rest = designs[1:]
    assert np.allclose(given.prior_designs(rest), rest, atol=1e-9)  # the others are sole-flat
