"""Integrator, solver and contact settings of a walk, and how they are written into a model.

Every number that decides the physics of a walk is a field here, so that any gait can be
re-simulated under any setting (`--config FILE`, table `[simulation]`). The defaults are chosen
by the fidelity study (`benchmarks/fidelity.py`, `docs/fidelity.md`):

- elliptic friction cone with impratio 10 and the Newton solver at a small tolerance: MuJoCo's
  documented configuration against slip. The pyramidal cone's tangent axes are world x and y,
  so its grip depends on the direction of the slide (0.8 along x or y, about 0.57 diagonally),
  which an optimizer learns to exploit; the elliptic cone grips the same in every direction.
- condim 3 at the soles: each foot touches the floor at several points, whose tangential
  friction already resists a twist of the foot about the vertical.
- sole contact solref/solimp: MuJoCo's defaults (time constant 20 ms, critical damping), a
  hard enough floor for a 1.5 kg robot (a few tenths of a mm of penetration when standing).

Servo commands are continuous by default. `command_period_s = 0.02` holds each for one 20 ms ICS
frame (the gait's value at the middle of the frame), exactly what `gaitopt export` sends, so
that a gait optimized that way is the walk the exported frames replay. It is not the default:
held commands step the servo torque every 20 ms, and with the model's fast servo (time constants
of 1-3 ms) that makes walks far less converged (dt/2 p90 of yaw 10 deg instead of 2.9,
docs/fidelity.md). The real servo's response to a frame is what `gaitopt sysid` identifies.

Sparse constraint Jacobian: the same numbers, about half the cost of the dense one (measured
in benchmarks/sim_speed.py --profile).

- RK4 at 1 ms: the servo loop (reflected rotor inertia 2e-4 kg*m^2 against a 20 N*m/rad position
  gain and a 0.18 N*m*s/rad back-EMF slope) has time constants of 1-3 ms, which first-order
  integrators do not resolve at 1-2 ms (their dt/2 changes reach degrees of yaw); RK4 at 1 ms
  keeps the p90 of the dt/2 change within 5 mm forward and lateral over the fidelity gait set
  (yaw p90 2.9 deg: the target of 1 deg is not met, see docs/fidelity.md), at the cost per walk
  of the former pyramidal RK4 1 ms default thanks to the sparse Jacobian.

The walk is sampled every 0.02 s whatever the step (the paper's sampling), so the step must
divide 0.02 s.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import mujoco

from ..errors import check_choice, check_number
from ..gait.functions import JOIN_S, WALK_S
from ..robot.parameters import FLOOR_FRICTION, TORSIONAL_FRICTION_M

#: Sampling period of the walk record, s (paper: one step = 0.02 s).
SAMPLE_S = 0.02
#: Samples in a full walk (4.8 s / 0.02 s), the paper's N for a walk that completes.
FULL_SAMPLES = round(WALK_S / SAMPLE_S)

INTEGRATORS = {
    "euler": mujoco.mjtIntegrator.mjINT_EULER,
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
    "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
    "rk4": mujoco.mjtIntegrator.mjINT_RK4,
}
CONES = {"pyramidal": mujoco.mjtCone.mjCONE_PYRAMIDAL, "elliptic": mujoco.mjtCone.mjCONE_ELLIPTIC}
SOLVERS = {"pgs": mujoco.mjtSolver.mjSOL_PGS, "cg": mujoco.mjtSolver.mjSOL_CG, "newton": mujoco.mjtSolver.mjSOL_NEWTON}
CONDIMS = (1, 3, 4, 6)

#: Allowed range of the physical values of a setting, by SimSettings field: (low, high), inclusive,
#: in the field's unit. `SimSettings` checks them, and a run config's [simulation] and [search]
#: tables (config.py) and a perturbation's floor friction (simulation.perturbations) use the same.
RANGES = {
    "timestep_s": (1e-5, 0.005),
    #: Sliding friction of sole on floor, -: from ice (about 0.02) to rubber on rubber (up to 3).
    "floor_friction": (1e-3, 3.0),
    "torsional_friction_m": (0.0, 0.1),
    "command_period_s": (0.0, 0.1),
    "impratio": (1.0, 1000.0),
}


def check_range(name: str, value: float, unit: str = "") -> float:
    """`value` when RANGES[name] holds it, else errors.check_number's one-line InputError."""
    return check_number(name, value, *RANGES[name], unit=unit)


JACOBIANS = {"dense": mujoco.mjtJacobian.mjJAC_DENSE, "sparse": mujoco.mjtJacobian.mjJAC_SPARSE,
             "auto": mujoco.mjtJacobian.mjJAC_AUTO}


@dataclass(frozen=True)
class SimSettings:
    """The physics of a walk. Units: s, m, dimensionless friction coefficients."""

    #: Integrator time step, s; must divide the 0.02 s sample period.
    timestep_s: float = 0.001
    integrator: str = "rk4"
    #: Friction cone: "elliptic" (same grip in every direction) or "pyramidal".
    cone: str = "elliptic"
    #: Ratio of frictional to normal constraint impedance (MuJoCo `impratio`); > 1 stiffens friction.
    impratio: float = 10.0
    solver: str = "newton"
    #: Constraint Jacobian storage: "sparse" is bit-identical here and about 2x faster for the toed
    #: foot (43 dofs, up to 48 contacts) than the "dense" that "auto" picks below 60 dofs.
    jacobian: str = "sparse"
    #: Constraint solver iterations (upper bound; the solver stops at `tolerance`).
    iterations: int = 50
    #: Constraint solver tolerance (relative cost improvement).
    tolerance: float = 1e-8
    #: Noslip post-processing iterations (0: off).
    noslip_iterations: int = 0
    #: Sliding friction of sole on floor, - (robot.parameters.FLOOR_FRICTION: the nominal floor).
    floor_friction: float = FLOOR_FRICTION
    #: Torsional friction of a sole contact, m (used with condim 4 or 6).
    torsional_friction_m: float = TORSIONAL_FRICTION_M
    #: Contact dimensionality of the soles: 3 slide, 4 adds torsion, 6 adds rolling.
    condim: int = 3
    #: Sole-floor contact solref: time constant s, damping ratio.
    solref: tuple = (0.02, 1.0)
    #: Sole-floor contact solimp: dmin, dmax, width m, midpoint, power.
    solimp: tuple = (0.9, 0.95, 0.001, 0.5, 2.0)
    #: Servo command period, s: each command is held for one period, as the robot's controller sends
    #: one ICS frame per period (`gaitopt export` writes the same frames). 0 (the default): a
    #: continuous command, the servo's own smoothing of the frames being unidentified.
    command_period_s: float = 0.0
    #: Joining window of the gait schedule, s (see gait.functions).
    join_s: float = JOIN_S
    duration_s: float = WALK_S
    sample_s: float = SAMPLE_S

    def __post_init__(self):
        for name, table in (("integrator", INTEGRATORS), ("cone", CONES), ("solver", SOLVERS), ("jacobian", JACOBIANS)):
            check_choice(name, getattr(self, name), table)
        check_range("timestep_s", self.timestep_s, "s")
        ratio = self.sample_s / self.timestep_s
        if abs(ratio - round(ratio)) > 1e-6:
            raise ValueError(f"timestep_s: {self.timestep_s} s does not divide the sample period {self.sample_s} s")
        check_range("floor_friction", self.floor_friction)
        check_range("torsional_friction_m", self.torsional_friction_m, "m")
        check_range("command_period_s", self.command_period_s, "s")
        check_range("impratio", self.impratio)
        check_choice("condim", self.condim, CONDIMS)
        if len(self.solref) != 2 or len(self.solimp) != 5:
            raise ValueError("solref/solimp: expected 2 and 5 numbers")
        # Tuples from TOML arrive as lists: keep the dataclass hashable.
        object.__setattr__(self, "solref", tuple(float(v) for v in self.solref))
        object.__setattr__(self, "solimp", tuple(float(v) for v in self.solimp))

    @property
    def steps_per_sample(self) -> int:
        """Physics steps between two samples."""
        return round(self.sample_s / self.timestep_s)

    @property
    def n_samples(self) -> int:
        """Samples in a walk (240 for 4.8 s at 0.02 s)."""
        return round(self.duration_s / self.sample_s)

    @property
    def n_steps(self) -> int:
        """Physics steps in a walk."""
        return self.n_samples * self.steps_per_sample

    def halved(self) -> "SimSettings":
        """The same settings at half the time step."""
        return replace(self, timestep_s=self.timestep_s / 2)

    def other_contact_model(self) -> "SimSettings":
        """The model-form check: the other friction cone, each at its usual companion settings.

        Elliptic (anti-slip, impratio 10) swaps to MuJoCo's default contact model, the pyramidal
        cone at impratio 1; pyramidal swaps to the elliptic cone at impratio 10.
        """
        if self.cone == "elliptic":
            return replace(self, cone="pyramidal", impratio=1.0)
        return replace(self, cone="elliptic", impratio=10.0)

    def describe(self) -> str:
        """One line naming the physics, for reports and every printed gait."""
        return (f"{self.integrator} {self.timestep_s * 1e3:g} ms, {self.cone} cone, impratio {self.impratio:g}, "
                f"{self.solver} tol {self.tolerance:g}, friction {self.floor_friction:g}, condim {self.condim}")


def sole_floor_geoms(model: mujoco.MjModel) -> list[int]:
    """The geoms that carry the sole-floor contact parameters: the floor, then every sole (priority > 0).

    Soles carry priority 1, so a sole-floor contact takes the sole's parameters; the floor gets the
    same ones so that the written MJCF reads the same either way. `apply_settings` writes a setting's
    friction into them, and a perturbed walk its own (simulation.perturbations.model_fields).
    """
    return [model.geom("floor").id] + [g for g in range(model.ngeom) if model.geom_priority[g] > 0]


def apply_settings(model: mujoco.MjModel, s: SimSettings) -> None:
    """Write the settings into a compiled model (options, and the sole and floor contact parameters)."""
    model.opt.timestep = s.timestep_s
    model.opt.integrator = INTEGRATORS[s.integrator]
    model.opt.cone = CONES[s.cone]
    model.opt.impratio = s.impratio
    model.opt.solver = SOLVERS[s.solver]
    model.opt.jacobian = JACOBIANS[s.jacobian]
    model.opt.iterations = s.iterations
    model.opt.tolerance = s.tolerance
    model.opt.noslip_iterations = s.noslip_iterations
    for g in sole_floor_geoms(model):
        model.geom_friction[g, 0] = s.floor_friction
        model.geom_friction[g, 1] = s.torsional_friction_m
        model.geom_condim[g] = s.condim
        model.geom_solref[g] = s.solref
        model.geom_solimp[g] = s.solimp
