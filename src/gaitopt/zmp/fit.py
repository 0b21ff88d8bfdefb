"""Least-squares projection of a walk's joint trajectories onto the paper's Eq. 1 (the 16 numbers of Eq. 10).

Eq. 1: phi(t) = a + b cos(wt) + c sin(wt) + d cos(2wt), w = 2 pi / cycle, deg. The convention is
gait.functions' (Eq. 3-9): function 1 is the pelvis roll, both hip rolls equal phi1(t) (ankle roll
= -phi1 follows from it); functions 2-4 drive hip, knee and ankle pitch, leg B (the right leg) at
phi(t) and leg A (`LEG_SHIFTED`, the left leg) at phi(t + cycle / 2).

The fit of each function stacks the rows of both legs over the frames in the window and solves one
linear least-squares problem for (a, b, c, d): a trajectory that is exactly Eq. 1 in that
convention gives back its coefficients to rounding, and the residual says how far from Eq. 1 a
walk is (`rms_deg`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..gait.functions import CYCLE_S, LEG_COMMAND_NAMES, LEG_SHIFTED

_OTHER = "right" if LEG_SHIFTED == "left" else "left"
#: (joint, legs) of each of the four functions, in Eq. 10 order.
FUNCTION_JOINTS = ("hip_roll", "hip_pitch", "knee_pitch", "ankle_pitch")


def eq1_basis(t_s: np.ndarray, cycle_s: float = CYCLE_S) -> np.ndarray:
    """Columns 1, cos(wt), sin(wt), cos(2wt) of Eq. 1 at times t (s): (len(t), 4)."""
    wt = 2.0 * np.pi / cycle_s * np.asarray(t_s, dtype=float)
    return np.stack([np.ones_like(wt), np.cos(wt), np.sin(wt), np.cos(2.0 * wt)], axis=-1)


@dataclass(frozen=True)
class Eq1Fit:
    """The fitted design vector (16, deg), the RMS residual of each function (deg), and the window (s)."""

    x: np.ndarray
    rms_deg: np.ndarray
    window_s: tuple
    cycle_s: float

    def as_dict(self) -> dict:
        """Plain dict for JSON."""
        return {"x": [float(v) for v in self.x], "rms_deg": [float(v) for v in self.rms_deg],
                "window_s": list(self.window_s), "cycle_s": self.cycle_s}


def fit_eq1(t_s: np.ndarray, leg_deg: np.ndarray, window_s: tuple, cycle_s: float = CYCLE_S) -> Eq1Fit:
    """Fit Eq. 1's four functions to leg trajectories (len(t), 10) deg in LEG_COMMAND_NAMES order.

    Only frames with window_s[0] <= t <= window_s[1] (s) count; the window must hold at least one
    cycle, so that the four columns of Eq. 1 are independent over it.
    """
    t = np.asarray(t_s, dtype=float)
    legs = np.asarray(leg_deg, dtype=float)
    if legs.shape != (len(t), len(LEG_COMMAND_NAMES)):
        raise InputError(f"leg_deg: expected shape ({len(t)}, {len(LEG_COMMAND_NAMES)}), got {legs.shape}")
    if not cycle_s > 0.0:
        raise InputError(f"cycle_s: {cycle_s} s must be positive")
    lo, hi = window_s
    if not hi - lo >= cycle_s - 1e-9:
        raise InputError(f"window_s: {lo:g}..{hi:g} s is shorter than one cycle ({cycle_s:g} s)")
    inside = (t >= lo - 1e-9) & (t <= hi + 1e-9)
    t = t[inside]
    legs = legs[inside]
    column = {name: k for k, name in enumerate(LEG_COMMAND_NAMES)}
    x, rms = [], []
    for k, joint in enumerate(FUNCTION_JOINTS):
        if k == 0:  # one pelvis roll: both hip rolls are phi1(t)
            rows = [eq1_basis(t, cycle_s), eq1_basis(t, cycle_s)]
        else:  # leg B at phi(t), leg A half a cycle ahead
            rows = [eq1_basis(t, cycle_s), eq1_basis(t + cycle_s / 2.0, cycle_s)]
        values = [legs[:, column[f"{_OTHER}_{joint}"]], legs[:, column[f"{LEG_SHIFTED}_{joint}"]]]
        A, y = np.vstack(rows), np.concatenate(values)
        coeffs, *_ = np.linalg.lstsq(A, y, rcond=None)
        x.extend(coeffs)
        rms.append(float(np.sqrt(np.mean((A @ coeffs - y) ** 2))))
    return Eq1Fit(x=np.array(x), rms_deg=np.array(rms), window_s=(float(lo), float(hi)), cycle_s=float(cycle_s))


def fit_walk(walk) -> Eq1Fit:
    """Eq. 1 fit of a planned ZMP walk over its stepping part (first to last single support), walk time."""
    first, last = walk.single_supports[0][0], walk.single_supports[-1][1]
    window = (walk.start_s + first, walk.start_s + last)
    cycle = walk.params.cycle_s
    if window[1] - window[0] < cycle:
        raise InputError(f"steps: the walk's {walk.steps} steps span {window[1] - window[0]:.2f} s, "
                         f"under one cycle ({cycle:g} s): too short to fit Eq. 1")
    return fit_eq1(walk.start_s + walk.times_s, walk.leg_deg, window, cycle)
