"""One simulated walk, kept at the physics rate: everything the metrics, figures and replay read.

The named views are computed once per trajectory (cached); the records themselves are never changed.

A `Trajectory` holds the raw records of a rollout (time, qpos, the commands, sensordata), one
row per physics step with the initial state as row 0, and gives named views of them in SI units
(m, s, N, rad) through a `ModelIndex`. Nothing here simulates or scores: metrics are pure
functions of a trajectory (simulation.metrics).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from ..gait.functions import CYCLE_S
from ..robot.parameters import FootParams, ServoParams
from .energy import cop_along_foot_m, servo_motion, spring_energy_j
from .metrics import foot_corners_xy, tilt_deg, yaw_deg
from .names import ModelIndex
from .settings import SimSettings

#: A foot counts as touching the floor above this normal force, N (about 1 % of body weight).
CONTACT_FORCE_N = 0.15


@dataclass
class Trajectory:
    """A walk, a row per physics step including t = 0."""

    foot: str
    settings: SimSettings
    index: ModelIndex = field(repr=False)
    foot_params: FootParams = field(repr=False)
    #: Time of each row, s.
    time_s: np.ndarray = field(repr=False)
    #: Generalized positions (rows, nq).
    qpos: np.ndarray = field(repr=False)
    #: Servo commands in force from each row to the next (rows, nu), rad (last row repeats).
    ctrl: np.ndarray = field(repr=False)
    sensordata: np.ndarray = field(repr=False)
    #: Samples (0.02 s) completed before the walk ended (240 for a whole walk).
    samples: int = 0
    #: Why the walk ended early ("" when it completed).
    failure: str = ""
    total_mass_kg: float = 0.0
    #: Design vector walked, deg (empty for a plain control sequence).
    x: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    #: Wall time of the rollout that made this walk, its share of the batch, s.
    wall_s: float = 0.0
    #: Gait cycle of the walked design, s (two steps per cycle).
    cycle_s: float = CYCLE_S
    #: The servo model walked (its datasheet figures give the electrical estimate).
    servo_params: ServoParams = field(default_factory=ServoParams, repr=False)

    # -- time ------------------------------------------------------------------------------
    @property
    def dt_s(self) -> float:
        """Physics time step, s."""
        return self.settings.timestep_s

    @property
    def valid_steps(self) -> int:
        """Physics steps recorded after t = 0."""
        return len(self.time_s) - 1

    @property
    def duration_s(self) -> float:
        """Length of the recorded motion, s."""
        return float(self.time_s[-1])

    @property
    def completed(self) -> bool:
        """Whether every sample of the walk was simulated."""
        return self.samples == self.settings.n_samples

    def index_at(self, t_s: float) -> int:
        """Row nearest to time t, s (clamped to the recording)."""
        return int(min(max(round(t_s / self.dt_s), 0), len(self.time_s) - 1))

    @property
    def sample_rows(self) -> np.ndarray:
        """Rows of the 0.02 s samples, t = 0 included (samples + 1 rows)."""
        return np.arange(self.samples + 1) * self.settings.steps_per_sample

    # -- body ------------------------------------------------------------------------------
    def _sensor(self, name: str) -> np.ndarray:
        return self.index.columns(self.sensordata, name)

    @cached_property
    def com_m(self) -> np.ndarray:
        """Whole-body CoM, world m (rows, 3)."""
        return self._sensor("com")

    @cached_property
    def torso_quat(self) -> np.ndarray:
        """Torso orientation, unit quaternion w x y z (rows, 4)."""
        return self._sensor("torso_quat")

    @property
    def torso_tilt_deg(self) -> np.ndarray:
        """Angle between the torso's z axis and the vertical (rows,), deg."""
        return tilt_deg(self.torso_quat)

    # -- feet ------------------------------------------------------------------------------
    def _feet(self, suffix: str) -> np.ndarray:
        return np.stack([self._sensor(f"left_{suffix}"), self._sensor(f"right_{suffix}")], axis=1)

    @cached_property
    def sole_pos_m(self) -> np.ndarray:
        """Sole point (under the ankle) of each foot, world m (rows, 2, 3)."""
        return self._feet("foot_pos")

    @property
    def sole_xy_m(self) -> np.ndarray:
        """Sole point of each foot, world xy m (rows, 2, 2)."""
        return self.sole_pos_m[..., :2]

    @cached_property
    def foot_xaxis(self) -> np.ndarray:
        """Unit x axis (heel to toe) of each foot's sole, world (rows, 2, 3)."""
        return self._feet("foot_xaxis")

    @cached_property
    def foot_heading_rad(self) -> np.ndarray:
        """Heading of each foot about world z (rows, 2), rad."""
        xaxis = self.foot_xaxis
        return np.arctan2(xaxis[..., 1], xaxis[..., 0])

    @cached_property
    def sole_vel_m_s(self) -> np.ndarray:
        """Velocity of each sole point, world m/s (rows, 2, 3)."""
        return self._feet("foot_vel")

    @cached_property
    def sole_angvel_rad_s(self) -> np.ndarray:
        """Angular velocity of each foot, world rad/s (rows, 2, 3)."""
        return self._feet("foot_angvel")

    @cached_property
    def foot_force_n(self) -> np.ndarray:
        """Normal force of the floor on each foot (rows, 2: left, right), N."""
        return np.abs(self._feet("foot_contact")[..., 3])

    @cached_property
    def heel_force_n(self) -> np.ndarray:
        """Normal force of the floor on each heel plate (rows, 2), N (the whole foot when flat)."""
        return np.abs(self._feet("heel_contact")[..., 3])

    @cached_property
    def toe_force_n(self) -> np.ndarray:
        """Normal force on each foot's toes (rows, 2), N: the foot's minus its heel's."""
        return np.maximum(self.foot_force_n - self.heel_force_n, 0.0)

    @cached_property
    def foot_cop_m(self) -> np.ndarray:
        """Centre of pressure of each foot, world xy m (rows, 2, 2); the sensor's net-force point."""
        return self._feet("foot_contact")[..., 4:6]

    @cached_property
    def contact(self) -> np.ndarray:
        """Whether each foot touches the floor (rows, 2): normal force above CONTACT_FORCE_N."""
        return self.foot_force_n > CONTACT_FORCE_N

    @cached_property
    def cop_m(self) -> np.ndarray:
        """Centre of pressure of both feet together, world xy m (rows, 2); NaN when no foot touches."""
        force = np.where(self.contact, self.foot_force_n, 0.0)
        total = force.sum(axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            cop = (force[..., None] * np.nan_to_num(self.foot_cop_m)).sum(axis=1) / total[:, None]
        cop[total <= 0.0] = np.nan
        return cop

    @cached_property
    def cop_along_foot_m(self) -> np.ndarray:
        """Each foot's CoP measured from its heel's back edge along the sole (rows, 2), m; NaN off the floor."""
        along = cop_along_foot_m(self.foot_cop_m, self.sole_pos_m, self.foot_xaxis,
                                 self.foot_params.ankle_from_heel_back_m)
        return np.where(self.contact, along, np.nan)

    @property
    def foot_outline_m(self) -> tuple:
        """Foot outline around the sole point: back, front, half width, m."""
        f = self.foot_params
        return (f.ankle_from_heel_back_m, f.length_m - f.ankle_from_heel_back_m, f.width_m / 2)

    def support_polygons(self, row: int) -> list[np.ndarray]:
        """Outline corners (4, 2) world xy m of each foot touching the floor at a row."""
        back, front, half = self.foot_outline_m
        return [foot_corners_xy(self.sole_xy_m[row, k], self.foot_heading_rad[row, k], back, front, half)
                for k in range(2) if self.contact[row, k]]

    def toe_angles_deg(self) -> np.ndarray:
        """Toe joint angles (rows, 2 feet, joints per foot), deg; positive bends a toe up."""
        return np.degrees(self.qpos[:, self.index.toe_qpos])

    @property
    def toe_stiffness_nm_per_rad(self) -> np.ndarray:
        """Torsion-spring stiffness of each toe joint (2 feet, joints per foot), N*m/rad, from the foot's parameters."""
        f = self.foot_params
        n = self.index.toe_qpos.shape[1]
        per_joint = [f.toe_stiffness_nm_per_rad(j // f.joints_per_toe) for j in range(n)]
        return np.tile(np.array(per_joint, dtype=float), (2, 1))

    @cached_property
    def toe_spring_energy_j(self) -> np.ndarray:
        """Energy in each toe joint's spring, 1/2 k theta^2 (rows, 2, joints per foot), J."""
        return spring_energy_j(self.toe_stiffness_nm_per_rad, self.qpos[:, self.index.toe_qpos])

    # -- servos ----------------------------------------------------------------------------
    @property
    def leg_commanded_deg(self) -> np.ndarray:
        """Leg joint targets sent to the servos (rows, 10), deg, in gait.LEG_COMMAND_NAMES order."""
        return np.degrees(self.ctrl[:, self.index.leg_actuators])

    @property
    def leg_measured_deg(self) -> np.ndarray:
        """Leg joint angles reached (rows, 10), deg, same columns."""
        return np.degrees(self.qpos[:, self.index.leg_qpos])

    @cached_property
    def demanded_torque_nm(self) -> np.ndarray:
        """Torque each servo's position loop asks for, kp * (command - angle), before its limit (rows, nu), N*m."""
        return self.index.kp_nm_per_rad * (self.ctrl - self.qpos[:, self.index.actuator_qpos])

    @property
    def actuator_force_nm(self) -> np.ndarray:
        """Torque each servo delivers, after its limit (rows, nu), N*m."""
        return self.sensordata[:, self.index.torque_columns()]

    @cached_property
    def _servo_motion(self) -> tuple[np.ndarray, np.ndarray]:
        angle = self.qpos[:, self.index.actuator_qpos]
        return servo_motion(angle, self.ctrl, self.actuator_force_nm, self.dt_s, self.index.damping_nms_per_rad,
                            self.index.torque_limit_nm)

    @property
    def servo_velocity_rad_s(self) -> np.ndarray:
        """Mean angular velocity of each servo joint over each physics step (rows - 1, nu), rad/s; row k: the
        step from row k to row k + 1."""
        return self._servo_motion[1]

    @property
    def servo_torque_nm(self) -> np.ndarray:
        """The motor's torque of each servo over each physics step (rows - 1, nu), N*m: the actuator's force
        less the back-EMF slope times the velocity (simulation.energy)."""
        return self._servo_motion[0]

    @property
    def servo_power_w(self) -> np.ndarray:
        """Mechanical power of each servo over each physics step (rows - 1, nu), W: torque * velocity."""
        torque, velocity = self._servo_motion
        return torque * velocity

    def heading_deg(self) -> np.ndarray:
        """Torso heading about world z, unwrapped (rows,), deg."""
        return np.degrees(np.unwrap(np.radians(yaw_deg(self.torso_quat))))

    def describe(self) -> str:
        """One line: foot, samples, settings."""
        return f"{self.foot} foot, {self.samples} samples, {self.settings.describe()}"

