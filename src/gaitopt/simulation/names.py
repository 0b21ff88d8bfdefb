"""Named access to the walk model's arrays: every name is looked up once, here.

`ModelIndex.of(model)` resolves the sensors, actuators, joints and bodies a walk reads into
index arrays; `Trajectory` (simulation.trajectory) slices recorded arrays with them, so no other
module spells a sensor name or an address.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from ..gait.functions import LEG_COMMAND_NAMES
from ..robot.parameters import SIDES


@dataclass(frozen=True)
class ModelIndex:
    """Index arrays of one compiled walk model (all models of one foot share them)."""

    #: Sensor name -> slice of sensordata.
    sensor: dict
    #: Leg actuators and their joints' qpos addresses, in gait.LEG_COMMAND_NAMES order.
    leg_actuators: np.ndarray
    leg_qpos: np.ndarray
    #: qpos addresses of each foot's toe joints (2, n_toe_joints); empty for the flat foot.
    toe_qpos: np.ndarray
    #: qpos addresses of every actuated joint, in actuator order.
    actuator_qpos: np.ndarray
    torso_body: int
    #: Position-servo gain of each actuator, N*m/rad, and its torque limit, N*m.
    kp_nm_per_rad: np.ndarray
    torque_limit_nm: np.ndarray
    #: Damping of each actuator's joint, N*m*s/rad: the servo's back-EMF slope kv (robot.mjcf).
    damping_nms_per_rad: np.ndarray

    @classmethod
    def of(cls, model: mujoco.MjModel) -> "ModelIndex":
        """Resolve every name a walk uses in `model`."""
        sensor = {model.sensor(i).name: slice(int(model.sensor_adr[i]), int(model.sensor_adr[i] + model.sensor_dim[i]))
                  for i in range(model.nsensor)}
        qposadr = lambda name: int(model.jnt_qposadr[model.joint(name).id])  # noqa: E731
        toes = [[int(model.jnt_qposadr[j]) for j in range(model.njnt)
                 if model.joint(j).name.startswith(f"{side}_toe")] for side in SIDES]
        actuator_joint = model.actuator_trnid[:, 0]
        return cls(
            sensor=sensor,
            leg_actuators=np.array([model.actuator(n).id for n in LEG_COMMAND_NAMES]),
            leg_qpos=np.array([qposadr(n) for n in LEG_COMMAND_NAMES]),
            toe_qpos=np.array(toes, dtype=int).reshape(2, -1),
            actuator_qpos=np.array([int(model.jnt_qposadr[j]) for j in actuator_joint]),
            torso_body=int(model.body("torso").id),
            kp_nm_per_rad=model.actuator_gainprm[:, 0].copy(),
            torque_limit_nm=model.actuator_forcerange[:, 1].copy(),
            damping_nms_per_rad=model.dof_damping[model.jnt_dofadr[actuator_joint]].copy(),
        )

    def columns(self, sensordata: np.ndarray, name: str) -> np.ndarray:
        """The columns of sensor `name` in recorded sensordata (..., nsensordata)."""
        return sensordata[..., self.sensor[name]]

    def torque_columns(self) -> np.ndarray:
        """sensordata columns of the actuator-force sensors, in actuator order."""
        names = [n for n in self.sensor if n.startswith("torque_")]
        return np.array([self.sensor[n].start for n in names])
