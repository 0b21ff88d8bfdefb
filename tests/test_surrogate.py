"""The MLP ensemble on a known smooth function: it fits, its spread says where it has no data, and
the same seed gives the same network.

Tolerances were measured on seeds 0-4 with these options (2 inputs, 200 points, 2026-12):
RMSE 0.006-0.020 against a response spread of 0.22-0.32 (a constant predictor: RMSE = spread);
ensemble spread 9.5-17x larger in the corner without data than at the data; refitting with data
in that corner cut its spread there 2.0-4.0x. Each bound below keeps at least a 1.3x margin.
"""

import numpy as np
import pytest

from gaitopt.optimizers.surrogate import MLPEnsemble, SurrogateOptions

OPTIONS = SurrogateOptions(n_models=5, hidden=(32, 32), first_epochs=300, refit_epochs=60)


def known(X):
    """Two smooth responses on the unit square."""
    return np.column_stack([np.sin(np.pi * X[:, 0]) + (X[:, 1] - 0.5) ** 2, X[:, 0] * X[:, 1]])


@pytest.fixture(scope="module")
def data():
    X = np.random.default_rng(0).uniform(0.0, 1.0, (200, 2))
    return X, known(X)


@pytest.fixture(scope="module")
def fitted(data):
    return MLPEnsemble(OPTIONS, seed=0).fit(*data)


@pytest.fixture(scope="module")
def half_fitted():
    """Trained only on the lower-left quarter [0, 0.5]^2."""
    X = np.random.default_rng(1).uniform(0.0, 0.5, (100, 2))
    return X, MLPEnsemble(OPTIONS, seed=1).fit(X, known(X))


def test_predict_gives_every_members_prediction_in_response_units(fitted):
    P = fitted.predict(np.full((7, 2), 0.5))
    assert P.shape == (OPTIONS.n_models, 7, 2)
    one = MLPEnsemble(SurrogateOptions(n_models=2, hidden=(8,), first_epochs=20), seed=0)
    X = np.random.default_rng(2).uniform(0, 1, (30, 2))
    assert one.fit(X, 1000.0 + known(X)[:, 0]).predict(X).shape == (2, 30, 1)  # 1-D responses: k = 1
    assert abs(one.predict(X).mean() - 1000.0) < 5.0  # de-standardised: back in the data's units


def test_fits_a_known_smooth_function_away_from_its_training_points(fitted):
    X = np.random.default_rng(100).uniform(0.0, 1.0, (500, 2))
    truth = known(X)
    rmse = np.sqrt(((fitted.predict(X).mean(axis=0) - truth) ** 2).mean(axis=0))
    assert (rmse < 0.03).all(), rmse
    assert (truth.std(axis=0) > 0.2).all()  # so a flat prediction would be 7x over the bound


def test_spread_is_larger_away_from_the_data_and_shrinks_where_data_is_added(half_fitted):
    X, model = half_fitted
    corner = np.random.default_rng(7).uniform(0.9, 1.0, (100, 2))
    near = model.predict(X).std(axis=0).mean()
    far = model.predict(corner).std(axis=0).mean()
    assert far > 5.0 * near, (near, far)
    more = np.vstack([X, np.random.default_rng(8).uniform(0.85, 1.0, (30, 2))])
    refitted = MLPEnsemble(OPTIONS, seed=1).fit(X, known(X)).fit(more, known(more))  # warm-started refit
    assert refitted.predict(corner).std(axis=0).mean() < far / 1.5


def test_predict_is_each_members_own_prediction_to_the_last_bit(data, fitted):
    """The ensemble's forward pass from the weights equals scikit-learn's predict exactly."""
    X = np.random.default_rng(3).random((40, data[0].shape[1]))
    ours = fitted.predict(X)
    for k, member in enumerate(fitted._members):
        theirs = member.predict(X)
        theirs = theirs[:, None] if theirs.ndim == 1 else theirs
        assert np.array_equal(ours[k], theirs * fitted._scale + fitted._mean)


def test_same_seed_same_prediction_other_seed_differs(data, fitted):
    X = np.random.default_rng(3).uniform(0.0, 1.0, (50, 2))
    again = MLPEnsemble(OPTIONS, seed=0).fit(*data)
    other = MLPEnsemble(OPTIONS, seed=5).fit(*data)
    assert np.array_equal(fitted.predict(X), again.predict(X))
    assert not np.array_equal(fitted.predict(X), other.predict(X))


def test_ctrl_c_during_training_is_passed_on_not_swallowed(monkeypatch):
    """scikit-learn's MLP catches KeyboardInterrupt inside its epochs and returns as if trained;
    the ensemble must raise it, or a Ctrl-C during a surrogate fit is lost and the run goes on."""
    from sklearn.neural_network import MLPRegressor

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt  # as the signal handler does, in the middle of an epoch

    monkeypatch.setattr(MLPRegressor, "_backprop", interrupted)
    X = np.random.default_rng(4).uniform(0.0, 1.0, (20, 2))
    with pytest.raises(KeyboardInterrupt):
        MLPEnsemble(SurrogateOptions(n_models=2, hidden=(8,), first_epochs=5), seed=0).fit(X, known(X))


@pytest.mark.parametrize("at_first_fit", [True, False])
def test_minibatch_is_fixed_at_the_first_fit_or_follows_the_data(at_first_fit):
    """The robust objective's 20-design initial design: its refits on 100 rows take 20-row steps when
    the minibatch is fixed at the first fit, and 64-row ones (the option's value) when it follows the data."""
    options = SurrogateOptions(n_models=2, hidden=(8,), first_epochs=5, refit_epochs=5, minibatch=64,
                               minibatch_at_first_fit=at_first_fit)
    X = np.random.default_rng(3).uniform(0.0, 1.0, (100, 2))
    ensemble = MLPEnsemble(options, seed=0).fit(X[:20], known(X[:20]))
    assert [m.batch_size for m in ensemble._members] == [20, 20]
    ensemble.fit(X, known(X))
    assert [m.batch_size for m in ensemble._members] == ([20, 20] if at_first_fit else [64, 64])
    assert np.all(np.isfinite(ensemble.predict(X)))
