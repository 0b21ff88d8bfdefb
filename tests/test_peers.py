"""The peers (optuna-tpe, optuna-gp, nevergrad) as methods, and the prior designs offered to every method."""

import importlib.util
import sys

import numpy as np
import pytest

import gaitopt
from gaitopt.config import load_config
from gaitopt.errors import InputError
from gaitopt.optimizers import METHODS, NevergradOptions, OptunaTpeOptions, SaoOptions
from gaitopt.optimizers.initial import from_unit, prior_designs
from gaitopt.optimizers.surrogate import SurrogateOptions
from gaitopt.problem import FunctionProblem
from gaitopt.storage import RunDatabase

DIM = 16
BOUNDS = [(-5.0, 5.0)] * DIM
HAS_TORCH = importlib.util.find_spec("torch") is not None
NO_TORCH = pytest.mark.skipif(not HAS_TORCH,
                              reason="optuna-gp needs torch, which is not installed (pip install 'gaitopt[gp]')")
#: sao with a small surrogate: these tests check where methods start, not sao's tuned defaults.
FAST_SAO = SaoOptions(batch_size=8, de_maxiter=10, surrogate=SurrogateOptions(n_models=2, first_epochs=50, refit_epochs=10))


def sphere(x):
    """Minimum 0 at x = 1."""
    return float(np.sum((np.asarray(x) - 1.0) ** 2))


def constrained_linear(x):
    """min sum(x) s.t. |x|^2 <= 4 (penalty 1000): optimum -8 at x_i = -0.5."""
    x = np.asarray(x)
    return float(np.sum(x) + 1000.0 * max(np.dot(x, x) - 4.0, 0.0))


class PriorSphere(FunctionProblem):
    """The sphere with a prior: its prior designs have x0 = 1 and x1 = -1 exactly."""

    def prior_designs(self, X):
        X = np.array(X, dtype=float, copy=True)
        X[:, 0], X[:, 1] = 1.0, -1.0
        return X


class ConstrainedLinear(FunctionProblem):
    """constrained_linear with its violation reported as the penalty, as the gait problem does."""

    def evaluate(self, x):
        violation = max(float(np.dot(x, x)) - 4.0, 0.0)
        return {"objective": constrained_linear(x), "penalty": violation, "feasible": violation == 0.0}


def gp(case):
    return pytest.param(*case, marks=NO_TORCH)


# (function, method, budget, tolerance on f - f*): the tolerances of de and cmaes in
# test_optimizers.py (sphere 1.5 for de, 1e-3 for cmaes; constrained 0.5 for both). optuna-tpe does
# not reach 0.5 on the constrained problem within a budget a test can afford (2.4 at 1000 trials,
# seed 1; 4.7 and 5.8 at seeds 2 and 3): it is held to sao's 4.5 there. optuna-gp's GP costs seconds a
# trial past 100 trials, so it gets 150: on the constrained problem it ended at -2.34 (seed 1) and -2.77
# (seed 2), and is held to 6.5 there (a margin for another CPU's torch): f <= -1.5 needs a point in the
# feasible ball |x| <= 2 of a box of side 10, or within 0.007 of its |x|^2, since the penalty is 1000
# per unit of |x|^2 over 4.
CASES = [
    (sphere, "nevergrad", 1500, 1e-3),
    (constrained_linear, "nevergrad", 2000, 0.5),
    (sphere, "optuna-tpe", 1000, 1.5),
    (constrained_linear, "optuna-tpe", 1000, 4.5),
    gp((sphere, "optuna-gp", 150, 1.5)),
    gp((constrained_linear, "optuna-gp", 150, 6.5)),
]


def _id(case):
    values = case.values if hasattr(case, "values") else case
    return f"{values[0].__name__}-{values[1]}"


@pytest.mark.parametrize("function,method,budget,tol", CASES, ids=[_id(c) for c in CASES])
def test_peer_finds_known_optimum(function, method, budget, tol):
    optimum = -8.0 if function is constrained_linear else 0.0
    r = gaitopt.minimize(function, method=method, budget=budget, seed=1, bounds=BOUNDS)
    assert r.n_walks == budget == len(r.history)
    assert r.fun - optimum <= tol
    assert r.fun == pytest.approx(function(r.x))


@pytest.mark.parametrize("method", ["optuna-tpe", "nevergrad"])
def test_peer_same_seed_same_result_different_seed_differs(method):
    kw = dict(method=method, budget=40, bounds=BOUNDS)
    a = gaitopt.minimize(sphere, seed=5, **kw)
    b = gaitopt.minimize(sphere, seed=5, **kw)
    c = gaitopt.minimize(sphere, seed=6, **kw)
    assert np.array_equal(a.x, b.x) and np.array_equal(a.history, b.history)
    assert not np.array_equal(a.x, c.x)


def _store(directory):
    directory.mkdir(parents=True, exist_ok=True)
    return RunDatabase.in_directory(directory)


def _rows(problem, method, budget, seed, prior, tmp_path, options=None):
    with _store(tmp_path / f"{method}-{prior}") as store:
        gaitopt.minimize(problem, method=method, budget=budget, seed=seed, store=store, prior=prior, options=options)
        return sorted(store.rows(), key=lambda r: r.seq)


ALL_METHODS = [pytest.param(m, marks=NO_TORCH) if m == "optuna-gp" else m for m in METHODS]


@pytest.mark.parametrize("method", ALL_METHODS)
def test_every_method_starts_with_the_same_prior_designs_and_none_without_prior(method, tmp_path):
    problem = PriorSphere(sphere, BOUNDS)
    budget, seed = 20, 2
    expected = from_unit(problem, prior_designs(problem, budget, seed))
    assert len(expected) == 8  # 40 % of sao's initial design of 20
    options = FAST_SAO if method == "sao" else None
    X = np.array([r.x for r in _rows(problem, method, budget, seed, True, tmp_path, options)])
    assert len(X) == budget
    np.testing.assert_allclose(X[: len(expected)], expected, rtol=0, atol=1e-9)
    blind = np.array([r.x for r in _rows(problem, method, budget, seed, False, tmp_path, options)])
    assert len(blind) == budget
    assert not np.any(np.isclose(blind[:, 0], 1.0, rtol=0, atol=1e-9) & np.isclose(blind[:, 1], -1.0, rtol=0, atol=1e-9))


@pytest.mark.parametrize("method", ["cmaes", "nevergrad"])
def test_cmaes_and_nevergrad_start_at_the_best_prior_design_with_the_prior_spread(method, tmp_path):
    # nevergrad: not the designs NGOpt would ask without the prior, which a suggested prior gave
    problem = PriorSphere(sphere, BOUNDS)
    rows = _rows(problem, method, 20, 2, True, tmp_path)
    prior, population = rows[:8], np.array([r.x for r in rows[8:]])  # 8 prior designs, then 12 of the method's
    best = min(prior, key=lambda r: r.objective).x
    centre = np.zeros(DIM)
    mean = population.mean(axis=0)
    assert np.linalg.norm(mean - best) < 0.5 * np.linalg.norm(mean - centre)
    # step: the prior's spread (about 0.3 / sqrt(12) of the range), well below cma's sigma0 of 0.25 and
    # Nevergrad's 1/6 of the range
    assert np.median(population.std(axis=0)) / 10.0 < 0.15


def _interrupting(after):
    calls = []

    def function(x):
        calls.append(1)
        if len(calls) > after:
            raise KeyboardInterrupt  # not an Exception: the evaluator does not record it as a failure
        return sphere(x)

    function.__name__ = "sphere"  # the same problem key as the uninterrupted run
    return function


@pytest.mark.parametrize("method", ["optuna-tpe", "nevergrad", pytest.param("optuna-gp", marks=NO_TORCH)])
def test_peer_run_resumes_to_exactly_its_budget_with_the_same_designs(method, tmp_path):
    budget = 40
    with _store(tmp_path / "whole") as store:
        whole = gaitopt.minimize(sphere, method=method, budget=budget, seed=3, bounds=BOUNDS, store=store)
        reference = [r.x for r in sorted(store.rows(), key=lambda r: r.seq)]
    with _store(tmp_path / "cut") as store:
        with pytest.raises(KeyboardInterrupt):
            gaitopt.minimize(_interrupting(20), method=method, budget=budget, seed=3, bounds=BOUNDS, store=store)
        assert store.count("ok") == 16 and store.count("running") == 8  # two batches done, the third in flight
    with _store(tmp_path / "cut") as store:
        resumed = gaitopt.minimize(sphere, method=method, budget=budget, seed=3, bounds=BOUNDS, store=store)
        rows = sorted(store.rows(), key=lambda r: r.seq)
    assert len(rows) == budget == resumed.n_walks
    assert all(r.status == "ok" for r in rows)
    assert len({tuple(r.x) for r in rows}) == budget
    np.testing.assert_array_equal(np.array([r.x for r in rows]), np.array(reference))
    assert resumed.fun == whole.fun


def test_optuna_gets_each_penalty_as_its_constraint(monkeypatch, tmp_path):
    optuna = pytest.importorskip("optuna")
    told = []
    real = optuna.trial.Trial.set_constraint

    def spy(trial, key, value):
        told.append((trial.number, key, value))
        return real(trial, key, value)

    monkeypatch.setattr(optuna.trial.Trial, "set_constraint", spy)
    problem = ConstrainedLinear(constrained_linear, BOUNDS)
    rows = _rows(problem, "optuna-tpe", 24, 0, True, tmp_path)
    assert [t[0] for t in told] == list(range(24)) and {t[1] for t in told} == {"penalty"}
    np.testing.assert_array_equal([t[2] for t in told], [r.metrics["penalty"] for r in rows])
    assert any(t[2] > 0 for t in told)  # the box is mostly infeasible: the constraint is really used


def test_optuna_keeps_no_database_of_its_own(monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    gaitopt.minimize(sphere, method="optuna-tpe", budget=16, seed=0, bounds=BOUNDS)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("method,package", [("optuna-tpe", "optuna"), ("optuna-gp", "optuna"), ("nevergrad", "nevergrad"),
                                            ("optuna-gp", "torch")])
def test_missing_package_is_a_one_line_error_naming_it(method, package, monkeypatch):
    if package != "torch" or HAS_TORCH:
        monkeypatch.setitem(sys.modules, package, None)  # import fails as if it were not installed
    with pytest.raises(InputError) as info:
        gaitopt.minimize(sphere, method=method, budget=16, seed=0, bounds=BOUNDS)
    message = str(info.value)
    assert "\n" not in message and method in message and f"'{package}'" in message
    assert ("pip install 'gaitopt[gp]'" if package == "torch" else "pip install 'gaitopt[peers]'") in message


def test_config_selects_the_peer_options_and_the_prior():
    config = load_config(overrides={"method": "optuna-tpe", "prior": False, "optuna_tpe.batch_size": 4})
    assert config.method_options() == OptunaTpeOptions(batch_size=4) and config.prior is False
    assert load_config(overrides={"method": "nevergrad"}).method_options() == NevergradOptions()
    assert load_config().prior is True
    with pytest.raises(InputError, match="optuna_tpe.batch_size"):
        load_config(overrides={"optuna_tpe.batch_size": 0})


def test_unknown_nevergrad_optimizer_is_an_input_error():
    with pytest.raises(InputError, match="NoSuchOptimizer"):
        gaitopt.minimize(sphere, method="nevergrad", budget=8, bounds=BOUNDS,
                         options=NevergradOptions(optimizer="NoSuchOptimizer"))


class RacingPriorSphere(PriorSphere):
    """PriorSphere whose evaluations cost 2 walks, or 1 when x2 < 0 (as a racing problem stops early)."""

    walks_per_evaluation = 2

    def __init__(self, function, bounds_list, interrupt_after=None):
        super().__init__(function, bounds_list)
        self.interrupt_after, self.calls = interrupt_after, 0

    def evaluate(self, x):
        self.calls += 1
        if self.interrupt_after is not None and self.calls > self.interrupt_after:
            raise KeyboardInterrupt
        return {"objective": sphere(x), "feasible": True, "n_walks": 1 if x[2] < 0 else 2}


@pytest.mark.parametrize("method", ["nevergrad", "random"])
def test_racing_run_resumes_with_the_same_prior_and_designs(method, tmp_path):
    budget = 600  # simulations: 300 evaluations planned, an initial design of 30, 12 prior designs
    with _store(tmp_path / "whole") as store:
        gaitopt.minimize(RacingPriorSphere(sphere, BOUNDS), method=method, budget=budget, seed=1, store=store)
        reference = np.array([r.x for r in sorted(store.rows(), key=lambda r: r.seq)])
    with _store(tmp_path / "cut") as store:
        with pytest.raises(KeyboardInterrupt):
            gaitopt.minimize(RacingPriorSphere(sphere, BOUNDS, interrupt_after=200), method=method, budget=budget,
                             seed=1, store=store)
    with _store(tmp_path / "cut") as store:
        gaitopt.minimize(RacingPriorSphere(sphere, BOUNDS), method=method, budget=budget, seed=1, store=store)
        rows = sorted(store.rows(), key=lambda r: r.seq)
    X = np.array([r.x for r in rows])
    assert np.sum(np.isclose(X[:, 0], 1.0) & np.isclose(X[:, 1], -1.0)) == 12
    np.testing.assert_array_equal(X, reference)
    assert sum(r.metrics["n_walks"] for r in rows) <= budget


def test_nevergrad_runs_through_its_metamodel_budgets_and_restores_nevergrad():
    ng = pytest.importorskip("nevergrad")
    original = ng.optimization.optimizerlib.learn_on_k_best
    # 300 evaluations in 16-D: NGOpt's choice fits a metamodel, whose step numpy 2 breaks
    r = gaitopt.minimize(sphere, method="nevergrad", budget=300, seed=0, bounds=BOUNDS)
    assert r.n_walks == 300 and r.fun < sphere(np.zeros(DIM))  # better than the centre it starts from
    assert ng.optimization.optimizerlib.learn_on_k_best is original
