"""Pure functions from sampled trajectories to walk metrics (mm, deg, s, N*m)."""

from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull, QhullError


def yaw_deg(quat_wxyz: np.ndarray) -> np.ndarray:
    """Heading (rotation about world z) of unit quaternions (..., 4) in w, x, y, z order, deg."""
    w, x, y, z = (quat_wxyz[..., k] for k in range(4))
    return np.degrees(np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)))


def wrap_deg(angle: np.ndarray) -> np.ndarray:
    """Angle wrapped into [-180, 180) deg."""
    return (np.asarray(angle) + 180.0) % 360.0 - 180.0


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
