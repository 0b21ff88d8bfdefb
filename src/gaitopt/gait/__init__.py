"""Trigonometric gait functions of the paper (Eq. 1-9) and their mapping to the leg joints."""

from .functions import (
    CROUCH_DEG,
    CYCLE_S,
    JOIN_S,
    LEG_COMMAND_NAMES,
    OMEGA_RAD_S,
    PARAMETER_NAMES,
    WALK_S,
    crouch_design,
    gait_functions,
    leg_commands,
    trig,
)

__all__ = [
    "CROUCH_DEG",
    "CYCLE_S",
    "JOIN_S",
    "LEG_COMMAND_NAMES",
    "OMEGA_RAD_S",
    "PARAMETER_NAMES",
    "WALK_S",
    "crouch_design",
    "gait_functions",
    "leg_commands",
    "trig",
]
