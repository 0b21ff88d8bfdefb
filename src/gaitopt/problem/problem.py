"""The constrained gait problem (Eq. 10-16) and the black-box wrapper for plain functions.

Constraints with the paper's sign slip fixed (DESIGN.md section 6), units mm and deg:

    v1 = max(|X_f| - 20 mm, 0)         walk straight: lateral deviation
    v2 = max(|R_f| - 5 deg, 0)         walk straight: yaw
    v3 = max(Y_min - Y_f, 0)           stay upright: CoM height at the end
    v4 = |N - 240|                     the simulation completed every sample
    P  = v1 + v2 + v3 + v4  (+ v5 = max(slip - max_slip, 0) when a slip limit is set)
    F  = -Z_f + gamma * P,  gamma = 1000, minimised.

Y_min: the paper's 243 mm is a fall threshold for its own model, whose standing CoM it does not
give. gaitopt keeps it as a drop: its first model stood with its CoM at 268.1 mm, so the paper's
bound allowed a drop of COM_DROP_LIMIT_MM = 25.1 mm from standing, and Y_min is each walk's own
standing CoM height (row 0 of its trajectory) less that drop. A heavier or lighter link in a
perturbed walk moves the standing CoM, and Y_min with it.

A `Problem` knows its bounds and turns a design vector into F plus every metric. Its
`evaluate` runs wherever the executor sends it (a worker process, a Dask worker): the walk
simulator is built once per process and reused.
"""

from __future__ import annotations

import dataclasses
import math
import time
import traceback
from dataclasses import dataclass, field, replace

import numpy as np

from ..gait.space import PAPER_SPACE, GaitSpace
from ..robot.model import robot_params
from ..robot.parameters import ServoParams
from ..simulation.metrics import walk_metrics
from ..simulation.perturbations import draw_perturbations
from ..simulation.rollout import WalkSimulator
from ..simulation.settings import FULL_SAMPLES, SimSettings
from .defaults import DEFAULT_BOUNDS

GAMMA = 1000.0
LATERAL_LIMIT_MM = 20.0
YAW_LIMIT_DEG = 5.0
#: The paper's bound on the final CoM height, mm (a fall threshold for its own model).
COM_HEIGHT_MIN_MM = 243.0
#: The drop from standing that the paper's bound allowed on gaitopt's first model, mm (see above).
COM_DROP_LIMIT_MM = 268.1 - COM_HEIGHT_MIN_MM
#: Responses the surrogate models for the gait problem, in this order.
GAIT_RESPONSES = ("forward_mm", "lateral_mm", "yaw_deg", "com_height_mm", "completion")


def violations(lateral_mm, yaw_deg, com_height_mm, samples, slip_mm=0.0, max_slip_mm=None,
               com_height_min_mm=COM_HEIGHT_MIN_MM) -> np.ndarray:
    """Constraint violations v1..v4 (and v5 for slip), >= 0; arrays broadcast. Units mm, deg, samples."""
    v = [
        np.maximum(np.abs(lateral_mm) - LATERAL_LIMIT_MM, 0.0),
        np.maximum(np.abs(yaw_deg) - YAW_LIMIT_DEG, 0.0),
        np.maximum(np.asarray(com_height_min_mm, dtype=float) - np.asarray(com_height_mm, dtype=float), 0.0),
        np.abs(FULL_SAMPLES - np.asarray(samples, dtype=float)),
    ]
    if max_slip_mm is not None:
        v.append(np.maximum(np.asarray(slip_mm, dtype=float) - max_slip_mm, 0.0))
    return np.stack(np.broadcast_arrays(*v), axis=-1)


def com_height_min_mm(standing_com_height_mm):
    """Y_min of Eq. 13 for a robot whose CoM stands at this height, mm (see the module docstring)."""
    return np.asarray(standing_com_height_mm, dtype=float) - COM_DROP_LIMIT_MM


def penalised_objective(forward_mm, penalty, gamma: float = GAMMA):
    """Eq. 16: F = -Z_f + gamma * P."""
    return -np.asarray(forward_mm, dtype=float) + gamma * np.asarray(penalty, dtype=float)


class Problem:
    """A box-bounded minimisation problem evaluated one design vector at a time."""

    #: Names of the responses a surrogate should model (empty: model the objective itself).
    responses: tuple[str, ...] = ()
    #: Walks (simulations) one evaluation costs: K for robust scoring, else 1.
    walks_per_evaluation: int = 1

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

    def evaluate_batch(self, xs, nthread: int = 1) -> list[dict]:
        """Outcomes of several designs, in order, as `evaluate_task` gives them; `nthread` may share the work."""
        return [evaluate_task(self, x) for x in xs]

    def warm_up(self) -> None:
        """Prepare this process for evaluations (build models); nothing by default."""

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


def simulator_for(foot: str, settings: SimSettings, servo: ServoParams | None = None,
                  space: GaitSpace = PAPER_SPACE) -> WalkSimulator:
    """The walk simulator of this process for (foot, settings, servo model, gait space), built on first use."""
    servo = servo or ServoParams()
    key = (foot, settings, servo, space)
    if key not in _SIMULATORS:
        _SIMULATORS[key] = WalkSimulator(foot, settings, replace(robot_params(foot), servo=servo), space=space)
    return _SIMULATORS[key]


@dataclass(frozen=True)
class GaitProblem(Problem):
    """Eq. 10-16 on the KHR-3HV: 16 gait coefficients (deg), F = -Z_f + gamma * P.

    The problem owns what a walk is: the foot, the physics (`settings`), the servo model and the
    design space (`space`, gait.space: the paper's 16 coefficients, or widened by clearance terms,
    the cycle and gyro gains). Every walk of its designs, in the search, `verify`, the report, the
    video and the export, is built from it (`simulator`, `with_settings`).
    """

    foot: str = "toed"
    settings: SimSettings = field(default_factory=SimSettings)
    #: What a design vector expresses (gait.space).
    space: GaitSpace = field(default_factory=lambda: PAPER_SPACE)
    lower: tuple = tuple(float(v) for v in DEFAULT_BOUNDS[:, 0])
    upper: tuple = tuple(float(v) for v in DEFAULT_BOUNDS[:, 1])
    gamma: float = GAMMA
    #: Optional slip constraint, mm (None: off).
    max_slip_mm: float | None = None
    #: The servo model (an identified one from `gaitopt sysid`, or the datasheet defaults).
    servo: ServoParams = field(default_factory=ServoParams)
    responses: tuple = GAIT_RESPONSES

    def __post_init__(self):
        if isinstance(self.space, dict):  # a stored run's space
            object.__setattr__(self, "space", GaitSpace(**self.space))
        # A widened gait space with the paper's 16 bounds: its extras take their defaults.
        space = self.space
        if len(self.lower) == len(DEFAULT_BOUNDS) < space.dim:
            extra = space.extra_bounds()
            object.__setattr__(self, "lower", tuple(self.lower) + tuple(float(v) for v in extra[:, 0]))
            object.__setattr__(self, "upper", tuple(self.upper) + tuple(float(v) for v in extra[:, 1]))
        if len(self.lower) != space.dim or len(self.upper) != space.dim:
            raise ValueError(f"bounds: {len(self.lower)} pairs for the {space.dim} variables of {space.describe()}")

    @property
    def bounds(self) -> np.ndarray:
        return np.column_stack([self.lower, self.upper])

    @property
    def names(self) -> tuple[str, ...]:
        """The design variables (space.names)."""
        return self.space.names

    def prior_designs(self, X: np.ndarray) -> np.ndarray:
        """Sole-flat versions of designs X: ankle pitch coefficients = knee - hip (clipped to the bounds).

        With the sole parallel to the pelvis far more gaits stay upright (DESIGN.md section 7),
        while the search itself keeps every design variable free.
        """
        return np.clip(self.space.sole_flat(X), self.lower, self.upper)

    def simulator(self) -> WalkSimulator:
        """This process's simulator for the problem's foot, settings, servo model and design space."""
        return simulator_for(self.foot, self.settings, self.servo, self.space)

    def single_walk(self) -> "GaitProblem":
        """This problem scored on one walk at a time (a robust problem's per-walk constraints)."""
        return GaitProblem(**{f.name: getattr(self, f.name) for f in dataclasses.fields(GaitProblem)})

    def with_settings(self, settings: SimSettings) -> "GaitProblem":
        """The same problem (foot, servo, space, constraints) walked under other physics."""
        return replace(self, settings=settings)

    def describe(self) -> str:
        """One line naming the physics and, when widened, the design space."""
        text = self.settings.describe()
        return text if self.space.is_paper else f"{text}; gait space {self.space.describe()}"

    def penalty(self, metrics: dict) -> float:
        """P of Eq. 15 (fixed signs) from a walk's metrics; Y_min from the walk's own standing CoM."""
        v = violations(metrics["lateral_mm"], metrics["yaw_deg"], metrics["com_height_mm"], metrics["samples"],
                       metrics.get("slip_mm", 0.0), self.max_slip_mm,
                       com_height_min_mm(metrics["start_com_height_mm"]))
        return float(v.sum())

    def score(self, metrics: dict) -> dict:
        """A walk's metrics with completion (N / 240), penalty, objective F and feasible added."""
        penalty = self.penalty(metrics)
        return {**metrics, "completion": metrics["samples"] / FULL_SAMPLES, "penalty": penalty,
                "objective": float(penalised_objective(metrics["forward_mm"], penalty, self.gamma)),
                "feasible": penalty == 0.0}

    def score_walks(self, trajectories) -> list[dict]:
        """Measure and score walks (simulation.Trajectory), in order."""
        return [self.score(walk_metrics(t)) for t in trajectories]

    def warm_up(self) -> None:
        self.simulator()

    def evaluate(self, x: np.ndarray) -> dict:
        return self.evaluate_batch([x])[0]

    def evaluate_batch(self, xs, nthread: int = 1) -> list[dict]:
        """Every walk of every design in one batched rollout on `nthread` threads, in order.

        If the batch raises, each design is evaluated alone, so one bad design is a recorded
        failure and the rest still count.
        """
        start = time.perf_counter()
        try:
            runs = self.score_walks(self.simulator().walk_batch([np.asarray(x, dtype=float) for x in xs],
                                                                nthread=nthread))
        except Exception:  # noqa: BLE001 - find the design at fault: each alone, failures recorded
            if len(xs) == 1:
                raise
            return [evaluate_task(self, x) for x in xs]
        share = (time.perf_counter() - start) / max(len(xs), 1)
        return [{**r, "walks": 1, "status": "ok", "wall_s": share} for r in runs]

    def objective_from_responses(self, responses: np.ndarray) -> np.ndarray:
        r = np.asarray(responses, dtype=float)
        forward, lateral, yaw, height, completion = (r[:, k] for k in range(5))
        com_min = com_height_min_mm(self.simulator().standing_com_height_mm)
        v = violations(lateral, yaw, height, np.clip(completion, 0.0, 1.0) * FULL_SAMPLES, com_height_min_mm=com_min)
        return penalised_objective(forward, v.sum(axis=1), self.gamma)

    def key(self) -> dict:
        return {"kind": "gait", "foot": self.foot, "settings": dataclasses.asdict(self.settings),
                "space": dataclasses.asdict(self.space),
                "lower": list(self.lower), "upper": list(self.upper), "gamma": self.gamma,
                "max_slip_mm": self.max_slip_mm, "servo": dataclasses.asdict(self.servo)}


def robust_score(penalties, forwards_mm, walks: int, quantile: float, chance: float) -> dict:
    """The robust score of one design from its walks (pure; walks not run count as its first walk).

    penalties, forwards_mm: the P and Z_f of the walks that were run, nominal first. A racing
    candidate whose nominal walk was infeasible has one; the walks it skipped are taken to be as
    bad as that one. Chance constraint: the m = ceil(chance * walks) smallest penalties must be 0;
    its penalty is their mean (0 exactly when at least m of the walks are feasible, and the
    nominal P when every walk is). Objective: F = -quantile(Z_f) + GAMMA * P_chance.
    """
    p = np.asarray(penalties, dtype=float)
    z = np.asarray(forwards_mm, dtype=float)
    full = np.concatenate([p, np.full(walks - len(p), p[0])])
    m = max(1, math.ceil(chance * walks - 1e-9))
    chance_penalty = float(np.sort(full)[:m].mean())
    forward_q = float(np.quantile(z, quantile, method="inverted_cdf")) if len(z) else 0.0
    return {"forward_q_mm": forward_q, "chance_penalty": chance_penalty,
            "feasible_rate": float(np.mean(full == 0.0)), "walks": int(len(p)),
            "objective": float(penalised_objective(forward_q, chance_penalty)), "feasible": chance_penalty == 0.0}


#: Responses the surrogate models for the robust problem: it predicts the robust score itself.
ROBUST_RESPONSES = ("forward_q_mm", "chance_penalty")


@dataclass(frozen=True)
class RobustGaitProblem(GaitProblem):
    """The default problem of `gaitopt optimize`: a low quantile of Z_f over K walks, under a chance constraint.

    Each candidate is walked K times under common random numbers: the nominal walk first, then
    K - 1 perturbations drawn once from `perturbation_seed` (simulation.perturbations' distribution,
    the one `gaitopt verify` uses) and shared by every candidate and every resume. Score
    (`robust_score`): maximise the `quantile` of Z_f over the walks subject to the constraints
    (Eq. 11-14, plus slip <= max_slip_ratio * Z_f per walk) holding in at least `chance` of them.

    Racing: a candidate whose nominal walk is infeasible is not walked further (it cannot be
    feasible in all but the 20 % of walks that chance allows without wasting the budget on it);
    metrics["walks"] says how many walks it cost, and the budget counts exactly those.
    """

    walks_per_evaluation: int = 5
    quantile: float = 0.2
    chance: float = 0.8
    #: Per-walk slip limit as a share of that walk's forward distance (None: off).
    max_slip_ratio: float | None = None
    perturbation_seed: int = 2024
    responses: tuple = ROBUST_RESPONSES

    def perturbations(self) -> list:
        """The K - 1 perturbations of every candidate's walks after the nominal one."""
        model = self.simulator().model
        return draw_perturbations(self.walks_per_evaluation - 1, model.nbody, model.nu, self.perturbation_seed)

    def penalty(self, metrics: dict) -> float:
        p = super().penalty(metrics)
        if self.max_slip_ratio is not None:
            p += max(metrics["slip_mm"] - self.max_slip_ratio * max(metrics["forward_mm"], 0.0), 0.0)
        return float(p)

    def evaluate_batch(self, xs, nthread: int = 1) -> list[dict]:
        """Nominal walks of every design in one batch, then the perturbed walks of those still feasible."""
        start = time.perf_counter()
        xs = [np.asarray(x, dtype=float) for x in xs]
        sim = self.simulator()
        try:
            nominal = self.score_walks(sim.walk_batch(xs, nthread=nthread))
            racing = [i for i, r in enumerate(nominal) if r["feasible"]]
            perturbations = self.perturbations()
            designs = [xs[i] for i in racing for _ in perturbations]
            perturbed = self.score_walks(sim.walk_batch(designs, nthread=nthread,
                                                        perturbations=perturbations * len(racing)))
        except Exception:  # noqa: BLE001 - find the design at fault: each alone, failures recorded
            if len(xs) == 1:
                raise
            return [evaluate_task(self, x) for x in xs]
        share = (time.perf_counter() - start) / max(len(xs), 1)
        k = len(perturbations)
        out = []
        for i, r in enumerate(nominal):
            runs = [r]
            if i in racing:
                j = racing.index(i)
                runs += perturbed[j * k : (j + 1) * k]
            score = robust_score([w["penalty"] for w in runs], [w["forward_mm"] for w in runs],
                                 self.walks_per_evaluation, self.quantile, self.chance)
            out.append({**r, "nominal_objective": r["objective"], "nominal_feasible": r["feasible"],
                        "nominal_penalty": r["penalty"], **score,
                        "penalty": score["chance_penalty"], "status": "ok", "wall_s": share,
                        "walk_forward_mm": [w["forward_mm"] for w in runs],
                        "walk_feasible": [w["feasible"] for w in runs]})
        return out

    def objective_from_responses(self, responses: np.ndarray) -> np.ndarray:
        r = np.asarray(responses, dtype=float)
        return penalised_objective(r[:, 0], np.maximum(r[:, 1], 0.0), self.gamma)

    def key(self) -> dict:
        return {**super().key(), "walks_per_evaluation": self.walks_per_evaluation, "robust_quantile": self.quantile,
                "chance": self.chance, "max_slip_ratio": self.max_slip_ratio,
                "perturbation_seed": self.perturbation_seed}


def evaluate_task(problem: Problem, x) -> dict:
    """Worker entry point: evaluate x; a Python error becomes a recorded failure, not a crash."""
    start = time.perf_counter()
    try:
        out = problem.evaluate(np.asarray(x, dtype=float))
        out["status"] = "ok"
    except Exception as exc:  # noqa: BLE001 - any failure of one simulation is recorded, the run goes on
        out = {"status": "failed", "objective": float("inf"), "feasible": False,
               "error": f"{type(exc).__name__}: {exc}\n{traceback.format_exc(limit=3)}"}
    out["wall_s"] = time.perf_counter() - start
    return out
