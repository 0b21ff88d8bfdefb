"""The Kondo KHR-3HV humanoid in MuJoCo: parameters, MJCF generation and loading."""

from .model import ModelFacts, load_model, model_facts, robot_params, write_mjcf
from .parameters import (FOOT_NAMES, SERVO_SPEED_LIMIT_RAD_S, SERVO_TORQUE_LIMIT_NM, FootParams, RobotParams,
                         servo_joint_names)

__all__ = [
    "FOOT_NAMES",
    "FootParams",
    "ModelFacts",
    "RobotParams",
    "SERVO_SPEED_LIMIT_RAD_S",
    "SERVO_TORQUE_LIMIT_NM",
    "load_model",
    "model_facts",
    "robot_params",
    "servo_joint_names",
    "write_mjcf",
]
