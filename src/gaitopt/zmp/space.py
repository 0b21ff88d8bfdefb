"""The ZMP walk engine as a design space: a design vector is a `ZmpParams`, planned by placo, then walked.

`ZmpSpace` plays the part of a `gait.space.GaitSpace` (the simulator, the problem, verify, the
report, the video and the export call the same methods), so every method and command searches
and walks it as it does the paper's 16 coefficients. A design vector is, in this order:

    step_length_mm  mm   forward step length             (ZmpParams.step_length_mm)
    cycle_s         s    gait cycle, two steps           (ZmpParams.cycle_s)
    com_height_mm   mm   CoM height of the pendulum      (ZmpParams.com_height_mm)
    foot_lift_mm    mm   swing foot lift                 (ZmpParams.foot_lift_mm)
    zmp_margin_mm   mm   ZMP margin inside the support   (ZmpParams.zmp_margin_mm)
    double_support  -    share of a step in double support (ZmpParams.double_support_share)
    trunk_pitch_deg deg  trunk pitch, forward positive   (ZmpParams.trunk_pitch_deg)

and, with `stabilizer = "gyro"`, the four gyro gains of gait.space (s) after them (with "gyro+heading",
heading hold's gain, deg/deg, after those). The walk takes as many steps as fit (ZmpParams.steps = 0).
A design is planned (`plan`, zmp.plan.plan_walk:
placo's footsteps, LIPM pattern and whole-body IK, about 0.2 s) in the process that walks it,
once per design and foot (kept in `_PLANS`), and its frames are walked as a joint-frames gait
(gait.frames.FrameGait), exactly as `gaitopt zmp` walks them: a design of the default
parameters walks bit for bit as `gaitopt zmp`. A design the planner refuses (zmp.plan raises
a one-line InputError) is not walked: the simulator records it as a failed walk, as it does a
non-finite design.

Design noise (simulation.perturbations' `design` factor) reaches these commands as the error of
Eq. 1's form that +-0.5 deg on each of the 16 coefficients would make (gait.functions.design_error),
added to the planned leg commands (`design_noise_on = "commands"`), so every space is perturbed alike.

Bounds (`VARIABLES`): inside `ZmpParams.RANGES`, around placo's defaults; where in them the planner
refuses a design has not been mapped (such a design is a recorded failed walk). The prior centre is
placo's default walk (`ZmpParams()`).
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import asdict, dataclass

import numpy as np

from ..errors import check_choice
from ..gait.space import (FAMILIES, GYRO_VARIABLES, HEADING_VARIABLES, PAPER_SPACE, STABILIZERS, GaitSpace, has_gyro,
                          has_heading, has_step_timing)
from .commands import frame_gait
from .plan import ZmpParams, plan_walk

#: The walk engine's design variables: name, unit, default bounds (low, high), the field of ZmpParams.
VARIABLES = (
    ("step_length_mm", "mm", (10.0, 60.0), "step_length_mm"),
    ("cycle_s", "s", (0.6, 1.6), "cycle_s"),
    ("com_height_mm", "mm", (195.0, 222.0), "com_height_mm"),
    ("foot_lift_mm", "mm", (5.0, 35.0), "foot_lift_mm"),
    ("zmp_margin_mm", "mm", (0.0, 20.0), "zmp_margin_mm"),
    ("double_support", "", (0.05, 0.5), "double_support_share"),
    ("trunk_pitch_deg", "deg", (-5.0, 20.0), "trunk_pitch_deg"),
)
#: Plans kept per process (each about 100 kB of frames), by design and foot.
PLAN_CACHE_SIZE = 256
_PLANS: OrderedDict = OrderedDict()


@dataclass(frozen=True)
class ZmpSpace:
    """The ZMP walk engine's parameters as a design vector (see the module docstring)."""

    #: "none" (open loop), "gyro" (torso-rate feedback, gait.space's four gains after the engine's variables),
    #: "step" (step timing by the feet's contacts, no variables), "gyro+step", or "gyro+heading" (heading hold's
    #: gain after the gyro's four) (gait.space.STABILIZERS).
    stabilizer: str = "none"
    #: Which family of gait.space.FAMILIES this is: always "zmp" (the table `[gait]` carries the choice).
    family: str = "zmp"
    #: None of Eq. 1's options.
    clearance = False
    free_cycle = False
    codesign = "none"
    #: The frames' value at a held period's start, as gait.frames.
    command_sample = "start"
    #: Design noise is added to the commands (gait.functions.design_error), not to coefficients.
    design_noise_on = "commands"
    #: What `GaitProblem.describe` calls it.
    label = "gait space"
    is_paper = False

    def __post_init__(self):
        check_choice("stabilizer", self.stabilizer, STABILIZERS)
        check_choice("family", self.family, ("zmp",))

    def _variables(self) -> tuple:
        gyro = tuple((name, unit, bounds, None) for name, unit, bounds, _ in GYRO_VARIABLES)
        heading = tuple((name, unit, bounds, None) for name, unit, bounds, _ in HEADING_VARIABLES)
        return VARIABLES + (gyro if has_gyro(self.stabilizer) else ()) + (heading if has_heading(self.stabilizer) else ())

    def as_dict(self) -> dict:
        """The space as stored (run identity, problem key, params files)."""
        return asdict(self)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(v[0] for v in self._variables())

    @property
    def units(self) -> tuple[str, ...]:
        return tuple(v[1] for v in self._variables())

    @property
    def dim(self) -> int:
        return len(self.names)

    #: No Eq. 1 coefficients come first: every variable is the space's own.
    n_coefficients = 0

    def extra_bounds(self) -> np.ndarray:
        """(dim, 2) default bounds of every variable, in its unit."""
        return np.array([v[2] for v in self._variables()], dtype=float).reshape(-1, 2)

    def default_design(self) -> np.ndarray:
        """placo's default walk (ZmpParams()) in this space, gains 0: the prior centre."""
        return self.design(ZmpParams())

    def widen(self, x16=None) -> np.ndarray:
        """The prior centre when walking is required (gait.space widens the default Eq. 1 gait): the default walk."""
        return self.default_design()

    def params(self, x) -> ZmpParams:
        """The ZmpParams a design vector names; InputError naming the variable when a value is outside its range."""
        x = np.asarray(x, dtype=float)
        return ZmpParams(**{v[3]: float(x[k]) for k, v in enumerate(VARIABLES)})

    def design(self, zp: ZmpParams) -> np.ndarray:
        """The design vector of a ZmpParams (gains 0)."""
        return np.array([float(getattr(zp, v[3])) for v in VARIABLES] + [0.0] * (self.dim - len(VARIABLES)))

    def plan(self, x, foot: str = "toed"):
        """The planned walk (zmp.plan.ZmpWalk) of design x for the foot, planned once per process and kept."""
        zp = self.params(x)
        key = (zp, foot)
        if key not in _PLANS:
            _PLANS[key] = plan_walk(zp, foot=foot)
            while len(_PLANS) > PLAN_CACHE_SIZE:
                _PLANS.popitem(last=False)
        _PLANS.move_to_end(key)
        return _PLANS[key]

    def foot_params(self, x):
        return None

    def cycle_s(self, x) -> float:
        return float(np.asarray(x, dtype=float)[self.names.index("cycle_s")])

    def gyro_gains_s(self, x) -> np.ndarray | None:
        if not has_gyro(self.stabilizer):
            return None
        return np.asarray(x, dtype=float)[len(VARIABLES):len(VARIABLES) + len(GYRO_VARIABLES)]

    def heading_gain(self, x) -> float | None:
        if not has_heading(self.stabilizer):
            return None
        return float(np.asarray(x, dtype=float)[self.names.index(HEADING_VARIABLES[0][0])])

    def joint_commands_deg(self, x, t, join_s, joints, fixed_deg: dict[str, float], foot: str = "toed") -> np.ndarray:
        """Every joint's command at walk times t (len(t), len(joints)), deg: the plan of x walked as its frames."""
        return frame_gait(self.plan(x, foot)).joint_commands_deg(np.zeros(0), t, join_s, joints, fixed_deg)

    def sole_flat(self, X: np.ndarray) -> np.ndarray:
        """Prior designs as they are: the planner keeps the soles flat itself."""
        return np.array(X, dtype=float, copy=True)

    def check(self, x, field: str = "x") -> np.ndarray:
        """x as a float array of this space's length; ValueError naming the field otherwise."""
        x = np.asarray(x, dtype=float)
        if x.shape != (self.dim,):
            raise ValueError(f"{field}: the walk engine space ({self.describe()}) has {self.dim} design variables "
                             f"({' '.join(self.names)}), not {x.size}")
        return x

    def describe(self) -> str:
        """One line naming the space, e.g. 'zmp walk engine (7)' or 'zmp walk engine + gyro (11)'."""
        parts = ["zmp walk engine"] + [name for name, on in (("gyro", has_gyro(self.stabilizer)),
                                                            ("step timing", has_step_timing(self.stabilizer)),
                                                            ("heading", has_heading(self.stabilizer))) if on]
        return f"{' + '.join(parts)} ({self.dim})"


def design_space(value: dict | None):
    """The design space a stored mapping names (a params file's `space`, a problem key's, a `[gait]` table):
    its `family` key picks gait.space.GaitSpace ("paper", the default) or ZmpSpace ("zmp"); None is the
    paper's own. ValueError naming the field for anything else."""
    if value is None:
        return PAPER_SPACE
    value = dict(value)
    family = check_choice("family", value.pop("family", "paper"), FAMILIES)
    return ZmpSpace(**value) if family == "zmp" else GaitSpace(**value)
