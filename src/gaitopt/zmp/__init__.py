"""The conventional method beside the paper's: a ZMP walk of the KHR-3HV planned with Rhoban's placo.

- `plan.py`: placo's footstep planner, LIPM walk pattern generator and whole-body IK on the robot's
  URDF (robot.urdf), solved at the servo frame rate (20 ms); the planned CoM, ZMP and supports.
- `commands.py`: the planned joint trajectory as a full command sequence for
  `WalkSimulator.simulate` (crouch from the `home` pose, walk, stand up, hold).
- `fit.py`: least-squares projection of a walk's hip roll and hip / knee / ankle pitch onto the
  paper's Eq. 1 (its 16 coefficients of Eq. 10), exact for a pure Eq. 1 signal.

- `space.py`: the walk engine's parameters as a design space, the package's default (config.DEFAULT_SPACE).

placo is a dependency, imported only where a walk is planned; `fit.py` and `commands.py` need only numpy,
and everything that needs placo calls `require_placo()`, which raises a one-line error without it.
"""

from __future__ import annotations

from ._placo import PLACO_VERSION, require_placo
from .commands import zmp_controls, zmp_leg_commands_deg
from .fit import fit_eq1, fit_walk
from .plan import ZmpParams, ZmpWalk, plan_walk

__all__ = ["PLACO_VERSION", "ZmpParams", "ZmpWalk", "fit_eq1", "fit_walk", "plan_walk", "require_placo",
           "zmp_controls", "zmp_leg_commands_deg"]
