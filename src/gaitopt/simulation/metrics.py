"""Pure functions from a walk's trajectory to its metrics (mm, deg, s, N*m).

`walk_metrics(trajectory)` measures a walk once; the functions above it work on plain arrays.
The paper's metrics compare the last sample with the first:

| paper | field            | meaning                                                 |
| ----- | ---------------- | ------------------------------------------------------- |
| Z_f   | forward_mm       | whole-body CoM displacement along world x, mm           |
| X_f   | lateral_mm       | CoM displacement along world y (left +), mm             |
| R_f   | yaw_deg          | torso heading change about world z (left +), deg        |
| Y_f   | com_height_mm    | whole-body CoM height above the floor at the end, mm    |
| N     | samples          | samples completed before the walk failed (240 = all)   |

Walking (issue 19): `steps` counts landings after at least MIN_AIR_S in the air, both feet;
`clearance_mm` is the median, over every swing (a foot off the floor for at least MIN_AIR_S), of
the swing's peak height of the sole point (under the ankle) above where it stood, mm;
`air_fraction` is the share of the periodic part (0.3-3.3 s) in which a foot is off the floor.

Slip: the RMS speed of the sole material over a foot's contact patch is
sqrt(|v_cop|^2 + (w_z r_g)^2), v_cop the velocity of the sole at the foot's centre of pressure,
w_z its twist rate about the vertical and r_g the radius of gyration of the foot's outline
(42 mm for 123 x 78 mm); `slip_mm` integrates it while the foot touches the floor, and
`twist_deg` integrates |w_z|.

Energy and naturalness (issue 21; the functions and their conventions are in simulation.energy):
`work_j` the servos' positive mechanical work and `electrical_j` that plus their copper loss, J, both
over the walk's valid steps; `cost_of_transport` electrical_j / (m g Z_f) and
`mechanical_cost_of_transport` work_j / (m g Z_f) (infinite, null in JSON, when Z_f <= 0); `toe_spring_stored_j` and
`toe_spring_returned_j` the energy the toe springs took in and gave back, J (0 for the flat foot);
`rollover_share` the median heel-to-toe travel of the CoP over the stances that begin with a landing
and end with a lift-off (`rollover_stances` of them, both feet), as a share of the foot's length, and
`heel_strike_share`, `toe_off_share` the shares of those stances that start on the heel, end on the
toes (all 0 without such a stance); `com_vertical_sine_r2` and `com_vertical_amplitude_mm` the fit of
the CoM height over the periodic part to a sinusoid at the step frequency (2 / gait cycle).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from ..gait.functions import START_S, STOP_S
from . import energy

#: A landing needs this much time in the air before it, s (debounces contact chatter).
MIN_AIR_S = 0.05
#: The periodic part of the walk, s (gait.functions: the cycles run from START_S to STOP_S).
PERIODIC_S = (START_S, STOP_S)


def yaw_deg(quat_wxyz: np.ndarray) -> np.ndarray:
    """Heading (rotation about world z) of unit quaternions (..., 4) in w, x, y, z order, deg."""
    w, x, y, z = (quat_wxyz[..., k] for k in range(4))
    return np.degrees(np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)))


def tilt_deg(quat_wxyz: np.ndarray) -> np.ndarray:
    """Angle between the body z axis and the vertical of unit quaternions (..., 4) w, x, y, z, deg."""
    x, y = quat_wxyz[..., 1], quat_wxyz[..., 2]
    return np.degrees(np.arccos(np.clip(1.0 - 2.0 * (x * x + y * y), -1.0, 1.0)))


def sliding_mm(velocity_xy: np.ndarray, in_contact: np.ndarray, dt_s: float) -> float:
    """Horizontal distance a foot slides while touching the floor, mm: sum of |v_xy| dt in contact."""
    speed = np.linalg.norm(velocity_xy, axis=-1)
    return float(np.sum(speed * in_contact) * dt_s * 1e3)


def touchdowns(in_contact: np.ndarray, min_gap_steps: int) -> int:
    """Number of landings: contact that starts after at least `min_gap_steps` steps in the air."""
    count = 0
    air = 0
    for touching in np.asarray(in_contact, dtype=bool):
        if touching:
            if air >= min_gap_steps:
                count += 1
            air = 0
        else:
            air += 1
    return count


def air_phases(in_contact: np.ndarray, min_steps: int) -> list[slice]:
    """The runs of at least `min_steps` rows in which a foot is off the floor, as row slices."""
    air = ~np.asarray(in_contact, dtype=bool)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], air.astype(int), [0]])))
    return [slice(a, b) for a, b in zip(edges[::2], edges[1::2]) if b - a >= min_steps]


def swing_clearance_mm(sole_height_m: np.ndarray, in_contact: np.ndarray, min_steps: int) -> list[float]:
    """Peak height of the sole point above the floor in each swing (air phase of >= min_steps rows), mm."""
    return [float(np.max(sole_height_m[phase]) * 1e3) for phase in air_phases(in_contact, min_steps)]


def air_fraction(in_contact: np.ndarray, time_s: np.ndarray, window_s: tuple) -> float:
    """Share of the rows within `window_s` (start, stop) in which at least one foot (n, 2) is off the floor."""
    inside = (time_s >= window_s[0]) & (time_s < window_s[1])
    if not inside.any():
        return 0.0
    return float((~np.asarray(in_contact, dtype=bool)[inside]).any(axis=1).mean())


def support_margin_mm(cop_xy: np.ndarray, corners_xy: np.ndarray) -> float:
    """Signed distance of the CoP inside the convex hull of `corners_xy` (n, 2), mm; negative outside."""
    try:
        hull = ConvexHull(corners_xy)
    except (QhullError, ValueError):
        return float("nan")
    # Each row of hull.equations is (normal_x, normal_y, offset) with outward unit normals.
    distances = hull.equations[:, :2] @ cop_xy + hull.equations[:, 2]
    return float(-distances.max() * 1e3)


def foot_corners_xy(sole_xy: np.ndarray, heading_rad: float, back_m: float, front_m: float, half_width_m: float) -> np.ndarray:
    """World xy of the 4 corners of a foot outline around its ankle point, m."""
    local = np.array([[-back_m, -half_width_m], [front_m, -half_width_m], [front_m, half_width_m], [-back_m, half_width_m]])
    c, s = np.cos(heading_rad), np.sin(heading_rad)
    rotation = np.array([[c, -s], [s, c]])
    return sole_xy + local @ rotation.T


def centre_of_pressure(points_xy: np.ndarray, normal_forces: np.ndarray) -> np.ndarray:
    """Force-weighted mean of contact points (n, 2) by normal force (n,): the CoP (ZMP on flat floor)."""
    total = normal_forces.sum()
    if total <= 0:
        return np.array([np.nan, np.nan])
    return (normal_forces[:, None] * points_xy).sum(axis=0) / total


def outline_gyration_radius_m(length_m: float, width_m: float) -> float:
    """Radius of gyration of a rectangular sole outline about its centre, m."""
    return float(np.sqrt((length_m**2 + width_m**2) / 12.0))


def sole_slip_speed(velocity_xy: np.ndarray, twist_rad_s: np.ndarray, gyration_m: float) -> np.ndarray:
    """RMS sliding speed over a contact patch, m/s: sqrt(|v|^2 + (w_z r_g)^2)."""
    return np.sqrt(np.sum(velocity_xy**2, axis=-1) + (twist_rad_s * gyration_m) ** 2)


def sole_slip_rows(traj, end: int) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Per foot (left, right), at rows 1..end of a walk: the sole material's RMS sliding speed over its contact
    patch, m/s (the CoP's sole point plus the twist over the outline's radius of gyration), and the sole's twist
    rate about the vertical, rad/s; both 0 where the foot is off the floor. Summed times the time step they are
    `slip_mm` and `twist_deg`."""
    contact = traj.contact[1 : end + 1]
    foot = traj.foot_params
    gyration = outline_gyration_radius_m(foot.length_m, foot.width_m)
    lever = np.zeros((end + 1, 2, 3))
    lever[..., :2] = np.nan_to_num(traj.foot_cop_m[: end + 1]) - traj.sole_pos_m[: end + 1, :, :2]
    lever[..., 2] = -traj.sole_pos_m[: end + 1, :, 2]
    omega = traj.sole_angvel_rad_s[: end + 1]
    vel = traj.sole_vel_m_s[: end + 1] + np.cross(omega, lever)
    speeds = [sole_slip_speed(vel[1:, k, :2], omega[1:, k, 2], gyration) * contact[:, k] for k in range(2)]
    twists = [np.abs(omega[1:, k, 2]) * contact[:, k] for k in range(2)]
    return speeds, twists


def share_stats(part: np.ndarray, whole: np.ndarray, mask: np.ndarray) -> tuple[float, float]:
    """Mean and 95th percentile of part / whole over the masked entries (0, 0 when none)."""
    if not mask.any():
        return 0.0, 0.0
    share = part[mask] / whole[mask]
    return float(share.mean()), float(np.percentile(share, 95))


def walk_metrics(traj) -> dict:
    """Every scalar metric of a walk (a simulation.Trajectory), JSON-ready: mm, deg, s, N*m."""
    s = traj.settings
    dt = s.timestep_s
    rows = traj.sample_rows
    end = int(rows[-1])
    com = traj.com_m
    yaw = traj.heading_deg()
    contact = traj.contact[1 : end + 1]
    force = traj.foot_force_n[: end + 1]
    walked = end > 0

    # Slip: the sole material under each foot's CoP, plus its twist over the patch.
    speeds, twist_rates = sole_slip_rows(traj, end)
    slips = [float(np.sum(v) * dt * 1e3) for v in speeds]
    twists = [float(np.degrees(np.sum(w) * dt)) for w in twist_rates]
    stance = contact.sum(axis=0) * dt
    duration = end * dt
    air_steps = max(1, round(MIN_AIR_S / dt))
    steps = sum(touchdowns(contact[:, k], air_steps) for k in range(2))
    # Walking: the swing foot's clearance and the share of the periodic part with a foot in the air.
    sole_z = traj.sole_pos_m[1 : end + 1, :, 2] - traj.sole_pos_m[0, :, 2]
    clearances = [c for k in range(2) for c in swing_clearance_mm(sole_z[:, k], contact[:, k], air_steps)]

    # Servos: the torque the position loop demands, against the limit it is clipped to.
    legs = traj.index.leg_actuators
    demanded = np.abs(traj.demanded_torque_nm[: end + 1][:, legs]) if walked else np.zeros((1, len(legs)))
    limit = traj.index.torque_limit_nm[legs]
    ratio = demanded / limit
    saturated = (ratio >= 1.0).any(axis=1)

    # Toes: their share of each foot's load while the foot is on the floor.
    toe = traj.toe_force_n[1 : end + 1]
    share_mean, share_p95 = share_stats(toe, force[1:], contact)
    toe_angles = traj.toe_angles_deg()[: end + 1]
    toe_peak = float(np.abs(toe_angles).max()) if toe_angles.size else 0.0

    # Centre of pressure against the support polygon, at the samples.
    margins = support_margins_mm(traj, rows)
    margins = margins[np.isfinite(margins)]

    forward_m = float(com[end, 0] - com[0, 0])
    return {
        "forward_mm": forward_m * 1e3,
        "lateral_mm": float((com[end, 1] - com[0, 1]) * 1e3),
        "yaw_deg": float(yaw[end] - yaw[0]),
        "com_height_mm": float(com[end, 2] * 1e3),
        "start_com_height_mm": float(com[0, 2] * 1e3),
        "samples": int(traj.samples),
        "completed": bool(traj.completed),
        "failure": traj.failure,
        "slip_mm": float(sum(slips)),
        "slip_left_mm": slips[0],
        "slip_right_mm": slips[1],
        "twist_deg": float(sum(twists)),
        "stance_left_s": float(stance[0]),
        "stance_right_s": float(stance[1]),
        "swing_left_s": float(duration - stance[0]),
        "swing_right_s": float(duration - stance[1]),
        "double_support_fraction": float(contact.all(axis=1).mean()) if walked else 0.0,
        "steps": int(steps),
        "clearance_mm": float(np.median(clearances)) if clearances else 0.0,
        "air_fraction": air_fraction(contact, traj.time_s[1 : end + 1], PERIODIC_S) if walked else 0.0,
        "peak_torque_nm": float(demanded.max()),
        "torque_ratio": float(ratio.max()),
        "saturated_s": float(saturated[1:].sum() * dt) if walked else 0.0,
        "toe_load_share_mean": share_mean,
        "toe_load_share_p95": share_p95,
        "toe_deflection_max_deg": toe_peak,
        "cop_margin_mm": float(margins.min()) if len(margins) else float("nan"),
        **energy_metrics(traj, end, forward_m, air_steps),
        "wall_s": float(traj.wall_s),
    }


def energy_metrics(traj, end: int, forward_m: float, air_steps: int) -> dict:
    """The energy and naturalness metrics of a walk's rows 0..end (simulation.energy), JSON-ready: J, -, mm."""
    dt = traj.dt_s
    servo = traj.servo_params
    torque, velocity = traj.servo_torque_nm[:end], traj.servo_velocity_rad_s[:end]
    work = float(energy.positive_work_j(torque, velocity, dt).sum())
    copper = float(energy.copper_loss_j(torque, dt, servo.torque_constant_nm_per_a, servo.winding_resistance_ohm).sum())
    mass = traj.total_mass_kg
    stored, returned = energy.stored_returned_j(traj.toe_spring_energy_j[: end + 1])

    # Roll-over: the CoP along each foot at the ends of its stances (landing to lift-off).
    contact, force, along = traj.contact[1 : end + 1], traj.foot_force_n[1 : end + 1], traj.cop_along_foot_m[1 : end + 1]
    window = max(1, round(energy.ROLLOVER_WINDOW_S / dt))
    ends = [energy.stance_ends_m(along[:, k], force[:, k], energy.stance_phases(contact[:, k], air_steps), window)
            for k in range(2)]
    rollover = energy.rollover_summary(np.vstack(ends), traj.foot_params.length_m)

    # The CoM height over the periodic part against a sinusoid at the step frequency (two steps a cycle).
    t = traj.time_s[: end + 1]
    inside = (t >= PERIODIC_S[0]) & (t < PERIODIC_S[1])
    r2, amplitude = energy.sine_fit(t[inside], traj.com_m[: end + 1][inside, 2], 2.0 / traj.cycle_s)
    return {
        "work_j": work,
        "electrical_j": work + copper,
        "cost_of_transport": energy.cost_of_transport(work + copper, mass, forward_m),
        "mechanical_cost_of_transport": energy.cost_of_transport(work, mass, forward_m),
        "toe_spring_stored_j": stored,
        "toe_spring_returned_j": returned,
        **rollover,
        "com_vertical_sine_r2": r2,
        "com_vertical_amplitude_mm": amplitude * 1e3,
    }


def support_margins_mm(traj, rows=None) -> np.ndarray:
    """Signed CoP distance inside the support polygon at `rows` (default: every row), mm; NaN where
    no foot touches."""
    rows = np.arange(len(traj.time_s)) if rows is None else np.asarray(rows, dtype=int)
    out = np.full(len(rows), np.nan)
    cop, touching = traj.cop_m, traj.contact.any(axis=1)
    for k, row in enumerate(rows):
        if touching[row] and np.isfinite(cop[row]).all():
            out[k] = support_margin_mm(cop[row], np.vstack(traj.support_polygons(int(row))))
    return out
