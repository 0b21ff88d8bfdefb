"""What a design vector can express: the paper's 16 coefficients, optionally widened (issue 11, item 4).

`GaitSpace` names the design variables a gait has and turns a design vector into leg commands.
The default, `PAPER_SPACE`, is Eq. 10 exactly: 16 numbers, the cycle fixed at 1.2 s, open loop. Three
optional extensions add variables after the 16, in this order:

- clearance (`clearance=True`): e3, e4, deg, the sin(2wt) terms of knee pitch and ankle pitch.
  Eq. 1 has only d cos(2wt), so the paper's lift of the foot, once per step, is tied to one
  phase of the swing; e frees that phase (foot clearance where the swing needs it).
- cycle (`free_cycle=True`): cycle_s, s, the gait cycle (the paper fixes omega = 2 pi / 1.2 s).
  The schedule's times stay (0.3, 3.3, 3.6 s), so a shorter cycle takes more steps.
- gyro stabilizer (`stabilizer="gyro"`): four gains, s (deg of command per deg/s of torso rate),
  as on a KHR-3HV with the gyro its owners add: the torso's pitch rate fed to both hip pitches
  and both ankle pitches, its roll rate to both hip rolls and both ankle rolls. The walk's
  controller applies them (simulation.rollout) every `STABILIZER_PERIOD_S` from the gyro reading
  of the period before, and the correction reaches the servos one servo delay later.
  `stabilizer="step"` adds no variables: step timing (simulation.controllers.StepTimer) moves the
  walk on to a step's planned touchdown when the swing foot lands early; "gyro+step" is both.
- foot co-design (`codesign="foot"`): the toed foot's five design variables (robot.foot_design:
  big-toe width ratio, toe length m, heel ratio, ankle position ratio, toe-spring scale), after the
  gait's. `foot_params(x)` is the walk's foot; the simulator sets it through per-walk model fields
  (robot.foot_fields) on its one compiled model. Their neutral values are the paper's foot.

With every extension off and the extras at their neutral values (e = 0, cycle 1.2 s, gains 0) a
widened design walks exactly as its first 16 numbers do in the paper's space.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from ..errors import check_choice
from ..robot.foot_design import FOOT_VARIABLES, foot_params
from ..robot.parameters import FootParams
from .functions import CYCLE_S, LEG_COMMAND_NAMES, PARAMETER_NAMES, leg_commands

#: The walk's feedback: none (open loop), the gyro stabilizer (four gains as design variables), step timing
#: (simulation.controllers.StepTimer: a swing foot that lands early moves the walk on to its touchdown; no
#: design variables), both ("gyro+step"), or the gyro with heading hold ("gyro+heading":
#: simulation.controllers.HeadingHold, the heading integrated from the gyro's yaw rate turns the knees
#: apart; one gain more).
STABILIZERS = ("none", "gyro", "step", "gyro+step", "gyro+heading")
#: The design spaces: the paper's Eq. 1 coefficients (this module) or the ZMP walk engine's parameters (zmp.space).
FAMILIES = ("paper", "zmp")
#: What besides the gait a design vector may design: nothing (the paper) or the toed foot.
CODESIGNS = ("none", "foot")
#: Controller period of the gyro stabilizer and of step timing, s (the rate at which a servo controller
#: mixes the gyro in and reads the feet).
STABILIZER_PERIOD_S = 0.01


def has_gyro(stabilizer: str) -> bool:
    """Whether a STABILIZERS choice feeds the gyro back (its four gains are design variables)."""
    return "gyro" in stabilizer.split("+")


def has_step_timing(stabilizer: str) -> bool:
    """Whether a STABILIZERS choice times the steps by the feet's contacts."""
    return "step" in stabilizer.split("+")


def has_heading(stabilizer: str) -> bool:
    """Whether a STABILIZERS choice holds the heading (its gain is a design variable)."""
    return "heading" in stabilizer.split("+")


def reads_gyro(stabilizer: str) -> bool:
    """Whether a STABILIZERS choice reads the torso gyro (so the gyro's offset perturbs it)."""
    return has_gyro(stabilizer) or has_heading(stabilizer)


#: The extra variables of each extension: name, unit, default bounds (low, high), neutral value.
CLEARANCE_VARIABLES = (("e3", "deg", (-8.0, 8.0), 0.0), ("e4", "deg", (-5.0, 5.0), 0.0))
CYCLE_VARIABLES = (("cycle_s", "s", (0.6, 1.6), CYCLE_S),)
#: Gyro gains: command change (deg) per torso rate (deg/s) of each joint group, s.
GYRO_VARIABLES = (
    ("gyro_pitch_hip_s", "s", (-0.05, 0.05), 0.0),
    ("gyro_pitch_ankle_s", "s", (-0.05, 0.05), 0.0),
    ("gyro_roll_hip_s", "s", (-0.05, 0.05), 0.0),
    ("gyro_roll_ankle_s", "s", (-0.05, 0.05), 0.0),
)
#: Heading hold's gain: knee apart (deg, the left knee + half, the right knee - half) per deg of heading turned
#: (left positive) since the walk began. A 1 deg trim on one knee turns a walk engine's walk by 4-6 deg
#: (zmp seed 0, the verify setting), so a gain near 1 is the scale. Negative only: a gain of +1 doubled the
#: turn of a knee trim where -1 took it back (tests/test_zmp_space.py), and searched over -2..2 at 600 walks
#: sao left it near 0 (seed 0, 2026-12-24).
HEADING_VARIABLES = (("heading_knee", "deg/deg", (-1.0, 0.0), 0.0),)
#: Where the prior designs centre heading hold's gain, deg/deg: added at -0.5 to the gyro's results of seeds
#: 0-4, found without it, it held more of verify's 50 draws in four (94, 92, 88, 84 % against 86, 86, 86, 78 %)
#: and fewer in one (76 against 78 %), and turned less in all five (benchmarks/added_controller.py
#: --controller heading, 2026-12-24).
HEADING_PRIOR_GAIN = -0.5


@dataclass(frozen=True)
class GaitSpace:
    """The design variables of a gait and how they become leg commands (see the module docstring)."""

    #: Add e3, e4 (sin 2wt of knee and ankle pitch), deg.
    clearance: bool = False
    #: Make the gait cycle a design variable, s.
    free_cycle: bool = False
    #: "none" (open loop, the paper), "gyro" (torso-rate feedback with four gains as design variables),
    #: "step" (step timing by the feet's contacts) or "gyro+step" (STABILIZERS).
    stabilizer: str = "none"
    #: "none" (the gait alone) or "foot" (the toed foot's five variables after the gait's, robot.foot_design).
    codesign: str = "none"
    #: Which family of FAMILIES the design space is: always "paper" here (the table `[gait]` carries the
    #: choice; `family = "zmp"` makes a zmp.space.ZmpSpace instead, zmp.space.design_space).
    family: str = "paper"

    #: Where a held command period (`SimSettings.command_period_s` > 0) samples the gait: its middle
    #: (a joint-frames gait, gait.frames, samples the start). Not a field: the same for every space.
    command_sample = "middle"
    #: Where verify's design noise (+-0.5 deg on each of Eq. 1's 16 coefficients) acts: on this space's
    #: coefficients (joint frames and a walk engine take it on their commands, gait.functions.design_error).
    design_noise_on = "coefficients"
    #: The Eq. 1 coefficients the design vector starts with (the bounds of problem.defaults).
    n_coefficients = len(PARAMETER_NAMES)
    #: What `GaitProblem.describe` calls it.
    label = "gait space"

    def __post_init__(self):
        check_choice("stabilizer", self.stabilizer, STABILIZERS)
        check_choice("codesign", self.codesign, CODESIGNS)
        check_choice("family", self.family, ("paper",))  # the walk engine is zmp.space.ZmpSpace

    def _extras(self) -> tuple:
        return ((CLEARANCE_VARIABLES if self.clearance else ()) + (CYCLE_VARIABLES if self.free_cycle else ())
                + (GYRO_VARIABLES if has_gyro(self.stabilizer) else ())
                + (HEADING_VARIABLES if has_heading(self.stabilizer) else ())
                + (FOOT_VARIABLES if self.codesign == "foot" else ()))

    def as_dict(self) -> dict:
        """The space as stored (run identity, problem key, params files): `codesign` only when on, so a
        space without co-design is stored exactly as before it existed."""
        out = asdict(self)
        del out["family"]  # a stored space without `family` is the paper's (zmp.space.design_space)
        if self.codesign == "none":
            del out["codesign"]
        return out

    @property
    def names(self) -> tuple[str, ...]:
        """Every design variable, the paper's 16 first."""
        return PARAMETER_NAMES + tuple(v[0] for v in self._extras())

    @property
    def units(self) -> tuple[str, ...]:
        """The unit of each design variable."""
        return ("deg",) * len(PARAMETER_NAMES) + tuple(v[1] for v in self._extras())

    @property
    def dim(self) -> int:
        """Number of design variables."""
        return len(self.names)

    @property
    def is_paper(self) -> bool:
        """Whether this is Eq. 10 unchanged."""
        return self.dim == len(PARAMETER_NAMES)

    def extra_bounds(self) -> np.ndarray:
        """(dim - 16, 2) default bounds of the extra variables, in their units."""
        return np.array([v[2] for v in self._extras()], dtype=float).reshape(-1, 2)

    def widen(self, x16: np.ndarray) -> np.ndarray:
        """A paper design (16,) in this space: the extras at their neutral values (it walks the same)."""
        x16 = np.asarray(x16, dtype=float)
        return np.concatenate([x16[: len(PARAMETER_NAMES)], [v[3] for v in self._extras()]])

    def value(self, x: np.ndarray, name: str, default: float) -> float:
        """The design variable `name` of x, or `default` when this space has none."""
        return float(x[self.names.index(name)]) if name in self.names else default

    def foot_params(self, x: np.ndarray) -> FootParams | None:
        """The foot x designs (robot.foot_design), or None when the space does not design it (the
        problem's own foot). ValueError naming the variable when a foot value is outside its range."""
        if self.codesign != "foot":
            return None
        x = np.asarray(x, dtype=float)
        return foot_params([x[self.names.index(v[0])] for v in FOOT_VARIABLES])

    def coefficients(self, x: np.ndarray) -> np.ndarray:
        """The gait functions' coefficient matrix (4, 5): a b c d e of roll, hip, knee, ankle, deg."""
        x = np.asarray(x, dtype=float)
        m = np.zeros((4, 5))
        m[:, :4] = x[: len(PARAMETER_NAMES)].reshape(4, 4)
        m[2, 4] = self.value(x, "e3", 0.0)
        m[3, 4] = self.value(x, "e4", 0.0)
        return m

    def cycle_s(self, x: np.ndarray) -> float:
        """The gait cycle of x, s."""
        return self.value(x, "cycle_s", CYCLE_S)

    def gyro_gains_s(self, x: np.ndarray) -> np.ndarray | None:
        """(pitch->hip, pitch->ankle, roll->hip, roll->ankle) gains of x, s; None when open loop."""
        if not has_gyro(self.stabilizer):
            return None
        return np.array([self.value(x, v[0], 0.0) for v in GYRO_VARIABLES])

    def heading_gain(self, x: np.ndarray) -> float | None:
        """Heading hold's gain of x (HEADING_VARIABLES), deg of knee per deg of heading; None without it."""
        if not has_heading(self.stabilizer):
            return None
        return self.value(x, HEADING_VARIABLES[0][0], 0.0)

    def leg_commands_deg(self, x: np.ndarray, t: np.ndarray, join_s: float) -> np.ndarray:
        """The feed-forward leg commands of x at times t (len(t), 10), deg (gait.LEG_COMMAND_NAMES order)."""
        return leg_commands(self.coefficients(x), t, join_s, self.cycle_s(x))

    def joint_commands_deg(self, x: np.ndarray, t: np.ndarray, join_s: float, joints,
                           fixed_deg: dict[str, float], foot: str = "toed") -> np.ndarray:
        """Every joint's feed-forward command at times t (len(t), len(joints)), deg, in the order of `joints`.

        The one map from a design to servo commands: the leg joints follow the gait functions, every
        other joint holds its angle in `fixed_deg` (arms and head). The simulator (actuator order, then
        radians) and the export (servo order, then KRS units) both call it. `foot`: the foot walked (a walk
        engine plans for it, zmp.space; Eq. 1 does not depend on it).
        """
        legs = self.leg_commands_deg(x, np.asarray(t, dtype=float), join_s)
        out = np.empty((len(legs), len(joints)))
        for j, name in enumerate(joints):
            out[:, j] = legs[:, LEG_COMMAND_NAMES.index(name)] if name in LEG_COMMAND_NAMES else fixed_deg[name]
        return out

    def sole_flat(self, X: np.ndarray) -> np.ndarray:
        """Designs X (n, dim) with the ankle pitch terms set to knee - hip (the sole parallel to the pelvis)."""
        X = np.array(X, dtype=float, copy=True)
        X[:, 12:16] = X[:, 8:12] - X[:, 4:8]
        if self.clearance:
            X[:, self.names.index("e4")] = X[:, self.names.index("e3")]  # hip pitch has no e term
        return X

    def check(self, x: np.ndarray, field: str = "x") -> np.ndarray:
        """x as a float array of this space's length; ValueError naming the field otherwise."""
        x = np.asarray(x, dtype=float)
        if x.shape != (self.dim,):
            raise ValueError(f"{field}: this gait space ({self.describe()}) has {self.dim} design variables "
                             f"({' '.join(self.names[16:]) or 'a1 ... d4'}), not {x.size}")
        if self.free_cycle and np.isfinite(self.cycle_s(x)) and not 0.1 <= self.cycle_s(x) <= 10.0:
            raise ValueError(f"{field}: cycle_s = {self.cycle_s(x)} is outside [0.1, 10] s")
        return x

    def describe(self) -> str:
        """One line naming the space, e.g. 'paper (16)' or 'paper + clearance + gyro (22)'."""
        parts = ["paper"] + [name for name, on in (("clearance", self.clearance), ("cycle", self.free_cycle),
                                                   ("gyro", has_gyro(self.stabilizer)),
                                                   ("step timing", has_step_timing(self.stabilizer)),
                                                   ("heading", has_heading(self.stabilizer)),
                                                   ("foot", self.codesign == "foot")) if on]
        return f"{' + '.join(parts)} ({self.dim})"


#: Eq. 10 unchanged: the default.
PAPER_SPACE = GaitSpace()
