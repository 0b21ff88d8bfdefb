"""The constrained gait problem (Eq. 10-16) and the black-box wrapper for plain functions.

Constraints with the paper's sign slip fixed (DESIGN.md section 6), units mm and deg:

    v1 = max(|X_f| - 20 mm, 0)         walk straight: lateral deviation
    v2 = max(|R_f| - 5 deg, 0)         walk straight: yaw
    v3 = max(Y_min - Y_f, 0)           stay upright: CoM height at the end
    v4 = |N - 240|                     the simulation completed every sample
    P  = v1 + v2 + v3 + v4  (+ v5 = max(slip - max_slip, 0) when a slip limit is set)
    F  = -Z_f + gamma * P,  gamma = 1000, minimised.

Walking required (`WalkingConstraints`, the default problem's, table `[walking]`): a gait must
take steps, lift its feet and not slide; each shortfall is one more violation added to P, in its
own unit, so the search has a gradient towards walking:

    v_steps     = max(min_steps - steps, 0)                          landings, both feet
    v_air       = 100 * max(min_air_fraction - air_fraction, 0)      percentage points
    v_clearance = max(min_clearance_mm - clearance_mm, 0)            mm
    v_slip      = max(slip_mm - allowed_slip_mm, 0)                  mm
    allowed_slip_mm = max(max_slip_ratio Z, min(slip_per_step_mm steps, shuffle_slip_ratio Z)), Z = max(Z_f, 0)

Why the slip bound has a floor per step: a walk whose soles do not slide reads about 2 mm of
`slip_mm` a landing (placo's ZMP walk: 1.8-2.3 mm a step on floors of friction 0.4-1.0; standing
still 0.5 mm in 4.8 s), so Z_f / 3 alone failed short strides that slide that little (14 of the
demo gait's 41 slip failures under verify's draws slid 1.9-3.8 mm a step). 4 mm a landing is twice
the ZMP walk's reading; walking gaits slid at most 6.7 mm a step, shuffles at least 10.2. The cap,
2 Z_f / 3, keeps a shuffle (slip comparable to Z_f) infeasible however many steps it counts
(docs/benchmarks/slip.md, benchmarks/slip_per_step.py).

(metrics: simulation.metrics). The paper's problem (`--objective paper`) has none of them.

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

from ..errors import check_choice
from ..gait.space import HEADING_PRIOR_GAIN, HEADING_VARIABLES, PAPER_SPACE, GaitSpace, has_heading
from ..zmp.space import design_space
from ..robot.foot_design import DEFAULT_FOOT_START, FOOT_STARTS, FOOT_VARIABLE_NAMES
from ..robot.model import robot_params
from ..robot.parameters import ServoParams
from ..simulation.metrics import walk_metrics
from ..simulation.perturbations import PerturbationRanges, draw_perturbations
from ..simulation.rollout import WalkSimulator
from ..simulation.settings import FULL_SAMPLES, SimSettings
from .defaults import DEFAULT_BOUNDS, DEFAULT_GAIT

GAMMA = 1000.0
#: The paper's optimum (section 4, Adams): forward Z_f, mm; lateral X_f, mm; yaw R_f, deg.
PAPER_FORWARD_MM = 177.96
PAPER_LATERAL_MM = 0.044
PAPER_YAW_DEG = 1.203
LATERAL_LIMIT_MM = 20.0
YAW_LIMIT_DEG = 5.0
#: The paper's bound on the final CoM height, mm (a fall threshold for its own model).
COM_HEIGHT_MIN_MM = 243.0
#: The drop from standing that the paper's bound allowed on gaitopt's first model, mm (see above).
COM_DROP_LIMIT_MM = 268.1 - COM_HEIGHT_MIN_MM
#: The names of the constraints of one walk (`GaitProblem.constraint_violations`), with what each asks:
#: Eq. 11-14 (the paper's: the robot walks straight, stays up and completes the walk), the optional slip
#: limit (`max_slip_mm`), and walking required (`WalkingConstraints`).
PAPER_CONSTRAINTS = ("lateral", "yaw", "height", "samples")
SLIP_LIMIT_CONSTRAINT = "max_slip"
WALKING_CONSTRAINTS = ("steps", "air", "clearance", "slip")
CONSTRAINT_LABELS = {
    "lateral": "|X_f| <= 20 mm (Eq. 11)",
    "yaw": "|R_f| <= 5 deg (Eq. 12)",
    "height": "Y_f >= Y_min, upright at the end (Eq. 13)",
    "samples": "N = 240, no fall (Eq. 14)",
    "max_slip": "slip <= max_slip_mm",
    "steps": "at least min_steps landings",
    "air": "a foot in the air >= min_air_fraction of 0.3-3.3 s",
    "clearance": "swing clearance >= min_clearance_mm",
    "slip": "slip within its bound (Z_f / 3, or a few mm a step up to 2 Z_f / 3)",
}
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


@dataclass(frozen=True)
class WalkingConstraints:
    """What makes a walk a walk (see the module docstring); each bound in its own unit."""

    #: Landings (a foot back on the floor after at least 50 ms in the air), both feet, over the walk.
    min_steps: int = 5
    #: Share of the periodic part (0.3-3.3 s) in which a foot is off the floor.
    min_air_fraction: float = 0.5
    #: Median peak height of the swing foot's sole above the floor, mm.
    min_clearance_mm: float = 5.0
    #: Foot slip at most this share of the forward distance Z_f ...
    max_slip_ratio: float = 1.0 / 3.0
    #: ... or, when more, this much per landing, mm (0: no floor, the rule before 2026-12-23) ...
    slip_per_step_mm: float = 4.0
    #: ... but the floor never above this share of Z_f (a shuffle stays infeasible).
    shuffle_slip_ratio: float = 2.0 / 3.0

    def allowed_slip_mm(self, steps, forward_mm):
        """The slip a walk may have, mm (see the module docstring); arrays broadcast."""
        z = np.maximum(np.asarray(forward_mm, dtype=float), 0.0)
        floor = np.minimum(self.slip_per_step_mm * np.asarray(steps, dtype=float), self.shuffle_slip_ratio * z)
        return np.maximum(self.max_slip_ratio * z, floor)

    def violations(self, steps, air_fraction, clearance_mm, slip_mm, forward_mm) -> np.ndarray:
        """(v_steps, v_air, v_clearance, v_slip), >= 0; arrays broadcast (..., 4)."""
        v = [
            np.maximum(self.min_steps - np.asarray(steps, dtype=float), 0.0),
            100.0 * np.maximum(self.min_air_fraction - np.asarray(air_fraction, dtype=float), 0.0),
            np.maximum(self.min_clearance_mm - np.asarray(clearance_mm, dtype=float), 0.0),
            np.maximum(np.asarray(slip_mm, dtype=float) - self.allowed_slip_mm(steps, forward_mm), 0.0),
        ]
        return np.stack(np.broadcast_arrays(*v), axis=-1)


def com_height_min_mm(standing_com_height_mm):
    """Y_min of Eq. 13 for a robot whose CoM stands at this height, mm (see the module docstring)."""
    return np.asarray(standing_com_height_mm, dtype=float) - COM_DROP_LIMIT_MM


def paper_feasible(metrics: dict, standing_com_height_mm: float) -> bool:
    """Whether one walk's metrics meet the paper's constraints (Eq. 11-14: |X_f| <= 20 mm, |R_f| <= 5 deg,
    Y_f >= Y_min for a robot whose CoM stands at `standing_com_height_mm`, N = 240)."""
    v = violations(metrics["lateral_mm"], metrics["yaw_deg"], metrics["com_height_mm"], metrics["samples"],
                   com_height_min_mm=com_height_min_mm(standing_com_height_mm))
    return bool(np.sum(v) == 0.0)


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

    def for_batch(self, batch: int, incumbent: float) -> "Problem":
        """The problem that evaluates the candidates of batch number `batch`, where `incumbent` is the
        best feasible F before it (a robust problem draws that batch's perturbations and races
        against the incumbent); this problem itself by default."""
        return self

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
    #: Walking required (steps, time in the air, clearance, slip); None: the paper's Eq. 11-14 alone.
    walking: WalkingConstraints | None = None
    responses: tuple = GAIT_RESPONSES
    #: Where the prior designs are drawn (`prior_centre`), problem units; None: the problem's own
    #: centre. Not part of `key`: it changes where a method starts, never what a walk measures.
    prior_centre_x: tuple | None = None
    #: Where a co-design's own prior centre has the foot (robot.foot_design.FOOT_STARTS: "short",
    #: the 100 mm foot, or "paper"). Not part of `key`, like `prior_centre_x`.
    foot_start: str = DEFAULT_FOOT_START
    #: The hardware and environment error a robust score and `verify` draw from (config `[perturbations]`).
    perturbation_ranges: PerturbationRanges = field(default_factory=PerturbationRanges)

    def __post_init__(self):
        check_choice("foot_start", self.foot_start, FOOT_STARTS)
        if isinstance(self.space, dict):  # a stored run's space
            object.__setattr__(self, "space", design_space(self.space))
        if isinstance(self.walking, dict):
            object.__setattr__(self, "walking", WalkingConstraints(**self.walking))
        # Another space with the paper's 16 bounds: its coefficients keep them, its own variables take
        # their defaults (a widened Eq. 1 space's extras; every variable of a walk engine's).
        space = self.space
        if len(self.lower) == len(DEFAULT_BOUNDS) != space.dim:
            extra = space.extra_bounds()
            n = space.n_coefficients
            object.__setattr__(self, "lower", tuple(self.lower)[:n] + tuple(float(v) for v in extra[:, 0]))
            object.__setattr__(self, "upper", tuple(self.upper)[:n] + tuple(float(v) for v in extra[:, 1]))
        if len(self.lower) != space.dim or len(self.upper) != space.dim:
            raise ValueError(f"bounds: {len(self.lower)} pairs for the {space.dim} variables of {space.describe()}")
        if space.codesign == "foot" and self.foot != "toed":
            raise ValueError(f"codesign: the foot design is of the toed foot, not the {self.foot} one")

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

    def prior_centre(self) -> np.ndarray | None:
        """Where the prior designs are drawn (optimizers.initial), problem units: the documented
        default gait, which steps (9 steps, its feet in the air 59 % of the periodic part), when
        walking is required, with a co-designed foot at `foot_start` and heading hold's gain at
        gait.space.HEADING_PRIOR_GAIN; None (the centre of the bounds) otherwise. A given `prior_centre_x` (clipped into the bounds) comes before both."""
        if self.prior_centre_x is not None:
            return np.clip(np.asarray(self.prior_centre_x, dtype=float), self.lower, self.upper)
        if self.walking is None:
            return None
        centre = self.space.widen(DEFAULT_GAIT)
        if has_heading(self.space.stabilizer):
            centre[self.space.names.index(HEADING_VARIABLES[0][0])] = HEADING_PRIOR_GAIN
        if self.space.codesign == "foot":
            for name, value in zip(FOOT_VARIABLE_NAMES, FOOT_STARTS[self.foot_start]):
                centre[self.space.names.index(name)] = value
        return np.clip(centre, self.lower, self.upper)

    @property
    def prior_centre_is_given(self) -> bool:
        """Whether the prior centre is the user's (`prior_centre_x`): optimizers.initial then walks it
        first as given, not made sole-flat. The default gait is sole-flat already (the map returns it
        to within 1e-15 deg), and it stays mapped, so that stored runs replay the same designs."""
        return self.prior_centre_x is not None

    def simulator(self) -> WalkSimulator:
        """This process's simulator for the problem's foot, settings, servo model and design space."""
        return simulator_for(self.foot, self.settings, self.servo, self.space)

    def single_walk(self) -> "GaitProblem":
        """This problem scored on one walk at a time (a robust problem's per-walk constraints)."""
        return GaitProblem(**{f.name: getattr(self, f.name) for f in dataclasses.fields(GaitProblem)
                              if f.name != "responses"})

    def with_settings(self, settings: SimSettings) -> "GaitProblem":
        """The same problem (foot, servo, space, constraints) walked under other physics."""
        return replace(self, settings=settings)

    def describe(self) -> str:
        """One line naming the physics, the design space when widened, and the error drawn when not the stock one."""
        text = self.settings.describe()
        text = text if self.space.is_paper else f"{text}; {self.space.label} {self.space.describe()}"
        ranges = self.perturbation_ranges.describe()
        return f"{text}; {ranges}" if ranges else text

    def constraint_violations(self, metrics: dict) -> dict[str, float]:
        """Each constraint's violation in a walk (CONSTRAINTS names, each >= 0 in its own unit): Eq. 11-14,
        then the slip limit when set, then walking required when the problem has it; P is their sum."""
        v = violations(metrics["lateral_mm"], metrics["yaw_deg"], metrics["com_height_mm"], metrics["samples"],
                       metrics.get("slip_mm", 0.0), self.max_slip_mm,
                       com_height_min_mm(metrics["start_com_height_mm"]))
        out = dict(zip(PAPER_CONSTRAINTS + (SLIP_LIMIT_CONSTRAINT,), (float(a) for a in v)))
        if self.walking is not None:
            w = self.walking.violations(metrics["steps"], metrics["air_fraction"], metrics["clearance_mm"],
                                        metrics["slip_mm"], metrics["forward_mm"])
            out.update(zip(WALKING_CONSTRAINTS, (float(a) for a in w)))
        return out

    def penalty(self, metrics: dict) -> float:
        """P of Eq. 15 (fixed signs) from a walk's metrics; Y_min from the walk's own standing CoM."""
        return float(sum(self.constraint_violations(metrics).values()))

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
        return [{**r, "n_walks": 1, "status": "ok", "wall_s": share, **self.plan_cost(x)} for r, x in zip(runs, xs)]

    def plan_cost(self, x) -> dict:
        """{"plan_s": the walk engine's planning time of x, s} for a space that plans (zmp.space), else {}: the
        plan's cost beside the walk's (`wall_s` includes it the first time a process plans x)."""
        if not hasattr(self.space, "plan"):
            return {}
        try:
            return {"plan_s": float(self.space.plan(np.asarray(x, dtype=float), self.foot).plan_s)}
        except (ValueError, RuntimeError):  # not planned: the walk is a recorded failure already
            return {"plan_s": 0.0}

    def objective_from_responses(self, responses: np.ndarray) -> np.ndarray:
        r = np.asarray(responses, dtype=float)
        forward, lateral, yaw, height, completion = (r[:, k] for k in range(5))
        com_min = com_height_min_mm(self.simulator().standing_com_height_mm)
        v = violations(lateral, yaw, height, np.clip(completion, 0.0, 1.0) * FULL_SAMPLES, com_height_min_mm=com_min)
        return penalised_objective(forward, v.sum(axis=1), self.gamma)

    def key(self) -> dict:
        return {"kind": "gait", "foot": self.foot, "settings": dataclasses.asdict(self.settings),
                "space": self.space.as_dict(),
                "lower": list(self.lower), "upper": list(self.upper), "gamma": self.gamma,
                "max_slip_mm": self.max_slip_mm, "servo": dataclasses.asdict(self.servo),
                "walking": dataclasses.asdict(self.walking) if self.walking else None,
                # a field added later: stored runs' keys, all drawn at the default ranges, do not hold it
                **({"perturbation_ranges": dataclasses.asdict(self.perturbation_ranges)}
                   if not self.perturbation_ranges.is_stock() else {})}


#: How the walks a racing candidate did not run count in its chance constraint (`robust_score`).
SKIPPED_WALKS = ("nominal", "observed", "share")
#: The default since 2026-12-25: a stopped candidate's walks not run fail in the share its walks run
#: failed. "nominal" (the default before, which stored runs used) lets a candidate stopped after 4 of
#: 16 walks with 3 failures carry no chance penalty (BENCHMARKS.md, "Which design space holds").
DEFAULT_SKIPPED_WALKS = "share"
#: What the chance constraint's penalty measures (`robust_score`): "penalty", the mean P of the m
#: walks it looks at (the constraints' own units); "count", the same plus FAILED_WALK_COST for each of
#: them that failed (`failed_walk_weight`), so how many walks failed weighs beside by how much.
CHANCE_MEASURES = ("penalty", "count")
#: What each failed walk adds to the "count" measure, in the constraints' units: 10, so one failed
#: walk of the 13 a robust score looks at costs GAMMA * 10 / 13 = 770 mm of Z_f, more than any gait
#: walks, while a walk's P still counts in full (the search is still led towards feasibility by P).
#: A cost that stayed bounded in P was tried first and failed: see BENCHMARKS.md, "The robust objective".
FAILED_WALK_COST = 10.0


def failed_walk_weight(penalties):
    """What each walk counts in the "count" chance penalty (pure): P + FAILED_WALK_COST for a failed
    walk (P > 0), 0 for a feasible one; increasing in P, and unbounded like P."""
    p = np.asarray(penalties, dtype=float)
    return np.where(p > 0.0, p + FAILED_WALK_COST, 0.0)


def robust_score(penalties, forwards_mm, walks: int, quantile: float, chance: float,
                 skipped: str = DEFAULT_SKIPPED_WALKS, measure: str = "penalty") -> dict:
    """The robust score of one design from its walks (pure).

    penalties, forwards_mm: the P and Z_f of the walks that were run, nominal first. A racing
    candidate that was stopped has fewer than `walks`, and `skipped` says what its skipped walks
    count as: "nominal", as its nominal walk (feasible when that one is, however many of its
    perturbed walks failed); "observed", as its perturbed walks that were run, their penalties
    repeated in turn (so a candidate that failed 1 of its 3 perturbed walks counts 1 in 3 of the
    skipped ones as failed; with no perturbed walk run, as "nominal"); "share", as every walk that
    was run, the nominal one included, repeated in turn (so the skipped walks fail in the share the
    walks run failed: a failed nominal walk is a share of none, like a perturbed walk that failed).
    Chance constraint: the m = ceil(chance * walks) smallest penalties must be 0. Its penalty
    (`measure`): "penalty", their mean (0 exactly when at least m of the walks are feasible, and the
    nominal P when every walk is); "count", the mean of their `failed_walk_weight` (P plus
    FAILED_WALK_COST for each failed walk, so every failed walk costs at least FAILED_WALK_COST and
    how many walks failed weighs beside by how much).
    Objective: F = -quantile(Z_f) + GAMMA * P_chance, the quantile over the walks run.
    Feasible: the chance constraint holds and every one of the `walks` was run (either measure).
    """
    check_choice("skipped", skipped, SKIPPED_WALKS)
    check_choice("measure", measure, CHANCE_MEASURES)
    p = np.asarray(penalties, dtype=float)
    z = np.asarray(forwards_mm, dtype=float)
    left = walks - len(p)
    if skipped == "share":
        fill = np.resize(p, left)
    elif skipped == "observed" and len(p) > 1:
        fill = np.resize(p[1:], left)
    else:
        fill = np.full(left, p[0])
    full = np.concatenate([p, fill])
    m = max(1, math.ceil(chance * walks - 1e-9))
    looked_at = np.sort(full)[:m]
    chance_penalty = float((failed_walk_weight(looked_at) if measure == "count" else looked_at).mean())
    forward_q = float(np.quantile(z, quantile, method="inverted_cdf")) if len(z) else 0.0
    return {"forward_q_mm": forward_q, "chance_penalty": chance_penalty,
            "walks_feasible_share": float(np.mean(p == 0.0)) if len(p) else 0.0, "n_walks": int(len(p)),
            "objective": float(penalised_objective(forward_q, chance_penalty)),
            "feasible": chance_penalty == 0.0 and len(p) == walks}


def optimistic_objective(penalties, forwards_mm, walks: int, quantile: float, chance: float) -> float:
    """The best F a candidate could still reach: its walks not yet run feasible and at its largest Z_f."""
    p = np.asarray(penalties, dtype=float)
    z = np.asarray(forwards_mm, dtype=float)
    left = walks - len(p)
    return robust_score(np.concatenate([p, np.zeros(left)]), np.concatenate([z, np.full(left, z.max())]),
                        walks, quantile, chance)["objective"]


#: Responses the surrogate models for the robust problem: it predicts the robust score itself.
ROBUST_RESPONSES = ("forward_q_mm", "chance_penalty")
#: The key of the hold-out draws' stream: never a batch number, so no candidate was searched on them.
HOLDOUT_STREAM = 1


def stream_seed(perturbation_seed: int, *key: int) -> int:
    """A 32-bit seed of its own for each stream of draws (a batch's, the hold-out's) of a run."""
    return int(np.random.SeedSequence([int(perturbation_seed), *map(int, key)]).generate_state(1)[0])


@dataclass(frozen=True)
class RobustGaitProblem(GaitProblem):
    """The default problem of `gaitopt optimize`: a low quantile of Z_f over K walks, under a chance constraint.

    Each candidate is walked in stages (`stages`, cumulative walks, K = the last): the nominal walk
    first, then perturbations drawn from simulation.perturbations' distribution (the one `gaitopt
    verify` uses). Score (`robust_score`): maximise the `quantile` of Z_f over the K walks subject
    to the constraints (Eq. 11-14 and, when `walking` is set, walking required) holding in at
    least `chance` of them.

    Draws: the evaluator tells each batch its number (`for_batch`), and the batch's candidates share
    fresh draws of their own (common random numbers within a batch, new ones for every batch, so a
    search cannot fit them). Without a batch number (a problem used on its own), every candidate
    shares the draws of `perturbation_seed`.

    Racing in stages: a candidate goes on to the next stage only while it keeps up and can still
    beat the incumbent (the best feasible F of the batches before, `for_batch`): the chance
    constraint must hold on the walks it has run so far (after the nominal walk: that walk is
    feasible; after 4: at least ceil(0.8 * 4) = 4 of them), and its `optimistic_objective` (every
    walk still to run feasible, at its largest Z_f so far) must be below the incumbent's F. So a
    candidate that becomes the best has run all K walks, and every other one stops as soon as it
    falls behind or cannot win. metrics["n_walks"] says how many walks it cost, and the budget counts exactly those.
    """

    #: Cumulative walks per stage: 1 nominal, then up to 4, then up to 16 (K = 16).
    stages: tuple = (1, 4, 16)
    quantile: float = 0.2
    chance: float = 0.8
    perturbation_seed: int = 2024
    #: Fresh draws for every batch (False: every candidate of the run shares the draws of perturbation_seed).
    fresh_draws: bool = True
    #: The batch these candidates were admitted in (set by the evaluator); None: the run-wide draws.
    batch: int | None = None
    #: The F to beat (set by the evaluator): a candidate stops when it can no longer reach it.
    incumbent: float = math.inf
    responses: tuple = ROBUST_RESPONSES
    #: What a stopped candidate's walks not run count as in its score (`robust_score`'s `skipped`).
    skipped_walks: str = DEFAULT_SKIPPED_WALKS
    #: What the chance constraint's penalty measures (`robust_score`'s `measure`).
    chance_measure: str = "penalty"

    def __post_init__(self):
        super().__post_init__()
        stages = tuple(int(k) for k in self.stages)
        if not stages or stages[0] != 1 or any(b <= a for a, b in zip(stages, stages[1:])):
            raise ValueError(f"stages: {list(self.stages)} must start at 1 and grow (cumulative walks, e.g. 1 4 16)")
        check_choice("skipped_walks", self.skipped_walks, SKIPPED_WALKS)
        check_choice("chance_measure", self.chance_measure, CHANCE_MEASURES)
        object.__setattr__(self, "stages", stages)

    @property
    def walks_per_evaluation(self) -> int:
        """K: the walks of a candidate that runs every stage."""
        return self.stages[-1]

    def for_batch(self, batch: int, incumbent: float) -> "RobustGaitProblem":
        return replace(self, batch=int(batch) if self.fresh_draws else None, incumbent=float(incumbent))

    def perturbations(self) -> list:
        """The K - 1 perturbations of this batch's candidates after their nominal walk."""
        seed = self.perturbation_seed if self.batch is None else stream_seed(self.perturbation_seed, 0, self.batch)
        return self._draws(self.walks_per_evaluation - 1, seed)

    def holdout_perturbations(self, n: int) -> list:
        """n draws of a stream that no batch of the search uses (the final choice among the top candidates)."""
        return self._draws(n, stream_seed(self.perturbation_seed, HOLDOUT_STREAM))

    def _draws(self, n: int, seed: int) -> list:
        model = self.simulator().model
        return draw_perturbations(n, model.nbody, model.nu, seed, self.perturbation_ranges)

    def continues(self, walks: list[dict]) -> bool:
        """Whether a candidate with these walks (nominal first) goes on to its next stage: it keeps up
        (the chance constraint holds on the walks it has run) and can still beat the incumbent."""
        penalties, forwards = [w["penalty"] for w in walks], [w["forward_mm"] for w in walks]
        if not robust_score(penalties, forwards, len(walks), self.quantile, self.chance)["feasible"]:
            return False
        if not math.isfinite(self.incumbent):
            return True
        return optimistic_objective(penalties, forwards, self.walks_per_evaluation, self.quantile,
                                    self.chance) < self.incumbent

    def evaluate_batch(self, xs, nthread: int = 1) -> list[dict]:
        """Every candidate's nominal walk in one batch, then each stage's perturbed walks of those still racing."""
        start = time.perf_counter()
        xs = [np.asarray(x, dtype=float) for x in xs]
        sim = self.simulator()
        try:
            runs = [[r] for r in self.score_walks(sim.walk_batch(xs, nthread=nthread))]
            perturbations = self.perturbations()
            for done, end in zip(self.stages, self.stages[1:]):
                racing = [i for i, r in enumerate(runs) if len(r) == done and self.continues(r)]
                if not racing:
                    break
                stage = perturbations[done - 1 : end - 1]
                walked = self.score_walks(sim.walk_batch([xs[i] for i in racing for _ in stage], nthread=nthread,
                                                         perturbations=stage * len(racing)))
                for j, i in enumerate(racing):
                    runs[i] += walked[j * len(stage) : (j + 1) * len(stage)]
        except Exception:  # noqa: BLE001 - find the design at fault: each alone, failures recorded
            if len(xs) == 1:
                raise
            return [evaluate_task(self, x) for x in xs]
        share = (time.perf_counter() - start) / max(len(xs), 1)
        out = []
        for x, walks in zip(xs, runs):
            r = walks[0]
            score = robust_score([w["penalty"] for w in walks], [w["forward_mm"] for w in walks],
                                 self.walks_per_evaluation, self.quantile, self.chance, self.skipped_walks,
                                 self.chance_measure)
            out.append({**r, **self.plan_cost(x), "nominal_objective": r["objective"], "nominal_feasible": r["feasible"],
                        "nominal_penalty": r["penalty"], **score,
                        "penalty": score["chance_penalty"], "status": "ok", "wall_s": share,
                        "walk_forward_mm": [w["forward_mm"] for w in walks],
                        "walk_feasible": [w["feasible"] for w in walks],
                        "walk_slip_mm": [w["slip_mm"] for w in walks],
                        "walk_steps": [w["steps"] for w in walks]})
        return out

    def holdout_scores(self, xs, n_draws: int, nthread: int = 1, progress=None) -> list[dict]:
        """Robust scores of designs on `n_draws` hold-out draws plus the nominal walk (no racing), in order;
        `progress(done, total)`, if given, is called in walks as each design's walks finish."""
        xs = [np.asarray(x, dtype=float) for x in xs]
        draws = [None] + self.holdout_perturbations(n_draws)
        out = []
        for i, x in enumerate(xs):
            walks = self.score_walks(self.simulator().walk_batch([x] * len(draws), nthread=nthread,
                                                                 perturbations=draws))
            if progress is not None:
                progress((i + 1) * len(draws), len(xs) * len(draws))
            out.append({**robust_score([w["penalty"] for w in walks], [w["forward_mm"] for w in walks], len(draws),
                                       self.quantile, self.chance, measure=self.chance_measure),
                        "nominal": {k: v for k, v in walks[0].items() if isinstance(v, (int, float, bool, str))}})
        return out

    def objective_from_responses(self, responses: np.ndarray) -> np.ndarray:
        r = np.asarray(responses, dtype=float)
        return penalised_objective(r[:, 0], np.maximum(r[:, 1], 0.0), self.gamma)

    def key(self) -> dict:
        key = {**super().key(), "stages": list(self.stages), "robust_quantile": self.quantile,
               "chance": self.chance, "perturbation_seed": self.perturbation_seed, "fresh_draws": self.fresh_draws}
        if self.skipped_walks != "nominal":  # a field added later: stored runs' keys do not hold it
            key["skipped_walks"] = self.skipped_walks
        if self.chance_measure != "penalty":  # likewise
            key["chance_measure"] = self.chance_measure
        return key


def evaluate_task(problem: Problem, x) -> dict:
    """Worker entry point: evaluate x; a Python error becomes a recorded failure, not a crash."""
    start = time.perf_counter()
    try:
        out = problem.evaluate(np.asarray(x, dtype=float))
        out["status"] = "ok"
    except Exception as exc:  # noqa: BLE001 - any failure of one evaluation is recorded, the run goes on
        out = {"status": "failed", "objective": float("inf"), "feasible": False,
               "n_walks": int(problem.walks_per_evaluation),  # it may have run them all: counted at full cost
               "error": f"{type(exc).__name__}: {exc}\n{traceback.format_exc(limit=3)}"}
    out["wall_s"] = time.perf_counter() - start
    return out
