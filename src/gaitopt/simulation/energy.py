"""Pure functions for a walk's energy and naturalness (J, W, m, s, N*m, rad): the paper's claims about its foot.

Servo energy (DESIGN.md section 11). The servo model (robot.mjcf) is a DC motor behind a position
loop: the drive torque clip(kp * error, +-tau_s) minus the back-EMF slope kv * w, so the motor's own
torque, k_t I referred to the output shaft, is

    tau_m = actuator force - kv * w.

Its mechanical power is tau_m * w; `positive_work_j` sums max(tau_m * w, 0) dt per servo (no
regeneration: a servo braking a load takes no energy back). The electrical estimate adds the winding's
copper loss I^2 R = (tau_m / k_t)^2 R, with k_t = stall torque / stall current and R = supply voltage
/ stall current (robot.parameters.ServoParams: the KRS-2552RHV's figures, and how its stall current is
derived). The supply's energy is then the sum of the two: V I = I^2 R + tau_m w.

How a walk is recorded (simulation.rollout): after every physics step the batch stores qpos at the end
of the step and sensordata computed at its start. So row r >= 1 of an actuator-force sensor is the
force at the start of the step from row r - 1 to row r, whose mean angular velocity is
(q[r] - q[r - 1]) / dt; `servo_motion` pairs them that way, and takes the step's mean force.

Cost of transport: E / (m g d), E in J, m the robot's mass, d the forward CoM travel (Z_f).

Toe springs: each toe joint is a torsion spring at rest angle 0, energy 1/2 k theta^2; `stored_returned_j`
sums, per joint, the increases of that energy (stored) and its decreases (returned) over the walk.

Roll-over: the centre of pressure's position along the foot, measured from the heel's back edge along the
sole's x axis, at the start and at the end of each stance (the force-weighted mean over the first and
last ROLLOVER_WINDOW_S in which the foot carries LOADED_SHARE of its peak force); its travel heel-to-toe
as a share of the foot's length. A stance has a heel strike
when it starts with the CoP in the rear HEEL_ZONE_SHARE of the foot, and a toe-off when it ends with the
CoP in the front TOE_ZONE_SHARE. Only stances between two air phases count (a landing and a lift-off).

CoM height against a sinusoid: the least-squares fit of c0 + c1 t + a sin(2 pi f t) + b cos(2 pi f t) at the
step frequency f; R^2 is the share of the height's variance about its linear trend that the sinusoid explains.
"""

from __future__ import annotations

import numpy as np

#: Standard gravity, m/s^2 (MuJoCo's default opt.gravity, which the walk model keeps).
GRAVITY_M_S2 = 9.81
#: Window at each end of a stance over which the CoP is averaged, s.
ROLLOVER_WINDOW_S = 0.02
#: A stance starts with a heel strike when its CoP lies in this rear share of the foot's length, -.
HEEL_ZONE_SHARE = 0.25
#: ... and ends with a toe-off when its CoP lies in this front share (the toed foot's toes: front 23 %), -.
TOE_ZONE_SHARE = 0.25
#: The ends of a stance are read where the foot carries at least this share of the stance's peak force, -.
LOADED_SHARE = 0.2


# -- servos --------------------------------------------------------------------------------------
def position_gain_nm_per_rad(actuator_force_nm: np.ndarray, error_rad: np.ndarray, below_nm) -> np.ndarray:
    """Each position actuator's gain (columns), N*m/rad, fitted to its recorded forces: the least-squares
    kp of force = kp * error over the rows whose |force| is below `below_nm` (not clipped); 0 without any.

    A walk's gain may be perturbed (simulation.perturbations), so it is read from the record, not the model.
    """
    ok = np.abs(actuator_force_nm) < below_nm
    e = np.where(ok, error_rad, 0.0)
    den = (e * e).sum(axis=0)
    num = (np.where(ok, actuator_force_nm, 0.0) * e).sum(axis=0)
    return np.divide(num, den, out=np.zeros_like(den), where=den > 0)


def servo_motion(angle_rad: np.ndarray, ctrl_rad: np.ndarray, actuator_force_nm: np.ndarray, dt_s: float,
                 back_emf_nms_per_rad, torque_limit_nm) -> tuple[np.ndarray, np.ndarray]:
    """Motor torque (rows - 1, n), N*m, and mean angular velocity (rows - 1, n), rad/s, of each physics step.

    `angle_rad` (rows, n) are the servo joints' angles at the end of each step (row 0: the start),
    `ctrl_rad` (rows, n) the commands held over the step from each row, and `actuator_force_nm` (rows, n)
    the position actuators' forces as recorded (row r: at the start of the step ending at row r);
    `back_emf_nms_per_rad` (n,) is the servo's back-EMF slope kv (the joint damping) and `torque_limit_nm`
    (n,) its clip. The actuator's force falls by kp * dq over a step as the joint moves towards its held
    command; the step's mean force, F_start - kp dq / 2 where not clipped, is what the integrator applied
    (at 1 ms, the start force alone overstates a slow lift's work by 10-30 %).
    """
    angle = np.asarray(angle_rad, dtype=float)
    step = np.diff(angle, axis=0)
    start = np.asarray(actuator_force_nm, dtype=float)[1:]
    limit = 0.999 * np.asarray(torque_limit_nm, dtype=float)
    gain = position_gain_nm_per_rad(start, np.asarray(ctrl_rad, dtype=float)[:-1] - angle[:-1], 0.5 * limit)
    mean = np.where(np.abs(start) < limit, start - 0.5 * gain * step, start)
    velocity = step / dt_s
    return mean - np.asarray(back_emf_nms_per_rad) * velocity, velocity


def positive_work_j(torque_nm: np.ndarray, velocity_rad_s: np.ndarray, dt_s: float) -> np.ndarray:
    """Positive mechanical work of each servo (columns), J: sum of max(tau * w, 0) * dt over rows."""
    return np.maximum(torque_nm * velocity_rad_s, 0.0).sum(axis=0) * dt_s


def copper_loss_j(torque_nm: np.ndarray, dt_s: float, torque_constant_nm_per_a: float,
                  resistance_ohm: float) -> np.ndarray:
    """Winding (copper) loss of each servo (columns), J: sum of (tau / k_t)^2 R dt over rows."""
    current_a = torque_nm / torque_constant_nm_per_a
    return (current_a**2).sum(axis=0) * resistance_ohm * dt_s


def cost_of_transport(energy_j: float, mass_kg: float, distance_m: float, gravity_m_s2: float = GRAVITY_M_S2) -> float:
    """Dimensionless cost of transport E / (m g d); infinite when the distance is not positive (nothing
    transported; null in JSON)."""
    if not distance_m > 0.0:
        return float("inf")
    return float(energy_j / (mass_kg * gravity_m_s2 * distance_m))


# -- toe springs ---------------------------------------------------------------------------------
def spring_energy_j(stiffness_nm_per_rad, angle_rad: np.ndarray) -> np.ndarray:
    """Energy of torsion springs at rest angle 0, J: 1/2 k theta^2, elementwise (k broadcasts against theta)."""
    return 0.5 * np.asarray(stiffness_nm_per_rad) * np.asarray(angle_rad, dtype=float) ** 2


def stored_returned_j(energy_j: np.ndarray) -> tuple[float, float]:
    """Energy put into springs and given back over the rows (axis 0), each spring on its own, J.

    stored: the sum of every increase of each spring's energy; returned: the sum of every decrease.
    """
    change = np.diff(np.asarray(energy_j, dtype=float), axis=0)
    return float(np.maximum(change, 0.0).sum()), float(np.maximum(-change, 0.0).sum())


# -- roll-over -----------------------------------------------------------------------------------
def cop_along_foot_m(cop_xy_m: np.ndarray, sole_pos_m: np.ndarray, foot_xaxis: np.ndarray,
                     heel_back_m: float) -> np.ndarray:
    """Distance of the CoP from the heel's back edge along the sole, m (...,): the CoP on the floor
    (z = 0) relative to the sole point (under the ankle), projected on the foot's x axis (unit, 3-D),
    plus the sole point's distance from the heel's back edge."""
    offset = np.concatenate([cop_xy_m - sole_pos_m[..., :2], -sole_pos_m[..., 2:3]], axis=-1)
    return (offset * foot_xaxis).sum(axis=-1) + heel_back_m


def stance_phases(in_contact: np.ndarray, min_air_steps: int) -> list[slice]:
    """Row slices of the stances of one foot that begin with a landing and end with a lift-off: the rows
    between two air phases (runs off the floor of at least `min_air_steps` rows)."""
    air = ~np.asarray(in_contact, dtype=bool)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], air.astype(int), [0]])))
    phases = [(a, b) for a, b in zip(edges[::2], edges[1::2]) if b - a >= min_air_steps]
    return [slice(int(end), int(start)) for (_, end), (start, _) in zip(phases[:-1], phases[1:]) if start > end]


def _weighted_mean(values: np.ndarray, weights: np.ndarray) -> float:
    ok = np.isfinite(values) & (weights > 0)
    if not ok.any():
        return float("nan")
    return float((values[ok] * weights[ok]).sum() / weights[ok].sum())


def stance_ends_m(cop_along_m: np.ndarray, normal_force_n: np.ndarray, stances: list[slice],
                  window_steps: int) -> np.ndarray:
    """(stances, 2): the CoP along the foot at the start and at the end of each stance, m: the mean, weighted
    by the normal force, over the first and the last `window_steps` rows of the stance in which the foot carries
    at least LOADED_SHARE of the stance's peak force (a barely touching sole's CoP is the contact model's, not
    the walk's: under a vanishing load every corner of a flat sole presses alike)."""
    out = np.full((len(stances), 2), np.nan)
    w = max(int(window_steps), 1)
    for k, st in enumerate(stances):
        s, f = cop_along_m[st], normal_force_n[st]
        if not len(f) or not np.isfinite(f).any():
            continue
        loaded = f >= LOADED_SHARE * np.nanmax(f)
        s, f = s[loaded], f[loaded]
        out[k] = _weighted_mean(s[:w], f[:w]), _weighted_mean(s[-w:], f[-w:])
    return out


def rollover_summary(ends_m: np.ndarray, foot_length_m: float) -> dict:
    """Roll-over of stances from their CoP ends (stances, 2), m: the median heel-to-toe travel as a share
    of the foot's length, and the shares of stances with a heel strike and with a toe-off (all 0 without a stance)."""
    ends = ends_m[np.isfinite(ends_m).all(axis=1)] / foot_length_m if len(ends_m) else np.zeros((0, 2))
    if not len(ends):
        return {"rollover_share": 0.0, "heel_strike_share": 0.0, "toe_off_share": 0.0, "rollover_stances": 0}
    return {
        "rollover_share": float(np.median(ends[:, 1] - ends[:, 0])),
        "heel_strike_share": float((ends[:, 0] < HEEL_ZONE_SHARE).mean()),
        "toe_off_share": float((ends[:, 1] > 1.0 - TOE_ZONE_SHARE).mean()),
        "rollover_stances": int(len(ends)),
    }


# -- CoM height against a sinusoid ---------------------------------------------------------------
def sine_fit(time_s: np.ndarray, y: np.ndarray, frequency_hz: float) -> tuple[float, float]:
    """(R^2, amplitude) of a sinusoid at `frequency_hz` fitted, with a linear trend, to y(t).

    R^2 is 1 - SS_res / SS_trend, SS_trend the squared residual of the trend alone: the share of y's
    variation about its trend that the sinusoid explains (0 when y is exactly a line, or has under 5 points).
    The amplitude is in y's unit.
    """
    t = np.asarray(time_s, dtype=float)
    y = np.asarray(y, dtype=float)
    if len(t) < 5:
        return 0.0, 0.0
    t = t - t.mean()
    wt = 2.0 * np.pi * frequency_hz * t
    line = np.column_stack([np.ones_like(t), t])
    full = np.column_stack([line, np.sin(wt), np.cos(wt)])
    trend_res = y - line @ np.linalg.lstsq(line, y, rcond=None)[0]
    coef = np.linalg.lstsq(full, y, rcond=None)[0]
    res = y - full @ coef
    ss_trend = float(trend_res @ trend_res)
    if ss_trend <= 1e-30 * max(float(y @ y), 1e-300):
        return 0.0, float(np.hypot(coef[2], coef[3]))
    return float(1.0 - (res @ res) / ss_trend), float(np.hypot(coef[2], coef[3]))
