"""The neural-network surrogate: an ensemble of small scikit-learn MLPs with fit and predict only.

Inputs are design vectors scaled to the unit box; outputs are standardised per response.
Members differ by seed and by a bootstrap resample of the data, so their disagreement is a
usable measure of where the surrogate does not know. After the first fit each member is
trained further from its previous weights (warm start), which keeps a round's refit cheap.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from sklearn.exceptions import ConvergenceWarning
from sklearn.neural_network import MLPRegressor
from threadpoolctl import ThreadpoolController

#: The BLAS libraries loaded with numpy, scipy and scikit-learn, found once: `threadpool_limits(1)`
#: scans the process's libraries on every call (3-14 ms here), which cost sao more than its predictions.
_THREADPOOLS = ThreadpoolController()


def one_blas_thread():
    """Context: one BLAS thread. The layers are tiny (threads only add overhead) and the fit and the
    predictions are then bit-reproducible whatever else the machine is doing."""
    return _THREADPOOLS.limit(limits=1)


#: The hidden layers' activation of every member (scikit-learn's default); `MLPEnsemble.predict`'s
#: forward pass computes it (np.maximum), so the two must change together.
_HIDDEN_ACTIVATION = "relu"


@dataclass(frozen=True)
class SurrogateOptions:
    """Size and training of the MLP ensemble."""

    n_models: int = 5
    hidden: tuple = (64, 64)
    #: L2 penalty of the weights.
    alpha: float = 1e-3
    #: Epochs of the first fit, and of each later warm-started refit. 30 refit epochs would halve
    #: sao's own time and did as well on the paper's objective (BENCHMARKS.md, "Optimizer benchmark
    #: at the search setting": the `sao-refit-30` ablation), but walked 90 mm where 60 walked 179 mm
    #: on the demo's seed of the robust default: 60 stays until the robust comparison decides.
    first_epochs: int = 400
    refit_epochs: int = 60
    learning_rate: float = 3e-3
    #: Rows per gradient step (Adam's minibatch), at most the rows at hand.
    minibatch: int = 64
    #: True: the minibatch is fixed at the first fit, min(minibatch, its rows), and kept. At 600 walks
    #: the robust objective plans 37 full-cost evaluations, so its initial design is 20 designs and
    #: every later refit takes 20-row steps: 3x the steps, and the fit's cost, of 64-row ones.
    #: False: min(minibatch, rows) at each fit. (True reproduces the runs made before this field.)
    minibatch_at_first_fit: bool = True


class MLPEnsemble:
    """Ensemble of MLP regressors on the unit box; `predict` gives every member's prediction."""

    def __init__(self, options: SurrogateOptions = SurrogateOptions(), seed: int = 0):
        self.options = options
        self.seed = seed
        self._members: list[MLPRegressor] = []
        self._mean = None
        self._scale = None
        self._fits = 0

    def fit(self, X: np.ndarray, Y: np.ndarray) -> "MLPEnsemble":
        """Train on X (n, d) in [0, 1] and responses Y (n, k)."""
        X = np.asarray(X, dtype=float)
        Y = np.asarray(Y, dtype=float)
        if Y.ndim == 1:
            Y = Y[:, None]
        if not self._members:
            self._mean = Y.mean(axis=0)
            self._scale = Y.std(axis=0) + 1e-9
        Z = (Y - self._mean) / self._scale
        o = self.options
        rng = np.random.default_rng([self.seed, self._fits])
        first = not self._members
        for k in range(o.n_models):
            if first:
                self._members.append(MLPRegressor(hidden_layer_sizes=o.hidden, activation=_HIDDEN_ACTIVATION,
                                                  alpha=o.alpha, learning_rate_init=o.learning_rate,
                                                  max_iter=o.first_epochs, random_state=self.seed * 1000 + k,
                                                  warm_start=True, batch_size=min(o.minibatch, len(X)), tol=0.0,
                                                  n_iter_no_change=10**6))
            else:
                self._members[k].max_iter = o.refit_epochs
                if not o.minibatch_at_first_fit:
                    self._members[k].batch_size = min(o.minibatch, len(X))
            rows = rng.integers(0, len(X), len(X)) if o.n_models > 1 else np.arange(len(X))
            with warnings.catch_warnings(), one_blas_thread():
                warnings.simplefilter("ignore", ConvergenceWarning)
                # scikit-learn catches Ctrl-C inside training, warns and returns as if done: the
                # interrupt would be lost and the run would go on. Make it an error, pass it on.
                warnings.filterwarnings("error", message="Training interrupted by user", category=UserWarning)
                try:
                    self._members[k].fit(X[rows], Z[rows] if Z.shape[1] > 1 else Z[rows, 0])
                except UserWarning:
                    raise KeyboardInterrupt from None
        self._fits += 1
        return self

    def predict(self, X: np.ndarray) -> np.ndarray:
        """Every member's prediction, (n_models, n, k), in response units.

        The forward pass of each fitted member from its weights (`coefs_`, `intercepts_`): relu
        hidden layers, identity output, as `MLPRegressor.predict` computes it, and equal to it to
        the last bit, without its per-call input checks (sao asks for about 130 small batches a round).
        """
        X = np.atleast_2d(np.asarray(X, dtype=float))
        preds = []
        with one_blas_thread():
            for member in self._members:
                z = X
                for i, (weights, bias) in enumerate(zip(member.coefs_, member.intercepts_)):
                    z = z @ weights
                    z += bias
                    if i < len(member.coefs_) - 1:
                        np.maximum(z, 0.0, out=z)
                preds.append(z * self._scale + self._mean)
        return np.stack(preds)
