"""Run configuration: TOML file -> validated frozen dataclasses; command-line flags override it.

Every option of a run lives here; `configs/example.toml` holds each one, annotated, at its
default. Unknown keys, wrong types, non-finite numbers and out-of-range values raise `InputError`
with one line that names the field, the value and what is allowed.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import InputError, check_choice, check_number, read_user_toml
from .gait.functions import PARAMETER_NAMES
from .gait.space import (CLEARANCE_VARIABLES, CODESIGNS, CYCLE_VARIABLES, FAMILIES, GYRO_VARIABLES, PAPER_SPACE,
                         STABILIZERS, GaitSpace)
from .zmp.space import VARIABLES as ZMP_VARIABLES, ZmpSpace, design_space
from .optimizers.baselines import CmaesOptions, DeOptions, RandomOptions
from .optimizers.minimize import METHODS
from .optimizers.peers import NevergradOptions, OptunaGpOptions, OptunaTpeOptions
from .optimizers.sao import LOCAL_CHOICES, SaoOptions
from .optimizers.surrogate import SurrogateOptions
from .problem.defaults import DEFAULT_BOUNDS
from .problem.problem import CHANCE_MEASURES, DEFAULT_SKIPPED_WALKS, SKIPPED_WALKS, WalkingConstraints
from .robot.foot_design import DEFAULT_FOOT_START, FOOT_RANGES, FOOT_STARTS, FOOT_VARIABLES
from .robot.parameters import FOOT_NAMES, SERVO_RANGES, ServoParams
from .simulation.perturbations import PerturbationRanges
from .simulation.settings import CONES, INTEGRATORS, JACOBIANS, SOLVERS, SimSettings
from .simulation.settings import RANGES as SIM_RANGES
from .verify import VERIFY_DRAWS, VERIFY_SEED

#: Default walk budget of `gaitopt optimize` (chosen so the demo fits in minutes on 2 cores).
DEFAULT_BUDGET = 600
#: The search setting, chosen by benchmarks/search_setting.py (docs/fidelity.md): RK4 at 2.5 ms, the
#: cheapest measured setting whose robust scores rank a run's candidates as the verify setting does
#: (Spearman 0.956 over 60 candidates, the top 5 within the verify setting's top 10), at 0.48 of its
#: cost per walk. implicitfast at 2 ms is 6x cheaper but ranks them worse (0.84, 2 of the top 5).
SEARCH_SETTINGS = SimSettings(timestep_s=0.0025)
MAX_BUDGET = 1_000_000
#: The default design space: the ZMP walk engine's parameters, open loop (zmp.space), chosen by
#: benchmarks/robust.py (BENCHMARKS.md, "Which design space holds"): at the demo's budget its results
#: held on 62-82 % of 50 new draws with walking required (seeds 0-4), Eq. 1's on 18-36 %, under the same
#: rules; under today's rule for racing's stopped candidates (`zmp-share`, 2026-12-25) on 68-78 %.
DEFAULT_SPACE = ZmpSpace()
#: Options only Eq. 1's space has, each at its off value: a `[gait]` table without `family` that turns
#: one on is Eq. 1's (as is a run of the paper's objective, defined on Eq. 1: `load_config`).
EQ1_OPTIONS = (("clearance", False), ("free_cycle", False), ("codesign", "none"))


@dataclass(frozen=True)
class VerifyOptions:
    """Verification of the best gait: perturbed re-simulations drawn with a fixed seed."""

    #: Perturbed walks, one per draw of simulation.perturbations' distribution.
    draws: int = VERIFY_DRAWS
    seed: int = VERIFY_SEED


@dataclass(frozen=True)
class RobustOptions:
    """The robust objective (the default): see problem.RobustGaitProblem."""

    #: Cumulative walks per racing stage: the nominal walk, then perturbed ones; K = the last (16).
    stages: tuple = (1, 4, 16)
    #: Quantile of Z_f over the K walks that is maximised.
    quantile: float = 0.2
    #: Share of the K walks in which the constraints must hold.
    chance: float = 0.8
    #: Seed of the perturbations: each batch's fresh draws and the hold-out draws derive from it.
    perturbation_seed: int = 2024
    #: New draws for every batch (shared within it); false: one set of K - 1 draws for the whole run.
    fresh_draws: bool = True
    #: The run's result: the best of its `holdout_top` best candidates on `holdout_draws` draws no
    #: candidate was searched on, walked at the verify setting (`[simulation]`).
    holdout_top: int = 5
    holdout_draws: int = 15
    #: What a candidate stopped by racing counts its walks not run as: "share" (as all its walks run,
    #: in turn: the default since 2026-12-25), "nominal" (as its nominal walk: the default before, so
    #: a candidate stopped after 4 walks with 3 failures carried no chance penalty) or "observed" (as
    #: its perturbed walks that were run): problem.robust_score. On the walk engine "share"
    #: (benchmarks/robust.py's `zmp-share`, seeds 0-4) held as often as "nominal" and walked further
    #: (BENCHMARKS.md, "Which design space holds"); "observed" was worse in seeds 0-2 on Eq. 1's space
    #: (docs/benchmarks/robust.md).
    skipped_walks: str = DEFAULT_SKIPPED_WALKS
    #: What the chance constraint's penalty measures: "penalty" (the mean P of the walks it looks
    #: at) or "count" (the same plus a cost for each of them that failed): problem.robust_score.
    chance_measure: str = "penalty"


@dataclass(frozen=True)
class WalkingOptions(WalkingConstraints):
    """Walking required by the robust objective (table `[walking]`): see problem.WalkingConstraints."""

    #: Add the walking constraints to the robust objective (the paper's objective never has them).
    required: bool = True

    def constraints(self) -> WalkingConstraints | None:
        """The constraints, or None when not required."""
        if not self.required:
            return None
        return WalkingConstraints(**{f.name: getattr(self, f.name) for f in dataclasses.fields(WalkingConstraints)})


@dataclass(frozen=True)
class FootBounds:
    """Bounds of the foot's design variables (table `[robot.foot]`, each [low, high] in its unit), used
    when the foot is co-designed (`[gait] codesign = "foot"`, `--codesign foot`); robot.foot_design
    gives each default and why it is there, FOOT_RANGES what a bound may be."""

    big_toe_width_ratio: tuple = FOOT_VARIABLES[0][2]
    toe_length_m: tuple = FOOT_VARIABLES[1][2]
    heel_ratio: tuple = FOOT_VARIABLES[2][2]
    ankle_position_ratio: tuple = FOOT_VARIABLES[3][2]
    toe_stiffness_scale: tuple = FOOT_VARIABLES[4][2]

    def __post_init__(self):
        for f in dataclasses.fields(self):
            lo, hi = getattr(self, f.name)
            if not lo < hi:
                raise ValueError(f"{f.name} = [{lo}, {hi}] must have low < high")
        if self.ankle_position_ratio[1] >= self.heel_ratio[0]:
            raise ValueError(f"ankle_position_ratio's high {self.ankle_position_ratio[1]} must be below heel_ratio's "
                             f"low {self.heel_ratio[0]} (the ankle sits on the heel plate)")

    def overrides(self) -> dict:
        """name -> (low, high) of every foot variable, for `design_bounds`."""
        return {f.name: tuple(getattr(self, f.name)) for f in dataclasses.fields(self)}


@dataclass(frozen=True)
class RobotOptions:
    """The robot beyond the named foot (table `[robot]`): the co-designed foot's bounds (`[robot.foot]`)
    and where its prior designs start it."""

    foot: FootBounds = field(default_factory=FootBounds)
    #: Where a co-design's prior designs start the foot (robot.foot_design.FOOT_STARTS): "short", the
    #: paper's foot with the heel ratio at 0.72 (100 mm long), or "paper", the paper's 123 mm foot.
    foot_start: str = DEFAULT_FOOT_START


@dataclass(frozen=True)
class RunConfig:
    """Everything that defines an optimization run."""

    method: str = "sao"
    budget: int = DEFAULT_BUDGET
    seed: int = 0
    foot: str = "toed"
    #: Local workers: a count, "serial" or "threads:N".
    workers: str = "auto"
    #: Dask scheduler: "" (none), "local:N" or "tcp://HOST:PORT".
    scheduler: str = ""
    #: Slip constraint, mm; 0 turns it off.
    max_slip_mm: float = 0.0
    #: "robust" (the default: a low quantile of Z_f over K walks under a chance constraint) or
    #: "paper" (Eq. 16 on the nominal walk).
    objective: str = "robust"
    #: Offer the problem's prior designs to the method first (the same for every method; --no-prior: off).
    prior: bool = True
    #: The design the prior designs are drawn around, in the gait space's units (deg; s for the
    #: cycle and gyro gains), clipped into the bounds; empty: the problem's own centre (the default
    #: gait when walking is required). `optimize --prior-from FILE` sets it from a params file, such
    #: as the Eq. 1 fit that `gaitopt zmp` writes.
    prior_centre: tuple = ()
    #: Per-variable bounds overrides, in the variable's unit (deg; s for cycle_s and the gyro gains):
    #: name -> [low, high].
    bounds: dict = field(default_factory=dict)
    #: What a design vector expresses (table `[gait]`): the ZMP walk engine's parameters by default
    #: (DEFAULT_SPACE, zmp.space); `family = "paper"` the paper's 16 open-loop coefficients (gait.space),
    #: which clearance terms, a free cycle and a co-designed foot widen; the gyro stabilizer acts on both.
    gait: GaitSpace | ZmpSpace = field(default_factory=lambda: DEFAULT_SPACE)
    #: The verify setting: the converged physics every reported gait is judged at (verify, report, export).
    simulation: SimSettings = field(default_factory=SimSettings)
    #: The search setting: the physics candidates are walked at during optimization (see docs/fidelity.md).
    search: SimSettings = field(default_factory=lambda: SEARCH_SETTINGS)
    sao: SaoOptions = field(default_factory=SaoOptions)
    de: DeOptions = field(default_factory=DeOptions)
    cmaes: CmaesOptions = field(default_factory=CmaesOptions)
    random: RandomOptions = field(default_factory=RandomOptions)
    optuna_tpe: OptunaTpeOptions = field(default_factory=OptunaTpeOptions)
    optuna_gp: OptunaGpOptions = field(default_factory=OptunaGpOptions)
    nevergrad: NevergradOptions = field(default_factory=NevergradOptions)
    robust: RobustOptions = field(default_factory=RobustOptions)
    walking: WalkingOptions = field(default_factory=WalkingOptions)
    #: The servo model; `--servo servo.toml` (from `gaitopt sysid`) sets it.
    servo: ServoParams = field(default_factory=ServoParams)
    verify: VerifyOptions = field(default_factory=VerifyOptions)
    #: The co-designed foot's bounds (`[robot.foot]`); read only when `gait.codesign` is "foot".
    robot: RobotOptions = field(default_factory=RobotOptions)
    #: The hardware and environment error that the robust score and `verify` draw (table
    #: `[perturbations]`, simulation.perturbations): the defaults are a stock robot's; a robot whose
    #: trims were set to within 0.5 deg says `trim_deg = 0.5`.
    perturbations: PerturbationRanges = field(default_factory=PerturbationRanges)

    def __post_init__(self):
        if self.gait.codesign == "foot" and self.foot != "toed":
            raise ValueError(f"gait.codesign = 'foot' designs the toed foot; foot = '{self.foot}' has no toes")
        if self.prior_centre and len(self.prior_centre) != self.gait.dim:
            raise ValueError(f"prior_centre has {len(self.prior_centre)} values; the gait space "
                             f"{self.gait.describe()} has {self.gait.dim} variables")

    def bounds_array(self) -> np.ndarray:
        """(dim, 2) bounds of the run's gait space (`gait`) with the overrides (and a co-designed foot's) applied."""
        overrides = dict(self.bounds)
        if self.gait.codesign == "foot":
            overrides.update(self.robot.foot.overrides())
        return design_bounds(self.gait, overrides)

    def problem(self, setting: str = "verify"):
        """The run's problem, built here and nowhere else: a RobustGaitProblem for the robust
        objective, else the paper's GaitProblem; foot, servo model, design space, bounds and
        constraints from this config, walked at the `verify` setting (`simulation`) or the
        `search` one."""
        from .problem.problem import GaitProblem, RobustGaitProblem

        check_choice("setting", setting, ("verify", "search"))
        b = self.bounds_array()
        physics = self.simulation if setting == "verify" else self.search
        common = dict(foot=self.foot, settings=physics, servo=self.servo, space=self.gait,
                      lower=tuple(float(v) for v in b[:, 0]), upper=tuple(float(v) for v in b[:, 1]),
                      max_slip_mm=self.max_slip_mm or None, prior_centre_x=self.prior_centre or None,
                      foot_start=self.robot.foot_start, perturbation_ranges=self.perturbations)
        if self.objective == "robust":
            r = self.robust
            return RobustGaitProblem(**common, stages=r.stages, quantile=r.quantile, chance=r.chance,
                                     perturbation_seed=r.perturbation_seed, fresh_draws=r.fresh_draws,
                                     skipped_walks=r.skipped_walks, chance_measure=r.chance_measure,
                                     walking=self.walking.constraints())
        return GaitProblem(**common)

    def method_options(self):
        """The options dataclass of the chosen method (table `optuna_tpe` for method optuna-tpe)."""
        return getattr(self, self.method.replace("-", "_"))

    def identity(self) -> dict:
        """The parts of the config that make a run what it is (a resume must match them)."""
        d = to_dict(self)
        for key in ("workers", "scheduler", "budget", "verify"):
            d.pop(key, None)
        if self.gait.codesign == "none":  # without co-design a run is what it was before co-design existed
            d.pop("robot", None)
            d["gait"].pop("codesign", None)
        if self.perturbations.is_stock():  # at the default ranges a run is what it was before they were a table
            d.pop("perturbations", None)
        return without_later_defaults(d)


#: Fields added after runs were stored, each with the value that reproduces those runs: at that value
#: a field is left out of a run's identity, so that the older runs still resume (dotted names).
#: `robot.foot_start` then changed its default, to "short": a co-design run stored before it resumes
#: with `[robot] foot_start = "paper"` (without it, a resume names `robot` as the difference).
LATER_DEFAULTS = {"prior_centre": [], "sao.local_choice": "lcb", "sao.local_spacing": 0.0, "sao.refit_every": 1,
                  "sao.surrogate.minibatch": 64, "sao.surrogate.minibatch_at_first_fit": True,
                  "robust.skipped_walks": "nominal", "robust.chance_measure": "penalty", "robot.foot_start": "paper",
                  "gait.family": "paper", "walking.slip_per_step_mm": 0.0, "walking.shuffle_slip_ratio": 2.0 / 3.0}


def without_later_defaults(d: dict, prefix: str = "") -> dict:
    """A config's plain data (`to_dict`; or one of its tables, `prefix` its dotted name) without the
    fields of LATER_DEFAULTS that hold the value they had before they existed."""
    out = {}
    for key, value in d.items():
        path = f"{prefix}.{key}" if prefix else key
        if path in LATER_DEFAULTS and value == LATER_DEFAULTS[path]:
            continue
        out[key] = without_later_defaults(value, path) if isinstance(value, dict) else value
    return out


def identity_differences(stored: dict, now: dict, prefix: str = "") -> list[str]:
    """Where two run identities (`RunConfig.identity`) differ, each as "dotted.name: STORED stored, NOW now"
    (pure). A field an identity leaves out holds its LATER_DEFAULTS value, so a run stored before a default
    changed names the field and both values, not just its table."""
    out = []
    for key in sorted(set(stored) | set(now)):
        path = f"{prefix}.{key}" if prefix else key
        a, b = stored.get(key, LATER_DEFAULTS.get(path)), now.get(key, LATER_DEFAULTS.get(path))
        if isinstance(a, dict) and isinstance(b, dict):
            out += identity_differences(a, b, path)
        elif a != b:
            out.append(f"{path}: {a!r} stored, {b!r} now")
    return out


#: |value| limit of each of prior_centre's numbers (deg, or s for the cycle and gyro gains): a
#: sanity bound; the problem clips the centre into the run's bounds.
PRIOR_CENTRE_LIMIT = 360.0
#: Allowed numeric ranges, by dotted field name: (low, high), inclusive.
RANGES = {
    "budget": (1, MAX_BUDGET),
    "seed": (0, 2**32 - 1),
    "max_slip_mm": (0.0, 1e4),
    "robust.stages[]": (1, 1000),
    "robust.holdout_top": (1, 1000),
    "robust.holdout_draws": (0, 10000),
    "robust.quantile": (0.0, 1.0),
    "robust.chance": (0.0, 1.0),
    "walking.min_steps": (0, 1000),
    "walking.min_air_fraction": (0.0, 1.0),
    "walking.min_clearance_mm": (0.0, 100.0),
    "walking.max_slip_ratio": (0.0, 10.0),
    "walking.slip_per_step_mm": (0.0, 100.0),
    "walking.shuffle_slip_ratio": (0.0, 10.0),
    "robust.perturbation_seed": (0, 2**32 - 1),
    "simulation.timestep_s": (1e-5, 0.005),
    "simulation.floor_friction": SIM_RANGES["floor_friction"],
    "simulation.iterations": (1, 1000),
    "simulation.impratio": (1.0, 1000.0),
    "simulation.tolerance": (0.0, 1e-2),
    "simulation.noslip_iterations": (0, 1000),
    "simulation.torsional_friction_m": SIM_RANGES["torsional_friction_m"],
    "simulation.condim": (1, 6),
    "simulation.solref[0]": (1e-4, 1.0),
    "simulation.solref[1]": (0.01, 10.0),
    "simulation.solimp[0]": (0.0, 1.0),
    "simulation.solimp[1]": (0.0, 1.0),
    "simulation.solimp[2]": (0.0, 0.1),
    "simulation.solimp[3]": (0.0, 1.0),
    "simulation.solimp[4]": (1.0, 10.0),
    "simulation.join_s": (1e-3, 1.5),
    "simulation.command_period_s": (0.0, 0.1),
    "simulation.duration_s": (4.8, 4.8),
    "simulation.sample_s": (0.02, 0.02),
    "sao.initial_fraction": (0.0, 1.0),
    "sao.min_initial": (1, MAX_BUDGET),
    "sao.near_centre_fraction": (0.0, 1.0),
    "sao.near_centre_scale": (1e-3, 1.0),
    "sao.batch_size": (1, 4096),
    "sao.local_points": (0, 4096),
    "sao.explore_points": (0, 4096),
    "sao.trust_initial": (1e-3, 1.0),
    "sao.trust_min": (1e-4, 1.0),
    "sao.trust_max": (1e-3, 1.0),
    "sao.kappa": (0.0, 100.0),
    "sao.local_spacing": (0.0, 10.0),
    "sao.refit_every": (1, MAX_BUDGET),
    "sao.de_popsize": (2, 1000),
    "sao.de_maxiter": (1, 100000),
    "sao.surrogate.n_models": (1, 64),
    "sao.surrogate.hidden[0]": (1, 4096),
    "sao.surrogate.hidden[1]": (1, 4096),
    "sao.surrogate.alpha": (0.0, 10.0),
    "sao.surrogate.first_epochs": (1, 100000),
    "sao.surrogate.refit_epochs": (1, 100000),
    "sao.surrogate.learning_rate": (1e-6, 1.0),
    "sao.surrogate.minibatch": (1, 4096),
    "de.popsize": (2, 1000),
    "de.mutation[0]": (0.0, 2.0),
    "de.mutation[1]": (0.0, 2.0),
    "de.recombination": (0.0, 1.0),
    "cmaes.sigma0": (1e-4, 1.0),
    "cmaes.popsize": (0, 10000),
    "random.batch_size": (1, 4096),
    "optuna_tpe.batch_size": (1, 4096),
    "optuna_tpe.n_startup_trials": (0, MAX_BUDGET),
    "optuna_gp.batch_size": (1, 4096),
    "optuna_gp.n_startup_trials": (0, MAX_BUDGET),
    "nevergrad.batch_size": (1, 4096),
    **{f"servo.{name}": allowed for name, allowed in SERVO_RANGES.items()},
    **{f"robot.foot.{name}[{i}]": allowed for name, allowed in FOOT_RANGES.items() for i in (0, 1)},
    "perturbations.design_noise_deg": (0.0, 5.0),
    "perturbations.friction[0]": SIM_RANGES["floor_friction"],
    "perturbations.friction[1]": SIM_RANGES["floor_friction"],
    "perturbations.mass": (0.0, 0.5),
    "perturbations.delay_s[0]": (0.0, 0.1),
    "perturbations.delay_s[1]": (0.0, 0.1),
    "perturbations.gain": (0.0, 0.5),
    "perturbations.trim_deg": (0.0, 5.0),
    "perturbations.backlash_deg": (0.0, 5.0),
    "perturbations.torque": (0.0, 0.5),
    "perturbations.gyro_bias_deg_s": (0.0, 20.0),
    "verify.draws": (0, 100000),
    "verify.seed": (0, 2**32 - 1),
}
CHOICES = {
    "method": METHODS,
    "objective": ("robust", "paper"),
    "foot": FOOT_NAMES,
    "simulation.integrator": tuple(INTEGRATORS),
    "simulation.cone": tuple(CONES),
    "simulation.solver": tuple(SOLVERS),
    "simulation.jacobian": tuple(JACOBIANS),
    "gait.stabilizer": STABILIZERS,
    "gait.family": FAMILIES,
    "gait.codesign": CODESIGNS,
    "robot.foot_start": tuple(FOOT_STARTS),
    "sao.local_choice": LOCAL_CHOICES,
    "robust.skipped_walks": SKIPPED_WALKS,
    "robust.chance_measure": CHANCE_MEASURES,
    "de.strategy": ("best1bin", "rand1bin", "currenttobest1bin", "best2bin", "rand2bin"),
}
# The search setting is physics like the verify setting: the same ranges and choices.
RANGES.update({"search." + k.split(".", 1)[1]: v for k, v in list(RANGES.items()) if k.startswith("simulation.")})
CHOICES.update({"search." + k.split(".", 1)[1]: v for k, v in list(CHOICES.items()) if k.startswith("simulation.")})


def _check_number(path: str, value, kind: type):
    """A config number (`kind` int or float) checked against RANGES (errors.check_number's one-line errors)."""
    low, high = RANGES.get(path, (-math.inf, math.inf))
    return check_number(f"config: {path}", value, low, high, integer=kind is int)


def _gait_table(value: dict, default):
    """The `[gait]` table as its space: `family` picks Eq. 1's (GaitSpace) or the walk engine's (ZmpSpace);
    without it, a table that turns on one of Eq. 1's own options (EQ1_OPTIONS) is Eq. 1's, any other
    the default's family."""
    value = dict(value)
    family = value.get("family")
    if family is None:
        asks_eq1 = any(key in value and value[key] != off for key, off in EQ1_OPTIONS)
        family = "paper" if asks_eq1 else default.family
        value["family"] = family
    check_choice("config: gait.family", family, FAMILIES)
    if family == "paper":
        return _build(GaitSpace, value, "gait", default if isinstance(default, GaitSpace) else PAPER_SPACE)
    for key, off in EQ1_OPTIONS:
        if key in value and value.pop(key) != off:
            raise InputError(f"config: gait.{key}: the ZMP walk engine (family = 'zmp') has no such option; "
                             f"leave it at {off!r}, or set family = 'paper' for Eq. 1's space")
    return _build(ZmpSpace, value, "gait", default if isinstance(default, ZmpSpace) else ZmpSpace())


def _coerce(path: str, value, default):
    if path == "gait" and isinstance(value, dict):
        return _gait_table(value, default)
    if dataclasses.is_dataclass(default):
        if not isinstance(value, dict):
            raise InputError(f"config: [{path}] must be a table, not {type(value).__name__}")
        return _build(type(default), value, path, default)
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise InputError(f"config: {path} = {value!r} must be true or false")
        return value
    if isinstance(default, int):
        return _check_number(path, value, int)
    if isinstance(default, float):
        return _check_number(path, value, float)
    if isinstance(default, str):
        if path == "workers" and isinstance(value, int) and not isinstance(value, bool):
            value = str(value)
        if not isinstance(value, str):
            raise InputError(f"config: {path} = {value!r} must be a string")
        if path in CHOICES and value not in CHOICES[path]:
            raise InputError(f"config: {path} = '{value}' is not one of {', '.join(CHOICES[path])}")
        return value
    if path == "robust.stages":
        if not isinstance(value, (list, tuple)) or not value:
            raise InputError(f"config: {path} = {value!r} must be a list of whole numbers (cumulative walks, e.g. [1, 4, 16])")
        stages = tuple(_check_number(f"{path}[]", v, int) for v in value)
        if stages[0] != 1 or any(b <= a for a, b in zip(stages, stages[1:])):
            raise InputError(f"config: {path} = {list(stages)} must start at 1 and grow (e.g. [1, 4, 16])")
        return stages
    if path == "prior_centre":
        if not isinstance(value, (list, tuple)):
            raise InputError(f"config: {path} = {value!r} must be a list of numbers (one per design variable)")
        return tuple(check_number(f"config: {path}[{i}]", v, -PRIOR_CENTRE_LIMIT, PRIOR_CENTRE_LIMIT)
                     for i, v in enumerate(value))
    if isinstance(default, tuple):
        if not isinstance(value, (list, tuple)) or len(value) != len(default):
            raise InputError(f"config: {path} = {value!r} must be a list of {len(default)} numbers")
        return tuple(_check_number(f"{path}[{i}]", v, type(d)) for i, (v, d) in enumerate(zip(value, default)))
    raise InputError(f"config: {path} has an unsupported type")


def _build(cls, mapping: dict, prefix: str = "", base=None):
    base = base if base is not None else cls()
    names = {f.name for f in dataclasses.fields(cls)}
    values = {}
    for key, value in mapping.items():
        path = f"{prefix}.{key}" if prefix else key
        if key not in names:
            raise InputError(f"config: unknown key '{path}' (allowed: {', '.join(sorted(names))})")
        default = getattr(base, key)
        if path == "bounds":
            values[key] = _bounds(value)
        else:
            values[key] = _coerce(path, value, default)
    try:
        return dataclasses.replace(base, **values)
    except ValueError as exc:  # a dataclass's own cross-field check
        raise InputError(f"config: {prefix or 'run'}: {exc}") from None


def design_bounds(space, overrides: dict) -> np.ndarray:
    """(dim, 2) bounds of a gait space: the defaults, with overrides (name -> (low, high)) applied."""
    b = np.vstack([DEFAULT_BOUNDS[: space.n_coefficients], space.extra_bounds()])
    for name, (lo, hi) in overrides.items():
        if name not in space.names:
            hint = " (Eq. 1's variables: set [gait] family = 'paper')" if space.family != "paper" else ""
            raise InputError(f"config: bounds.{name}: the gait space {space.describe()} has no such variable{hint}")
        b[space.names.index(name)] = (lo, hi)
    return b


#: Every design variable a bounds override may name (the paper's 16 and each extension's).
BOUND_NAMES = PARAMETER_NAMES + tuple(
    v[0] for v in CLEARANCE_VARIABLES + CYCLE_VARIABLES + GYRO_VARIABLES) + tuple(
    v[0] for v in ZMP_VARIABLES if v[0] != "cycle_s")


def _bounds(value) -> dict:
    if not isinstance(value, dict):
        raise InputError("config: [bounds] must be a table of name = [low, high]")
    out = {}
    for name, pair in value.items():
        if name not in BOUND_NAMES:
            raise InputError(f"config: unknown key 'bounds.{name}' (allowed: {', '.join(BOUND_NAMES)})")
        if not isinstance(pair, (list, tuple)) or len(pair) != 2:
            raise InputError(f"config: bounds.{name} = {pair!r} must be [low, high]")
        lo, hi = (_check_number(f"bounds.{name}", v, float) for v in pair)
        if not -180.0 <= lo < hi <= 180.0:
            raise InputError(f"config: bounds.{name} = [{lo}, {hi}] must satisfy -180 <= low < high <= 180")
        if name == "cycle_s" and not 0.1 <= lo < hi <= 10.0:
            raise InputError(f"config: bounds.cycle_s = [{lo}, {hi}] must lie in [0.1, 10] s")
        out[name] = (lo, hi)
    return out


def load_config(path: str | Path | None = None, overrides: dict | None = None) -> RunConfig:
    """Read a TOML config (or the defaults) and apply command-line overrides (dotted names)."""
    data: dict = {}
    if path is not None:
        data = read_user_toml(Path(path), "config")
    for dotted, value in (overrides or {}).items():
        if value is None:
            continue
        target = data
        *parents, leaf = dotted.split(".")
        for part in parents:
            target = target.setdefault(part, {})
        target[leaf] = value
    gait = data.get("gait")
    if data.get("objective") == "paper" and not (isinstance(gait, dict) and "family" in gait):
        data.setdefault("gait", {})
        if isinstance(data["gait"], dict):
            data["gait"]["family"] = "paper"  # the paper's objective is defined on its own gait functions
    return _build(RunConfig, data)


def to_dict(obj) -> dict:
    """A config as plain JSON-ready data."""
    if dataclasses.is_dataclass(obj):
        return {f.name: to_dict(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, tuple):
        return [to_dict(v) for v in obj]
    if isinstance(obj, dict):
        return {k: to_dict(v) for k, v in obj.items()}
    return obj


def _current_layout(data: dict) -> dict:
    """A stored config in today's layout: the design space moved from `simulation.gait` to `gait`."""
    data = dict(data or {})
    simulation = dict(data.get("simulation") or {})
    if "gait" in simulation:
        data.setdefault("gait", simulation.pop("gait"))
        data["simulation"] = simulation
    return data


def stored_config(config: dict | None) -> RunConfig:
    """The RunConfig of a stored run config, keys that this version no longer has left out."""
    data = _current_layout(config or {})
    # A stored space names its family; one stored before the walk engine was the default is Eq. 1's.
    data["gait"] = {"family": "paper", **(data.get("gait") or {})}

    def known(cls, values: dict) -> dict:
        fields = {f.name: f for f in dataclasses.fields(cls)}
        out = {}
        for k, v in values.items():
            if k not in fields:
                continue
            default = getattr(cls(), k)
            if cls is RunConfig and k == "gait":
                default = design_space({"family": v.get("family")})
            out[k] = known(type(default), v) if dataclasses.is_dataclass(default) and isinstance(v, dict) else v
        return out

    return _build(RunConfig, known(RunConfig, data))


_ = SurrogateOptions  # referenced through SaoOptions.surrogate
