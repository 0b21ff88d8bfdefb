"""Walking a planned ZMP walk in MuJoCo, measured as every gaitopt walk is.

`walk_zmp` simulates the plan open loop through `WalkSimulator.simulate` (the same model, physics,
servo model and metrics as the trig gaits); `cop_before_fall` says, when it falls, where the measured
centre of pressure (CoP) was against the support polygon of the feet on the floor and where the plan's
ZMP was. `gaitopt zmp` (cli.zmp_commands) scores the walk and its Eq. 1 fit by the paper's constraints.
"""

from __future__ import annotations

import numpy as np

from ..simulation import walk_metrics
from ..simulation.metrics import support_margins_mm
from ..simulation.perturbations import Perturbation
from .commands import zmp_controls

#: How far before a fall the CoP is looked at, s.
FALL_WINDOW_S = 0.5


def cop_before_fall(traj, walk=None) -> dict:
    """The CoP against the support polygon over the last `FALL_WINDOW_S` before a walk ended, mm.

    `cop_margin_min_mm`: the smallest signed distance of the measured CoP inside the polygon of the
    feet touching the floor (negative: outside, i.e. the CoP sat on the polygon's edge and the foot
    tipped), at `at_s`; with a plan, `zmp_planned_inside_mm` is where the plan's ZMP was at that time.
    """
    end = len(traj.time_s) - 1
    rows = np.flatnonzero(traj.time_s >= traj.time_s[end] - FALL_WINDOW_S)
    margins = support_margins_mm(traj, rows)
    out = {"window_s": [float(traj.time_s[rows[0]]), float(traj.time_s[end])],
           "airborne_share": float(np.mean(~np.isfinite(margins)))}
    if np.isfinite(margins).any():
        k = int(np.nanargmin(margins))
        out.update(cop_margin_min_mm=float(margins[k]), at_s=float(traj.time_s[rows[k]]),
                   cop_mm=[float(v) * 1e3 for v in traj.cop_m[rows[k]]])
        if walk is not None:
            tau = traj.time_s[rows[k]] - walk.start_s
            if 0.0 <= tau <= walk.duration_s:
                frame = int(round(tau / (walk.times_s[1] - walk.times_s[0])))
                out["zmp_planned_inside_mm"] = float(walk.zmp_inside_mm[frame])
                out["zmp_planned_mm"] = [float(v) * 1e3 for v in walk.zmp_m[frame]]
    return out


def walk_zmp(sim, walk, perturbation: Perturbation | None = None):
    """(Trajectory, metrics) of the planned walk simulated open loop by `sim` (a WalkSimulator)."""
    p = perturbation or Perturbation()
    traj = sim.simulate(zmp_controls(sim, walk, p.servo_delay_s), p)
    return traj, walk_metrics(traj)
