"""The constrained gait problem (Eq. 10-16) and the black-box wrapper for plain functions.

Constraints with the paper's sign slip fixed (DESIGN.md section 6), units mm and deg:

    v1 = max(|X_f| - 20 mm, 0)         walk straight: lateral deviation
    v2 = max(|R_f| - 5 deg, 0)         walk straight: yaw
    v3 = max(243 mm - Y_f, 0)          stay upright: CoM height at the end
    v4 = |N - 240|                     the simulation completed every sample
    P  = v1 + v2 + v3 + v4  (+ v5 = max(slip - max_slip, 0) when a slip limit is set)
    F  = -Z_f + gamma * P,  gamma = 1000, minimised.

A `Problem` knows its bounds and turns a design vector into F plus every metric. Its
`evaluate` runs wherever the executor sends it (a worker process, a Dask worker): the walk
simulator is built once per process and reused.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..gait.functions import PARAMETER_NAMES
from ..simulation.walk import FULL_SAMPLES, Perturbation, SimSettings
from .defaults import DEFAULT_BOUNDS

GAMMA = 1000.0
LATERAL_LIMIT_MM = 20.0
YAW_LIMIT_DEG = 5.0
COM_HEIGHT_MIN_MM = 243.0
#: Responses the surrogate models for the gait problem, in this order.
GAIT_RESPONSES = ("forward_mm", "lateral_mm", "yaw_deg", "com_height_mm", "completion")


def violations(lateral_mm, yaw_deg, com_height_mm, samples, slip_mm=0.0, max_slip_mm=None) -> np.ndarray:
    """Constraint violations v1..v4 (and v5 for slip), >= 0; arrays broadcast. Units mm, deg, samples."""
    v = [
        np.maximum(np.abs(lateral_mm) - LATERAL_LIMIT_MM, 0.0),
        np.maximum(np.abs(yaw_deg) - YAW_LIMIT_DEG, 0.0),
        np.maximum(COM_HEIGHT_MIN_MM - np.asarray(com_height_mm, dtype=float), 0.0),
        np.abs(FULL_SAMPLES - np.asarray(samples, dtype=float)),
    ]
    if max_slip_mm is not None:
        v.append(np.maximum(np.asarray(slip_mm, dtype=float) - max_slip_mm, 0.0))
    return np.stack(np.broadcast_arrays(*v), axis=-1)


def penalised_objective(forward_mm, penalty, gamma: float = GAMMA):
    """Eq. 16: F = -Z_f + gamma * P."""
    return -np.asarray(forward_mm, dtype=float) + gamma * np.asarray(penalty, dtype=float)


class Problem:
    """A box-bounded minimisation problem evaluated one design vector at a time."""

    #: Names of the responses a surrogate should model (empty: model the objective itself).
    responses: tuple[str, ...] = ()
    names: tuple[str, ...] = ()

    @property
    def bounds(self) -> np.ndarray:
        """(n, 2) array of [low, high] per design variable."""
        raise NotImplementedError

    @property
    def dim(self) -> int:
        """Number of design variables."""
        return len(self.bounds)

    def evaluate(self, x: np.ndarray) -> dict:
        """Metrics of x, with at least `objective` (float) and `feasible` (bool)."""
        raise NotImplementedError

    def objective_from_responses(self, responses: np.ndarray) -> np.ndarray:
        """F from predicted responses (m, len(responses)); only for problems with responses."""
        raise NotImplementedError

    def key(self) -> dict:
        """What identifies this problem in a run database (JSON-ready)."""
        return {"kind": type(self).__name__}


@dataclass
class FunctionProblem(Problem):
    """A plain callable f(x) -> float with box bounds: any black-box function."""

    function: object
    bounds_list: list = field(default_factory=list)

    def __post_init__(self):
        b = np.asarray(self.bounds_list, dtype=float)
        if b.ndim != 2 or b.shape[1] != 2 or not (b[:, 0] < b[:, 1]).all():
            raise ValueError("bounds: expected a list of (low, high) pairs with low < high")
        self._bounds = b
        self.names = tuple(f"x{i}" for i in range(len(b)))

    @property
    def bounds(self) -> np.ndarray:
        return self._bounds

    def evaluate(self, x: np.ndarray) -> dict:
        value = float(self.function(np.asarray(x, dtype=float)))
        return {"objective": value if math.isfinite(value) else float("inf"), "feasible": math.isfinite(value)}

    def key(self) -> dict:
        name = getattr(self.function, "__name__", type(self.function).__name__)
        return {"kind": "function", "function": name, "bounds": self._bounds.tolist()}


_SIMULATORS: dict = {}


def simulator_for(foot: str, settings: SimSettings):
    """The walk simulator of this process for (foot, settings), built on first use."""
    from ..simulation.walk import WalkSimulator

    key = (foot, settings)
    if key not in _SIMULATORS:
        _SIMULATORS[key] = WalkSimulator(foot, settings)
    return _SIMULATORS[key]


@dataclass(frozen=True)
class GaitProblem(Problem):
    """Eq. 10-16 on the KHR-3HV: 16 gait coefficients (deg), F = -Z_f + gamma * P."""

    foot: str = "toed"
    settings: SimSettings = field(default_factory=SimSettings)
    lower: tuple = tuple(float(v) for v in DEFAULT_BOUNDS[:, 0])
    upper: tuple = tuple(float(v) for v in DEFAULT_BOUNDS[:, 1])
    gamma: float = GAMMA
    #: Optional slip constraint, mm (None: off).
    max_slip_mm: float | None = None
    responses: tuple = GAIT_RESPONSES
    names: tuple = PARAMETER_NAMES

    @property
    def bounds(self) -> np.ndarray:
        return np.column_stack([self.lower, self.upper])

    def prior_designs(self, X: np.ndarray) -> np.ndarray:
        """Sole-flat versions of designs X: ankle pitch coefficients = knee - hip (clipped to the bounds).

        Used by `sao` for the near-centre part of its initial design: with the sole parallel to the
        pelvis far more gaits stay upright (DESIGN.md section 7), while the search itself keeps all
        16 variables of Eq. 10 free.
        """
        X = np.array(X, dtype=float, copy=True)
        X[:, 12:16] = X[:, 8:12] - X[:, 4:8]
        return np.clip(X, self.lower, self.upper)

    def penalty(self, metrics: dict) -> float:
        """P of Eq. 15 (fixed signs) from a walk's metrics."""
        v = violations(metrics["lateral_mm"], metrics["yaw_deg"], metrics["com_height_mm"], metrics["samples"],
                       metrics.get("slip_mm", 0.0), self.max_slip_mm)
        return float(v.sum())

    def score(self, metrics: dict) -> dict:
        """Add objective, penalty and feasible to a walk's metrics."""
        penalty = self.penalty(metrics)
        return {**metrics, "penalty": penalty, "objective": float(penalised_objective(metrics["forward_mm"], penalty, self.gamma)),
                "feasible": penalty == 0.0}

    def score_walk(self, result) -> dict:
        """A WalkResult's metrics with completion (N / 240), penalty, objective and feasible."""
        metrics = result.metrics()
        metrics["completion"] = metrics["samples"] / FULL_SAMPLES
        return self.score(metrics)

    def evaluate(self, x: np.ndarray, perturbation: Perturbation | None = None) -> dict:
        return self.score_walk(simulator_for(self.foot, self.settings).walk(np.asarray(x, dtype=float), perturbation))

    def objective_from_responses(self, responses: np.ndarray) -> np.ndarray:
        r = np.asarray(responses, dtype=float)
        forward, lateral, yaw, height, completion = (r[:, k] for k in range(5))
        v = violations(lateral, yaw, height, np.clip(completion, 0.0, 1.0) * FULL_SAMPLES)
        return penalised_objective(forward, v.sum(axis=1), self.gamma)

    def key(self) -> dict:
        return {"kind": "gait", "foot": self.foot, "settings": self.settings.__dict__, "lower": list(self.lower),
                "upper": list(self.upper), "gamma": self.gamma, "max_slip_mm": self.max_slip_mm}


@dataclass(frozen=True)
class RobustGaitProblem(GaitProblem):
    """Scores each candidate by a quantile (1.0: the worst) of F over K perturbed walks.

    The K perturbations (gaitopt.verify's ranges) are drawn once from `perturbation_seed` and
    shared by every candidate (common random numbers), so candidates are compared on equal
    terms and a run is reproducible. Each candidate costs K simulations of the budget.
    """

    k: int = 4
    quantile: float = 1.0
    perturbation_seed: int = 2024

    @property
    def simulations_per_evaluation(self) -> int:
        """Simulations one candidate costs."""
        return self.k

    def evaluate(self, x: np.ndarray, perturbation: Perturbation | None = None) -> dict:
        from ..verify import draw_perturbations, score_perturbed

        sim = simulator_for(self.foot, self.settings)
        perturbations = draw_perturbations(self.k, sim.model.nbody, self.perturbation_seed)
        results = sim.walk_batch([np.asarray(x, dtype=float)] * self.k, perturbations=perturbations)
        runs = [score_perturbed(self, sim, r) for r in results]
        objectives = np.array([r["objective"] for r in runs])
        target = np.quantile(objectives, self.quantile, method="inverted_cdf")
        chosen = runs[int(np.flatnonzero(objectives == target)[0])]
        return {**chosen, "robust_objectives": objectives.tolist(), "robust_feasible_rate": float(np.mean([r["feasible"] for r in runs]))}

    def key(self) -> dict:
        return {**super().key(), "robust_k": self.k, "robust_quantile": self.quantile, "perturbation_seed": self.perturbation_seed}


def evaluate_task(problem: Problem, x) -> dict:
    """Worker entry point: evaluate x; a Python error becomes a recorded failure, not a crash."""
    import time
    import traceback

    start = time.perf_counter()
    try:
        out = problem.evaluate(np.asarray(x, dtype=float))
        out["status"] = "ok"
    except Exception as exc:  # noqa: BLE001 - any failure of one simulation is recorded, the run goes on
        out = {"status": "failed", "objective": float("inf"), "feasible": False,
               "error": f"{type(exc).__name__}: {exc}\n{traceback.format_exc(limit=3)}"}
    out["wall_s"] = time.perf_counter() - start
    return out
