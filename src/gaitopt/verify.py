"""Verification of a gait: half the time step, and perturbations drawn with a fixed seed.

An optimizer exploits whatever the simulator lets it (DESIGN.md section 5), so a reported gait
is re-simulated (1) at half the integrator time step and (2) under N perturbations, each drawing
at once: design-vector noise (+-0.5 deg per coefficient), floor friction (+-20 %), every link
mass and inertia (+-10 %, independently per body), servo delay (0-20 ms), servo gain (+-20 %)
and a lateral push on the torso (up to 1.5 N, about a tenth of the robot's weight, for 0.1 s at
a random time in the walk). A gait feasible in fewer than 80 % of them is labelled fragile.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from .problem.problem import GaitProblem
from .simulation.walk import Perturbation, SimSettings, WalkSimulator

#: A gait is robust when at least this fraction of perturbed walks is feasible.
ROBUST_RATE = 0.8
#: Allowed change when the time step is halved: forward mm, lateral mm, yaw deg (issue 7).
DT_TOLERANCE = {"forward_mm": 5.0, "lateral_mm": 5.0, "yaw_deg": 1.0}
SPREAD_KEYS = ("forward_mm", "lateral_mm", "yaw_deg", "com_height_mm", "slip_mm")


@dataclass(frozen=True)
class PerturbationRanges:
    """Half-widths of the perturbations (see module docstring)."""

    design_noise_deg: float = 0.5
    friction: float = 0.2
    mass: float = 0.1
    max_delay_s: float = 0.020
    gain: float = 0.2
    max_push_n: float = 1.5
    push_duration_s: float = 0.1


def draw_perturbations(n: int, nbody: int, seed: int, ranges: PerturbationRanges = PerturbationRanges()) -> list[Perturbation]:
    """n perturbations, reproducible by seed."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        masses = 1.0 + rng.uniform(-ranges.mass, ranges.mass, nbody)
        masses[0] = 1.0  # the world body
        out.append(Perturbation(
            servo_delay_s=float(rng.uniform(0.0, ranges.max_delay_s)),
            servo_gain_scale=float(1.0 + rng.uniform(-ranges.gain, ranges.gain)),
            floor_friction_scale=float(1.0 + rng.uniform(-ranges.friction, ranges.friction)),
            mass_scale=tuple(float(v) for v in masses),
            push_n=float(rng.uniform(-ranges.max_push_n, ranges.max_push_n)),
            push_start_s=float(rng.uniform(0.5, 3.5)),
            push_duration_s=ranges.push_duration_s,
            design_noise_deg=tuple(float(v) for v in rng.uniform(-ranges.design_noise_deg, ranges.design_noise_deg, 16)),
        ))
    return out


def _spread(values) -> dict:
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if not len(v):
        return {"median": None, "p5": None, "p95": None}
    return {"median": float(np.median(v)), "p5": float(np.percentile(v, 5)), "p95": float(np.percentile(v, 95))}


def verify_design(x, foot: str = "toed", settings: SimSettings | None = None, samples: int = 20, seed: int = 12345,
                  max_slip_mm: float | None = None) -> dict:
    """Re-simulate x at dt/2 and under `samples` perturbations; feasibility rate, spreads and verdict."""
    settings = settings or SimSettings()
    x = np.asarray(x, dtype=float)
    problem = GaitProblem(foot=foot, settings=settings, max_slip_mm=max_slip_mm)
    sim = WalkSimulator(foot, settings)
    nominal = problem.score_walk(sim.walk(x))
    half = problem.score_walk(WalkSimulator(foot, settings.halved()).walk(x))
    changes = {k: abs(half[k] - nominal[k]) for k in DT_TOLERANCE}
    dt_ok = all(changes[k] <= tol for k, tol in DT_TOLERANCE.items())
    perturbations = draw_perturbations(samples, sim.model.nbody, seed)
    runs = []
    for start in range(0, samples, 8):
        chunk = perturbations[start : start + 8]
        for r in sim.walk_batch([x] * len(chunk), perturbations=chunk):
            runs.append(score_perturbed(problem, sim, r))
    feasible = [r["feasible"] for r in runs]
    rate = float(np.mean(feasible)) if runs else float("nan")
    report = {
        "foot": foot,
        "samples": samples,
        "seed": seed,
        "nominal": _scalars(nominal),
        "dt_half": _scalars(half),
        "dt_half_change": changes,
        "dt_half_within_tolerance": dt_ok,
        "feasible_rate": rate,
        "verdict": "robust" if runs and rate >= ROBUST_RATE and dt_ok else "fragile",
        "ranges": asdict(PerturbationRanges()),
    }
    for key in SPREAD_KEYS:
        report[key] = _spread([r[key] for r in runs])
    report["perturbed"] = [_scalars(r) for r in runs]
    return report


def score_perturbed(problem: GaitProblem, sim: WalkSimulator, result) -> dict:
    """Score a perturbed walk; the CoM-height bound moves with the perturbed robot's standing CoM.

    Scaling link masses moves the standing CoM by several mm; the 243 mm bound is meant to catch
    a fall, not a heavier shank, so Y_f is compared after removing that shift (both are stored).
    """
    metrics = problem.score_walk(result)
    shift = float(result.com_mm[0, 2] - sim.standing_com_height_mm)
    metrics["com_height_raw_mm"] = metrics["com_height_mm"]
    metrics["standing_shift_mm"] = shift
    metrics["com_height_mm"] = metrics["com_height_mm"] - shift
    return problem.score(metrics)


def _scalars(metrics: dict) -> dict:
    return {k: v for k, v in metrics.items() if isinstance(v, (int, float, bool, str)) and k != "wall_s"}
