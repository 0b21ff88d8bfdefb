"""Physical parameters of the Kondo KHR-3HV and of the paper's feet.

Lengths in metres, masses in kg, angles in degrees, torques in N*m (SI inside the model).

Where the numbers come from:
- link lengths, total mass, height, servo torque and speed: the manufacturer's published
  KHR-3HV and KRS-2552RHV specifications (KHR-3HV: 17 servos, 1.46-1.5 kg, about 401 mm tall;
  KRS-2552RHV: 14.0 kgf*cm, 0.14 s per 60 deg at 10.8 V);
- servo mass: KRS-2552RHV datasheet, 41.5 g per servo; every link carries the servos mounted
  on it (the servo case sits on the link nearer the torso, its horn drives the next link);
- brackets, shells, battery and controller: estimates from the KHR-3HV's parts list (aluminium
  brackets of 6-20 g, a 10.8 V NiMH pack of about 140 g, an RCB-4HV board of about 30 g), sized
  so that the total lands in the published 1.46-1.5 kg; see `TORSO_CONTENTS`;
- foot outline, toe widths and torsion-spring stiffness: the reference paper, section 2.1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

DEG = math.pi / 180.0

#: KRS-2552RHV peak torque 14.0 kgf*cm, in N*m.
SERVO_TORQUE_LIMIT_NM = 14.0 * 9.80665 / 100.0
#: KRS-2552RHV no-load speed 0.14 s per 60 deg, in rad/s.
SERVO_SPEED_LIMIT_RAD_S = (60.0 * DEG) / 0.14
#: KRS-2552RHV mass, kg (datasheet: 41.5 g).
SERVO_MASS_KG = 0.0415
#: Supply voltage of the KRS-2552RHV's torque and speed figures, V: 10.8 V, the KHR-3HV's NiMH pack
#: (the servo's operating range is 9-12 V; some copies of its datasheet quote the figures at 11.1 V).
SERVO_SUPPLY_VOLTAGE_V = 10.8
#: KRS-2552RHV stall current, A. The datasheet gives none (only stall torque, no-load speed and voltage),
#: so this is the ideal DC motor's, derived from those three: with R = V / I_s, k_t = tau_s / I_s and the
#: back-EMF slope k_t^2 / R = tau_s / w_0 (the servo model's `kv`), I_s = tau_s w_0 / V (0.95 A). The
#: copper loss (tau / k_t)^2 R = tau^2 w_0 / tau_s then does not depend on the voltage. It ignores gear
#: losses (a real servo draws more at stall): replace it with a measured stall current where known.
SERVO_STALL_CURRENT_A = SERVO_TORQUE_LIMIT_NM * SERVO_SPEED_LIMIT_RAD_S / SERVO_SUPPLY_VOLTAGE_V

#: The nominal floor: sliding friction coefficient of sole on floor, -, and torsional friction of a
#: sole contact, m. The MJCF is written with them and they are `SimSettings`' defaults; a walk's
#: setting writes its own over them (simulation.settings, whose `RANGES` bounds them).
FLOOR_FRICTION = 0.8
TORSIONAL_FRICTION_M = 0.005

#: What the torso carries: (part, mass kg, height of its centre above the hip-roll axis m).
#: The hip-roll, shoulder-pitch and head-yaw servos are mounted in the torso frame.
TORSO_CONTENTS = (
    ("hip-roll servos (2)", 2 * SERVO_MASS_KG, 0.000),
    ("shoulder-pitch servos (2)", 2 * SERVO_MASS_KG, 0.096),
    ("head-yaw servo", SERVO_MASS_KG, 0.130),
    ("battery, 10.8 V NiMH", 0.140, 0.045),
    ("controller board", 0.030, 0.070),
    ("frame, covers and wiring", 0.2965, 0.055),
)


@dataclass(frozen=True)
class ServoParams:
    """Position-servo model: a PD loop whose output saturates at the servo's peak torque."""

    torque_limit_nm: float = SERVO_TORQUE_LIMIT_NM
    speed_limit_rad_s: float = SERVO_SPEED_LIMIT_RAD_S
    #: Proportional gain, N*m/rad: saturates at the torque limit for a 4 deg position error.
    kp_nm_per_rad: float = 20.0
    #: Velocity gain, N*m*s/rad = torque limit / no-load speed (the DC motor's back-EMF slope).
    kv_nms_per_rad: float = SERVO_TORQUE_LIMIT_NM / SERVO_SPEED_LIMIT_RAD_S
    #: Reflected rotor inertia of the geared servo, kg*m^2 (an estimate; also steadies the integrator).
    armature_kgm2: float = 2.0e-4
    #: Passive joint friction, N*m.
    frictionloss_nm: float = 0.005
    #: Latency from a command to the servo acting on it, s (identified with `gaitopt sysid`).
    delay_s: float = 0.0

    # The electrical model (simulation.energy): datasheet figures, not fitted, so not fields.
    @property
    def supply_voltage_v(self) -> float:
        """Supply voltage of the electrical model, V (SERVO_SUPPLY_VOLTAGE_V)."""
        return SERVO_SUPPLY_VOLTAGE_V

    @property
    def stall_current_a(self) -> float:
        """Stall current of the electrical model, A (SERVO_STALL_CURRENT_A: derived, see there)."""
        return SERVO_STALL_CURRENT_A

    @property
    def torque_constant_nm_per_a(self) -> float:
        """Torque per ampere at the output shaft, N*m/A: stall torque / stall current."""
        return self.torque_limit_nm / self.stall_current_a

    @property
    def winding_resistance_ohm(self) -> float:
        """Motor winding resistance, ohm: supply voltage / stall current."""
        return self.supply_voltage_v / self.stall_current_a


#: Allowed range of each ServoParams field, (low, high) inclusive, in the field's unit: checked for a
#: run config's [servo] table (config.py) and a servo.toml (hardware.sysid) alike.
SERVO_RANGES = {
    "torque_limit_nm": (0.01, 100.0),
    "speed_limit_rad_s": (0.01, 1000.0),
    "kp_nm_per_rad": (0.1, 1000.0),
    "kv_nms_per_rad": (0.0, 10.0),
    "armature_kgm2": (0.0, 0.1),
    #: Friction loss above the datasheet's peak torque would hold the servo still.
    "frictionloss_nm": (0.0, SERVO_TORQUE_LIMIT_NM),
    "delay_s": (0.0, 0.2),
}


@dataclass(frozen=True)
class FootParams:
    """Parametric foot: a rigid heel plate and, for the toed foot, toes with two pitch hinges each.

    The paper's foot: 123 mm x 78 mm, heel 95 mm, big toe 22 mm wide, four lesser toes 12 mm wide,
    torsion springs 0.52 N*mm/deg (big toe) and 0.26 N*mm/deg (lesser toes) at rest angle 0.
    """

    length_m: float = 0.123
    width_m: float = 0.078
    heel_length_m: float = 0.095
    #: Distance from the heel's back edge to the ankle axis, m.
    ankle_from_heel_back_m: float = 0.040
    sole_thickness_m: float = 0.004
    #: Toe widths from the medial (inner) side outwards, m; empty for a flat foot.
    toe_widths_m: tuple[float, ...] = (0.022, 0.012, 0.012, 0.012, 0.012)
    #: Hinges per toe (proximal, distal), all about the foot's pitch axis.
    joints_per_toe: int = 2
    big_toe_stiffness_nmm_per_deg: float = 0.52
    lesser_toe_stiffness_nmm_per_deg: float = 0.26
    #: Toe joint range, deg; positive bends the toe up (dorsiflexion).
    toe_range_deg: tuple[float, float] = (-10.0, 70.0)
    toe_damping_nms_per_rad: float = 2.0e-4
    #: Regularising inertia of each toe hinge, kg*m^2 (toe segments weigh about a gram).
    toe_armature_kgm2: float = 1.0e-6
    heel_mass_kg: float = 0.030
    toe_mass_kg: float = 0.010
    rigid: bool = False

    @property
    def toe_length_m(self) -> float:
        """Length of the toes in front of the heel, m."""
        return self.length_m - self.heel_length_m

    @property
    def has_toes(self) -> bool:
        """True when the foot has jointed toes."""
        return not self.rigid and len(self.toe_widths_m) > 0

    def toe_stiffness_nm_per_rad(self, toe_index: int) -> float:
        """Torsion-spring stiffness of toe `toe_index` (0 = big toe), N*m/rad."""
        nmm_per_deg = (
            self.big_toe_stiffness_nmm_per_deg if toe_index == 0 else self.lesser_toe_stiffness_nmm_per_deg
        )
        return nmm_per_deg * 1e-3 / DEG


def toed_foot() -> FootParams:
    """The paper's human-like foot: heel plus five toes, 10 DOF."""
    return FootParams()


def flat_foot() -> FootParams:
    """A rigid plate of the same 123 mm x 78 mm outline, no toe joints."""
    return FootParams(rigid=True)


FOOT_VARIANTS = {"toed": toed_foot, "flat": flat_foot}
#: The feet a robot can have: `--foot`, and `foot` in a config, params or frames file.
FOOT_NAMES = tuple(FOOT_VARIANTS)


@dataclass(frozen=True)
class RobotParams:
    """KHR-3HV body: link lengths (m), masses (kg) and joint ranges (deg)."""

    #: Height of the hip-roll axis above the sole when standing, m (published: hip-pitch axis about 190-194 mm up).
    hip_roll_height_m: float = 0.234
    hip_roll_half_spacing_m: float = 0.0217
    hip_roll_to_pitch_m: float = 0.040
    hip_roll_to_pitch_lateral_m: float = 0.022
    thigh_length_m: float = 0.065
    shank_length_m: float = 0.065
    ankle_pitch_to_roll_m: float = 0.040
    ankle_roll_height_m: float = 0.024
    shoulder_height_m: float = 0.330
    shoulder_half_spacing_m: float = 0.070
    upper_arm_length_m: float = 0.060
    forearm_length_m: float = 0.070
    head_top_m: float = 0.401

    #: Torso mass, kg, and its CoM above the hip-roll axis, m: the sums over TORSO_CONTENTS.
    torso_mass_kg: float = sum(m for _, m, _ in TORSO_CONTENTS)
    torso_com_above_hip_m: float = sum(m * z for _, m, z in TORSO_CONTENTS) / sum(m for _, m, _ in TORSO_CONTENTS)
    #: Head shell (its servo is in the torso), kg.
    head_mass_kg: float = 0.030
    #: Link masses, kg: the servo each link carries plus its bracket.
    shoulder_mass_kg: float = SERVO_MASS_KG + 0.006  # shoulder-roll servo
    upper_arm_mass_kg: float = SERVO_MASS_KG + 0.012  # elbow servo
    forearm_mass_kg: float = 0.025  # hand shell
    hip_mass_kg: float = SERVO_MASS_KG + 0.008  # hip-pitch servo
    thigh_mass_kg: float = SERVO_MASS_KG + 0.020  # knee servo
    shank_mass_kg: float = SERVO_MASS_KG + 0.020  # ankle-pitch servo
    ankle_mass_kg: float = SERVO_MASS_KG + 0.008  # ankle-roll servo

    #: Joint ranges, deg (within the servo's 270 deg span, narrowed by the links' mechanical stops).
    joint_range_deg: dict = field(
        default_factory=lambda: {
            "hip_roll": (-45.0, 45.0),
            "hip_pitch": (-90.0, 110.0),
            "knee_pitch": (-5.0, 140.0),
            "ankle_pitch": (-90.0, 90.0),
            "ankle_roll": (-45.0, 45.0),
            "shoulder_pitch": (-135.0, 135.0),
            "shoulder_roll": (-20.0, 135.0),
            "elbow_pitch": (-135.0, 135.0),
            "head_yaw": (-90.0, 90.0),
        }
    )
    #: Fixed pose of arms and head during a walk, deg.
    arm_pose_deg: dict = field(
        default_factory=lambda: {"shoulder_pitch": 0.0, "shoulder_roll": 5.0, "elbow_pitch": 0.0, "head_yaw": 0.0}
    )
    servo: ServoParams = field(default_factory=ServoParams)
    foot: FootParams = field(default_factory=toed_foot)


LEG_JOINTS = ("hip_roll", "hip_pitch", "knee_pitch", "ankle_pitch", "ankle_roll")
ARM_JOINTS = ("shoulder_pitch", "shoulder_roll", "elbow_pitch")
SIDES = ("left", "right")


def servo_joint_names() -> tuple[str, ...]:
    """The 17 servo joints in actuator order: left leg, right leg, left arm, right arm, head."""
    legs = tuple(f"{side}_{j}" for side in SIDES for j in LEG_JOINTS)
    arms = tuple(f"{side}_{j}" for side in SIDES for j in ARM_JOINTS)
    return legs + arms + ("head_yaw",)
