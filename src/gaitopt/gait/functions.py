"""The paper's gait functions (Eq. 1-9), vectorised over time. Angles in degrees, times in seconds.

Design vector (Eq. 10), in this order: x = [a1 b1 c1 d1, a2 b2 c2 d2, a3 b3 c3 d3, a4 b4 c4 d4];
function 1 drives hip roll and ankle roll, 2 hip pitch, 3 knee pitch, 4 ankle pitch.

Which leg does what when (Eq. 3-9, followed literally):
- roll (Eq. 3): 0 at t = 0, crouch roll at 0.3 s and 3.3 s, phi1(t) between, 0 from 3.6 s;
- leg A = LEG_SHIFTED (Eq. 4-6): 0 until 0.3 s, phi(t + 0.6 s) between, crouch at 3.3 s, 0 from 3.6 s;
- leg B = the other leg (Eq. 7-9): 0 at t = 0, crouch at 0.3 s, phi(t) between, 0 from 3.3 s.

Joining rule: the paper leaves jumps between its via points. Each gap is closed by the cubic
step S(u) = 3u^2 - 2u^3 (Adams' STEP): between two via values over [0, 0.3] and [3.3, 3.6], and
between a via value and the periodic function over a window of `join_s` seconds inside the
periodic interval: on [0.3, 0.3 + join_s] the command moves from the via value to phi(t), on
[3.3 - join_s, 3.3] from phi(t) to the via value. Outside the windows phi(t) is exactly Eq. 1.

Roll convention: phi1 is one roll of the pelvis about the forward axis, the
same body-frame direction for both legs; ankle roll = -hip roll keeps each sole flat.
"""

from __future__ import annotations

import numpy as np

#: Gait cycle, s (paper section 3.1).
CYCLE_S = 1.2
#: Angular frequency of Eq. 2, rad/s.
OMEGA_RAD_S = 2.0 * np.pi / CYCLE_S
#: Phase shift of leg A, s (half a cycle).
SHIFT_S = 0.6
START_S = 0.3
STOP_S = 3.3
END_S = 3.6
#: Walk length: 3 cycles plus 1.2 s to check stability, s.
WALK_S = 4.8
#: Default joining window between via points and the periodic functions, s.
JOIN_S = 0.1

#: Crouch pose at the via points, deg: roll, hip pitch, knee pitch, ankle pitch.
CROUCH_DEG = np.array([1.5, 15.0, 30.0, 15.0])
#: The leg whose functions run half a cycle ahead (Eq. 4-6).
LEG_SHIFTED = "left"

#: Names of the 16 design variables, in the order of Eq. 10.
PARAMETER_NAMES = tuple(f"{c}{i}" for i in range(1, 5) for c in "abcd")
#: Leg command order returned by `leg_commands`: per leg (left, then right).
LEG_COMMAND_NAMES = tuple(
    f"{side}_{j}" for side in ("left", "right") for j in ("hip_roll", "hip_pitch", "knee_pitch", "ankle_pitch", "ankle_roll")
)


def trig(coeffs: np.ndarray, t: np.ndarray, omega_rad_s: float = OMEGA_RAD_S) -> np.ndarray:
    """Eq. 1: a + b cos(wt) + c sin(wt) + d cos(2wt), deg; coeffs (..., 4) broadcast against t.

    coeffs (..., 5) add e sin(2wt), the second harmonic's other phase (gait.space's clearance terms).
    """
    coeffs = np.asarray(coeffs, dtype=float)
    wt = omega_rad_s * np.asarray(t, dtype=float)
    n = coeffs.shape[-1]
    a, b, c, d, *e = (coeffs[..., k, None] if coeffs.ndim > 1 else coeffs[k] for k in range(n))
    out = a + b * np.cos(wt) + c * np.sin(wt) + d * np.cos(2.0 * wt)
    return out + e[0] * np.sin(2.0 * wt) if e else out


def smooth_step(u: np.ndarray) -> np.ndarray:
    """Cubic step 3u^2 - 2u^3 on [0, 1], clipped outside: 0 before, 1 after."""
    u = np.clip(u, 0.0, 1.0)
    return u * u * (3.0 - 2.0 * u)


def scheduled(periodic: np.ndarray, t: np.ndarray, start_value: float, stop_value: float, join_s: float = JOIN_S) -> np.ndarray:
    """One command through its phases: step 0 -> start_value on [0, 0.3], join into `periodic`,
    join out to stop_value at 3.3, step stop_value -> 0 on [3.3, 3.6], then 0. Deg."""
    t = np.asarray(t, dtype=float)
    if not 0.0 < join_s <= (STOP_S - START_S) / 2:
        raise ValueError(f"join_s: {join_s} s is outside (0, {(STOP_S - START_S) / 2}] s")
    out = np.zeros_like(periodic)
    start = t <= START_S
    out = np.where(start, start_value * smooth_step(t / START_S), out)
    blend_in = smooth_step((t - START_S) / join_s)
    blend_out = smooth_step((t - (STOP_S - join_s)) / join_s)
    middle = start_value + blend_in * (periodic - start_value)
    middle = middle + blend_out * (stop_value - middle)
    inside = (t > START_S) & (t <= STOP_S)
    out = np.where(inside, middle, out)
    stop = (t > STOP_S) & (t < END_S)
    out = np.where(stop, stop_value * (1.0 - smooth_step((t - STOP_S) / (END_S - STOP_S))), out)
    return out


def as_design_matrix(x: np.ndarray) -> np.ndarray:
    """Design vector (16,) of Eq. 10 -> coefficient rows (4, 4): functions 1-4 by a, b, c, d.

    A (4, 4) or (4, 5) matrix (a b c d [e] per function) passes through unchanged.
    """
    x = np.asarray(x, dtype=float)
    if x.shape in ((4, 4), (4, 5)):
        return x
    if x.shape != (16,):
        raise ValueError(f"x: expected 16 numbers (a1 b1 c1 d1 ... a4 b4 c4 d4), got shape {x.shape}")
    return x.reshape(4, 4)


def gait_functions(x: np.ndarray, t: np.ndarray, join_s: float = JOIN_S,
                   cycle_s: float = CYCLE_S) -> dict[str, np.ndarray]:
    """Eq. 3-9: the seven commanded angles phi1..phi7 (deg) at times t (s).

    x: the 16 numbers of Eq. 10 or a coefficient matrix (see `as_design_matrix`). cycle_s: the gait
    cycle, s (the paper's 1.2 s; gait.space can make it a design variable): omega = 2 pi / cycle_s,
    and leg A runs half a cycle ahead. The schedule's times (0.3, 3.3, 3.6 s) do not change.
    """
    coeffs = as_design_matrix(x)
    t = np.asarray(t, dtype=float)
    omega, shift = 2.0 * np.pi / cycle_s, cycle_s / 2.0
    phi = {"phi1": scheduled(trig(coeffs[0], t, omega), t, CROUCH_DEG[0], CROUCH_DEG[0], join_s)}
    for k in (1, 2, 3):
        shifted = trig(coeffs[k], t + shift, omega)
        phi[f"phi{k + 1}"] = scheduled(shifted, t, 0.0, CROUCH_DEG[k], join_s)
        phi[f"phi{k + 4}"] = scheduled(trig(coeffs[k], t, omega), t, CROUCH_DEG[k], 0.0, join_s)
    return phi


def leg_commands(x: np.ndarray, t: np.ndarray, join_s: float = JOIN_S, cycle_s: float = CYCLE_S) -> np.ndarray:
    """The 10 leg joint commands (len(t), 10), deg, in LEG_COMMAND_NAMES order."""
    phi = gait_functions(x, t, join_s, cycle_s)
    shifted = [phi["phi2"], phi["phi3"], phi["phi4"]]
    direct = [phi["phi5"], phi["phi6"], phi["phi7"]]
    roll = phi["phi1"]
    left, right = (shifted, direct) if LEG_SHIFTED == "left" else (direct, shifted)
    columns = [roll, *left, -roll, roll, *right, -roll]
    return np.stack(columns, axis=-1)


def crouch_design() -> np.ndarray:
    """Design vector that holds the crouch pose (all amplitudes zero): stands in place."""
    x = np.zeros((4, 4))
    x[:, 0] = CROUCH_DEG
    return x.reshape(16)


def design_error(noise: np.ndarray, t: np.ndarray, join_s: float = JOIN_S, cycle_s: float = CYCLE_S) -> np.ndarray:
    """The leg command error (len(t), 10), deg, that an error `noise` on Eq. 10's 16 coefficients (deg) makes:
    leg_commands(x + noise) - leg_commands(x), which does not depend on x (the commands are affine in x),
    so it is leg_commands(noise) - leg_commands(0). An error of Eq. 1's form (offset, cos, sin, cos 2wt of
    each gait function) that applies to any gait's commands alike (gait.frames, a walk engine's)."""
    t = np.asarray(t, dtype=float)
    return leg_commands(noise, t, join_s, cycle_s) - leg_commands(np.zeros(16), t, join_s, cycle_s)
