"""Realistic hardware and environment error, one `Perturbation` per walk, reproducible by seed.

A perturbation changes a walk in three places, each a pure function here:
- the design vector (`design_noise_deg`: a servo's command resolution and trim drift),
- the servo commands (`perturbed_controls`: delay, per-servo trim, backlash),
- the model (`model_fields`: floor friction, link masses, servo gain and supply voltage),
plus an optional lateral push on the torso (`push_forces`).

`PerturbationRanges` is the distribution of `gaitopt verify` and of the robust objective; its
ranges follow what the field randomizes for small humanoids (friction 0.4-1.0, link masses
+-10 %, position gain +-20 %) and what a KHR-3HV owner measures on real servos:

| factor      | range                                   | models                                   |
| ----------- | --------------------------------------- | ---------------------------------------- |
| design      | +-0.5 deg on each of the 16 coefficients | command quantisation, calibration drift  |
| friction    | floor friction 0.4 .. 1.0               | floors from tiles to carpet              |
| mass        | each link x 0.9 .. 1.1 (mass, inertia)  | cables, screws, a different battery      |
| delay       | 5 .. 30 ms                              | ICS bus and servo latency                |
| gain        | position gain x 0.8 .. 1.2              | servo stretch/punch settings             |
| trim        | +-1 deg per servo, independent          | horn spline and trim error               |
| backlash    | 0 .. 0.5 deg of play per servo          | gear train play (a play operator)        |
| torque      | torque limit x 0.9 .. 1.1               | supply voltage 10.8 V +-10 %             |
| gyro        | +-2 deg/s offset on each rate axis      | a MEMS gyro's zero-rate offset           |

The gyro offset only acts on a stabilized gait (gait.space); it is drawn from its own stream
(seed, 1), so adding it left every other factor's draws as they were. A stabilized gait's
feedback also passes through the servo delay: it reaches the joints `servo_delay_s` (plus the
servo model's delay) after the reading it comes from.

Pushes are not part of the joint draw: verify scores them apart, as the largest lateral impulse
a gait survives.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

import numpy as np

from ..errors import check_choice
from .settings import check_range


@dataclass(frozen=True)
class Perturbation:
    """Changes to the nominal walk; every default is "no change". Units deg, s, N."""

    design_noise_deg: tuple = ()
    servo_delay_s: float = 0.0
    #: Added to each actuator's command, deg, in actuator order (empty: none).
    trim_deg: tuple = ()
    #: Half-width of each servo's play, deg (a play operator on its command).
    backlash_deg: float = 0.0
    #: Scale of the servos' position gain.
    servo_gain_scale: float = 1.0
    #: Scale of the servos' torque limit (supply voltage).
    torque_scale: float = 1.0
    #: Absolute floor friction; None keeps the setting's.
    floor_friction: float | None = None
    #: Per-body mass and inertia scale, in body order (empty: none).
    mass_scale: tuple = ()
    #: Lateral force on the torso, N, and torque about the vertical, N*m, from push_start_s for push_duration_s.
    push_n: float = 0.0
    push_yaw_nm: float = 0.0
    push_start_s: float = 1.5
    push_duration_s: float = 0.1
    #: Offset of the torso gyro's roll, pitch and yaw rates, deg/s (empty: none); read by a stabilizer only.
    gyro_bias_deg_s: tuple = ()

    def __post_init__(self):
        if self.floor_friction is not None:
            check_range("floor_friction", self.floor_friction)

    @property
    def changes_model(self) -> bool:
        """Whether the walk needs per-simulation model fields."""
        return (self.servo_gain_scale != 1.0 or self.torque_scale != 1.0 or self.floor_friction is not None
                or bool(self.mass_scale))


NOMINAL = Perturbation()


@dataclass(frozen=True)
class PerturbationRanges:
    """The distribution of perturbations (see the module's table)."""

    design_noise_deg: float = 0.5
    friction: tuple = (0.4, 1.0)
    mass: float = 0.1
    delay_s: tuple = (0.005, 0.030)
    gain: float = 0.2
    trim_deg: float = 1.0
    backlash_deg: float = 0.5
    torque: float = 0.1
    gyro_bias_deg_s: float = 2.0

    def __post_init__(self):
        for value in self.friction:  # floor friction is drawn, not scaled: it must be a floor's
            check_range("floor_friction", value)
        for name in ("friction", "delay_s"):
            low, high = getattr(self, name)
            if low > high:
                raise ValueError(f"{name} = [{low}, {high}] must have low <= high")

    def is_stock(self) -> bool:
        """Whether these are the default ranges, a stock robot's (else a run's own hardware error)."""
        return self == PerturbationRanges()

    def describe(self) -> str:
        """The ranges that differ from the defaults, e.g. "perturbations trim_deg 0.5" ("" at the defaults)."""
        stock = PerturbationRanges()
        changed = [f"{f.name} {getattr(self, f.name)}" for f in fields(self) if getattr(self, f.name) != getattr(stock, f.name)]
        return "perturbations " + ", ".join(changed) if changed else ""


#: Factor name -> the Perturbation fields it draws.
FACTORS = {
    "design": ("design_noise_deg",),
    "friction": ("floor_friction",),
    "mass": ("mass_scale",),
    "delay": ("servo_delay_s",),
    "gain": ("servo_gain_scale",),
    "trim": ("trim_deg",),
    "backlash": ("backlash_deg",),
    "torque": ("torque_scale",),
    "gyro": ("gyro_bias_deg_s",),
}


def draw_perturbations(n: int, nbody: int, nu: int, seed: int,
                       ranges: PerturbationRanges = PerturbationRanges()) -> list[Perturbation]:
    """n joint draws of every factor, reproducible by seed (the same seed gives the same list)."""
    rng = np.random.default_rng(seed)
    gyro = np.random.default_rng([seed, 1]).uniform(-ranges.gyro_bias_deg_s, ranges.gyro_bias_deg_s, (n, 3))
    out = []
    for k in range(n):
        masses = 1.0 + rng.uniform(-ranges.mass, ranges.mass, nbody)
        masses[0] = 1.0  # the world body
        out.append(Perturbation(
            design_noise_deg=tuple(rng.uniform(-ranges.design_noise_deg, ranges.design_noise_deg, 16).tolist()),
            servo_delay_s=float(rng.uniform(*ranges.delay_s)),
            trim_deg=tuple(rng.uniform(-ranges.trim_deg, ranges.trim_deg, nu).tolist()),
            backlash_deg=float(rng.uniform(0.0, ranges.backlash_deg)),
            servo_gain_scale=float(1.0 + rng.uniform(-ranges.gain, ranges.gain)),
            torque_scale=float(1.0 + rng.uniform(-ranges.torque, ranges.torque)),
            floor_friction=float(rng.uniform(*ranges.friction)),
            mass_scale=tuple(masses.tolist()),
            gyro_bias_deg_s=tuple(gyro[k].tolist()),
        ))
    return out


def only_factor(p: Perturbation, factor: str) -> Perturbation:
    """The part of a joint draw that belongs to one factor; everything else nominal."""
    check_choice("factor", factor, FACTORS)
    keep = FACTORS[factor]
    return replace(NOMINAL, **{f.name: getattr(p, f.name) for f in fields(p) if f.name in keep})


def without_factor(p: Perturbation, factor: str) -> Perturbation:
    """A joint draw with one factor put back to nominal and every other factor as drawn (what a gait
    would hold if that error were removed, e.g. trims set by hand)."""
    check_choice("factor", factor, FACTORS)
    return replace(p, **{name: getattr(NOMINAL, name) for name in FACTORS[factor]})


def play_operator(command: np.ndarray, half_width: float) -> np.ndarray:
    """Backlash: the output follows the command only once the play of +-half_width is taken up.

    command (n_steps, k); the output starts at the first command and lags it by half_width
    after every reversal (the classical play hysteresis), same units as the command.
    """
    if half_width <= 0.0:
        return command
    out = np.empty_like(command)
    y = command[0].copy()
    for k, u in enumerate(command):
        y = np.clip(y, u - half_width, u + half_width)
        out[k] = y
    return out


def perturbed_controls(ctrl_rad: np.ndarray, p: Perturbation) -> np.ndarray:
    """Servo commands (n_steps, nu), rad, with the perturbation's trim and backlash applied.

    The delay is applied where the commands are computed (a shift of the command time).
    """
    out = ctrl_rad
    if p.trim_deg:
        out = out + np.radians(np.asarray(p.trim_deg))
    if p.backlash_deg:
        out = play_operator(out, np.radians(p.backlash_deg))
    return out


def model_fields(p: Perturbation, nominal: dict) -> dict:
    """Per-simulation model arrays for a perturbation, from the nominal ones, by MjModel field name.

    `nominal` holds copies of geom_friction, body_mass, body_inertia, actuator_gainprm,
    actuator_biasprm, actuator_forcerange and the boolean mask `sole_geoms` (soles and floor).
    """
    out = {}
    friction = nominal["geom_friction"].copy()
    if p.floor_friction is not None:
        friction[nominal["sole_geoms"], 0] = p.floor_friction
    out["geom_friction"] = friction
    scale = np.asarray(p.mass_scale) if p.mass_scale else np.ones(len(nominal["body_mass"]))
    out["body_mass"] = nominal["body_mass"] * scale
    out["body_inertia"] = nominal["body_inertia"] * scale[:, None]
    gain = nominal["actuator_gainprm"].copy()
    bias = nominal["actuator_biasprm"].copy()
    gain[:, 0] *= p.servo_gain_scale
    bias[:, 1] *= p.servo_gain_scale
    out["actuator_gainprm"] = gain
    out["actuator_biasprm"] = bias
    out["actuator_forcerange"] = nominal["actuator_forcerange"] * p.torque_scale
    return out


def push_forces(p: Perturbation, step_times_s: np.ndarray, nbody: int, torso_body: int) -> np.ndarray:
    """xfrc_applied per step (n_steps, 6 nbody): the push's lateral force (N) and yaw torque (N*m) on the torso."""
    xfrc = np.zeros((len(step_times_s), 6 * nbody))
    on = (step_times_s >= p.push_start_s) & (step_times_s < p.push_start_s + p.push_duration_s)
    xfrc[on, 6 * torso_body + 1] = p.push_n
    xfrc[on, 6 * torso_body + 5] = p.push_yaw_nm
    return xfrc
