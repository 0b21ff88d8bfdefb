"""Walking a planned ZMP walk and its Eq. 1 fit in MuJoCo, measured as every gaitopt walk is.

`walk_zmp` simulates the plan open loop through `WalkSimulator.simulate` (the same model, physics,
servo model and metrics as the trig gaits), and says, when it falls, where the measured centre of
pressure (CoP) was against the support polygon of the feet on the floor and where the plan's ZMP
was. `paper_feasible` scores a walk by the paper's constraints (Eq. 11-14 with the sign slip
fixed; problem.problem).
"""

from __future__ import annotations

import numpy as np

from ..gait.functions import CYCLE_S
from ..simulation import walk_metrics
from ..simulation.metrics import support_margins_mm
from ..simulation.perturbations import Perturbation
from .commands import zmp_controls
from .fit import fit_walk

#: How far before a fall the CoP is looked at, s.
FALL_WINDOW_S = 0.5


def paper_feasible(metrics: dict, standing_com_height_mm: float) -> bool:
    """Whether a walk meets the paper's constraints: |X_f| <= 20 mm, |R_f| <= 5 deg, Y_f >= Y_min, N = 240."""
    from ..problem.problem import com_height_min_mm, violations

    v = violations(metrics["lateral_mm"], metrics["yaw_deg"], metrics["com_height_mm"], metrics["samples"],
                   com_height_min_mm=com_height_min_mm(standing_com_height_mm))
    return bool(np.sum(v) == 0.0)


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


def evaluate(sim, walk) -> dict:
    """The ZMP walk and its Eq. 1 fit, each walked once by `sim`: metrics, feasibility, fall diagnosis."""
    traj, metrics = walk_zmp(sim, walk)
    fit = fit_walk(walk)
    paper_cycle = abs(fit.cycle_s - CYCLE_S) < 1e-9 and sim_space_dim(sim) == len(fit.x)
    fit_traj = sim.walk(fit.x) if paper_cycle else None
    out = {
        "plan": walk.summary(),
        "walk": {**metrics, "feasible": paper_feasible(metrics, sim.standing_com_height_mm)},
        "fit": fit.as_dict(),
    }
    if not metrics["completed"]:
        out["walk"]["fall"] = cop_before_fall(traj, walk)
    if fit_traj is None:
        out["fit"]["walk_skipped"] = (f"the fit's cycle is {fit.cycle_s:g} s, not the paper's {CYCLE_S:g} s: walk its "
                                      "params file in the free-cycle space (x has cycle_s after the 16)")
    else:
        fm = walk_metrics(fit_traj)
        out["fit"]["walk"] = {**fm, "feasible": paper_feasible(fm, sim.standing_com_height_mm)}
        if not fm["completed"]:
            out["fit"]["walk"]["fall"] = cop_before_fall(fit_traj)
    return out


def sim_space_dim(sim) -> int:
    """Design-vector length the simulator walks (16 for the paper's space)."""
    space = getattr(sim, "space", None) or getattr(sim.settings, "gait", None)
    return int(space.dim) if space is not None else 16
