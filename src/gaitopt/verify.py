"""Verification of a gait: does it survive another simulator setting and realistic hardware error?

An optimizer exploits whatever the simulator lets it (DESIGN.md section 5), so every reported
gait is re-simulated
1. at half the integrator time step (numerical convergence),
2. under the other contact model (`SimSettings.other_contact_model`: the model-form check),
3. under `draws` joint draws of every hardware and environment factor of
   `simulation.perturbations` (friction 0.4-1.0, link masses, servo gain, torque limit, delay,
   per-servo trim, backlash, design noise), with a fixed seed,
4. one factor at a time (`by_factor`: each factor's feasible rate over the first
   `factor_draws` draws, each keeping only that factor, and the factor that breaks the gait most,
   `weakest_factor`: "none" when none does),
5. under lateral pushes of growing impulse on the torso: the largest impulse survived, in N*s.

What breaks (`what_breaks`): for every perturbed walk, which constraints fail
(problem.CONSTRAINT_LABELS); per constraint, in how many walks it fails and in how many it is the
only cause; and the survival rate, the share of walks that meet the paper's Eq. 11-14 (no fall,
straight, upright) beside `feasible_rate`, the share that meets every constraint of the problem
(walking required included, for the default problem).

Every design space gets the same checks, the same draws: a gait given as joint frames (gait.frames)
or by a walk engine (zmp.space) takes the `design` factor on its commands, as the error of Eq. 1's
form that the coefficients' noise makes on the trig gaits (gait.functions.design_error).

Tolerances (dt/2 and contact model): forward 5 mm, lateral 5 mm, yaw 1 deg. A gait is "robust"
when both checks hold and at least 80 % of the joint draws are feasible; else "fragile".

The nominal walk (the design at the verify setting, unperturbed) is the walk the report draws:
`verification` returns its trajectory beside the report, and `write_nominal_walk` keeps it next
to verify.json (VERIFY.nominal-HASH.npz, storage.walk_file) with its identity (`walk_identity`:
design, problem and setting, code and MuJoCo versions), so that `read_nominal_walk` gives it back
only to the same design, problem and setting.
"""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path

import numpy as np

from .executors.cores import available_cores
from .gait.space import reads_gyro
from .problem.problem import (CONSTRAINT_LABELS, PAPER_CONSTRAINTS, PAPER_FORWARD_MM, WALKING_CONSTRAINTS,
                              GaitProblem, com_height_min_mm)
from .problem.ranking import rank_key, ranked
from .simulation.perturbations import FACTORS, Perturbation, draw_perturbations, only_factor
from .simulation.trajectory import Trajectory
from .storage.rundb import design_hash
from .storage.walk_file import read_walk, write_walk
from .version import __version__

#: Perturbed walks of a verification (one per draw), the seed of their draws, and the draws of each
#: one-factor check: the defaults of `gaitopt verify`, `[verify]` and the functions below.
VERIFY_DRAWS = 50
VERIFY_SEED = 12345
VERIFY_FACTOR_DRAWS = 10

#: A gait is robust when at least this fraction of perturbed walks is feasible.
ROBUST_RATE = 0.8
#: Allowed change when the time step is halved or the contact model swapped: forward mm, lateral mm, yaw deg.
DT_TOLERANCE = {"forward_mm": 5.0, "lateral_mm": 5.0, "yaw_deg": 1.0}
SPREAD_KEYS = ("forward_mm", "lateral_mm", "yaw_deg", "com_height_mm", "slip_mm", "steps", "air_fraction",
               "clearance_mm", "cost_of_transport", "rollover_share", "heel_strike_share", "toe_off_share",
               "com_vertical_sine_r2")
#: Lateral pushes tried, N, each for PUSH_DURATION_S at PUSH_START_S, both directions.
PUSH_FORCES_N = (0.5, 1.0, 2.0, 3.0, 4.0, 6.0, 8.0, 12.0)
PUSH_DURATION_S = 0.1
PUSH_START_S = 2.0
#: Walks per batched call.
_CHUNK = 8


def _spread(values) -> dict:
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if not len(v):
        return {"median": None, "p5": None, "p95": None}
    return {"median": float(np.median(v)), "p5": float(np.percentile(v, 5)), "p95": float(np.percentile(v, 95))}


def scalars(metrics: dict) -> dict:
    """The scalar, JSON-ready entries of an outcome (no lists, no timings)."""
    return {k: v for k, v in metrics.items() if isinstance(v, (int, float, bool, str)) and k != "wall_s"}


def _walk_all(problem: GaitProblem, x: np.ndarray, perturbations: list[Perturbation], tick=None) -> list[dict]:
    sim = problem.simulator()
    out = []
    for start in range(0, len(perturbations), _CHUNK):
        chunk = perturbations[start : start + _CHUNK]
        out.extend(problem.score_walks(sim.walk_batch([x] * len(chunk), nthread=available_cores(),
                                                      perturbations=chunk)))
        if tick is not None:
            tick(len(chunk))
    return out


def _changes(a: dict, b: dict) -> dict:
    return {k: abs(a[k] - b[k]) for k in DT_TOLERANCE}


def weakest_factor(by_factor: dict) -> str:
    """The factor whose one-factor draws hold least often (the first of a tie), "none" when every factor's
    draws all hold (no factor alone breaks the gait), "" when no factor was checked."""
    if not by_factor:
        return ""
    weakest = min(by_factor, key=by_factor.get)
    return "none" if by_factor[weakest] >= 1.0 else weakest


def _within(changes: dict) -> bool:
    return all(changes[k] <= tol for k, tol in DT_TOLERANCE.items())


def largest_push_survived(problem: GaitProblem, x: np.ndarray, tick=None) -> float:
    """Largest lateral impulse, N*s, that the gait survives from both sides (0 when none).

    Survives: the walk completes all its samples and ends upright (CoM above Y_min); pushes
    are tried in increasing order and the first failure ends the ladder.
    """
    pushes = [Perturbation(push_n=sign * f, push_start_s=PUSH_START_S, push_duration_s=PUSH_DURATION_S)
              for f in PUSH_FORCES_N for sign in (1.0, -1.0)]
    runs = _walk_all(problem, x, pushes, tick)
    best = 0.0
    for k, force in enumerate(PUSH_FORCES_N):
        pair = runs[2 * k : 2 * k + 2]
        upright = all(r["samples"] == problem.settings.n_samples
                      and r["com_height_mm"] >= com_height_min_mm(r["start_com_height_mm"]) for r in pair)
        if not upright:
            break
        best = force * PUSH_DURATION_S
    return best


def factors_for(problem: GaitProblem) -> tuple[str, ...]:
    """The perturbation factors that can act on the problem's gaits (an open-loop gait reads no gyro)."""
    return tuple(f for f in FACTORS if f != "gyro" or reads_gyro(problem.space.stabilizer))


def violated(problem: GaitProblem, walks) -> list[list[str]]:
    """For each scored walk, the names of the constraints it fails (problem.CONSTRAINT_LABELS order)."""
    return [[name for name, v in problem.constraint_violations(w).items() if v > 0.0] for w in walks]


def what_breaks(failed: list[list[str]], constraints) -> dict:
    """What breaks a gait under perturbation, from each walk's failed constraints (pure).

    failed: per walk, the names of the constraints it fails; constraints: every constraint checked.
    Returns {"walks": n, "failed": {name: walks it fails}, "only_cause": {name: walks in which it is
    the only one failing}, "survival_rate": share of walks that fail none of Eq. 11-14
    (PAPER_CONSTRAINTS: no fall, straight, upright), "feasible_rate": share that fail none}.
    """
    n = len(failed)
    counts = {name: sum(name in f for f in failed) for name in constraints}
    only = {name: sum(f == [name] for f in failed) for name in constraints}
    share = (lambda k: k / n) if n else (lambda k: float("nan"))
    return {"walks": n, "failed": counts, "only_cause": only,
            "survival_rate": share(sum(not set(f) & set(PAPER_CONSTRAINTS) for f in failed)),
            "feasible_rate": share(sum(not f for f in failed))}


def breaks_rows(breaks: dict) -> list[tuple[str, str, int, int]]:
    """(name, what it asks, walks it fails, walks it alone fails) of each constraint that fails any walk,
    the most failed first: the rows of the "what breaks" table of `gaitopt verify` and the report."""
    rows = [(name, CONSTRAINT_LABELS.get(name, name), int(k), int(breaks["only_cause"].get(name, 0)))
            for name, k in breaks["failed"].items() if k]
    return sorted(rows, key=lambda r: (-r[2], -r[3], r[0]))


def verify_design(problem: GaitProblem, x, draws: int = VERIFY_DRAWS, seed: int = VERIFY_SEED,
                  factor_draws: int = VERIFY_FACTOR_DRAWS, progress=None) -> dict:
    """Re-simulate x (problem units, deg) under the checks of the module docstring; a JSON-ready report.

    `problem` gives the walk: foot, physics (the verify setting), servo model, design space and
    constraints; each walk is scored as a single walk of the paper's problem with those constraints.
    `progress(done, total)`, if given, is called as the walks finish (counted in walks).
    """
    return verification(problem, x, draws, seed, factor_draws, progress)[0]


def verification(problem: GaitProblem, x, draws: int = VERIFY_DRAWS, seed: int = VERIFY_SEED,
                 factor_draws: int = VERIFY_FACTOR_DRAWS, progress=None) -> tuple[dict, Trajectory]:
    """(verify_design's report, the trajectory of its nominal walk): the same walks, the nominal one kept."""
    problem = problem.single_walk()
    settings = problem.settings
    x = np.asarray(x, dtype=float)
    factor_draws = min(factor_draws, draws)  # the one-factor walks reuse the joint draws' values
    total = 3 + draws + len(factors_for(problem)) * factor_draws + 2 * len(PUSH_FORCES_N)
    done = 0

    def tick(n: int) -> None:
        nonlocal done
        done += n
        if progress is not None:
            progress(min(done, total), total)

    nominal_walk = problem.simulator().walk(x)  # problem.evaluate's walk, its trajectory kept
    nominal = {**problem.score_walks([nominal_walk])[0], "n_walks": 1, "status": "ok"}
    half = problem.with_settings(settings.halved()).evaluate(x)
    other_settings = settings.other_contact_model()
    other = problem.with_settings(other_settings).evaluate(x)
    tick(3)
    dt_change, contact_change = _changes(half, nominal), _changes(other, nominal)
    model = problem.simulator().model
    perturbations = draw_perturbations(draws, model.nbody, model.nu, seed, problem.perturbation_ranges)
    runs = _walk_all(problem, x, perturbations[:draws], tick)
    rate = float(np.mean([r["feasible"] for r in runs])) if runs else float("nan")
    failed = violated(problem, runs)
    breaks = what_breaks(failed, problem.constraint_violations(nominal))
    by_factor = {}
    for factor in factors_for(problem):
        factor_runs = _walk_all(problem, x, [only_factor(p, factor) for p in perturbations[:factor_draws]], tick)
        by_factor[factor] = float(np.mean([r["feasible"] for r in factor_runs])) if factor_runs else float("nan")
    weakest = weakest_factor(by_factor)
    dt_ok, contact_ok = _within(dt_change), _within(contact_change) and other["feasible"] == nominal["feasible"]
    report = {
        "foot": problem.foot,
        "x": [float(v) for v in x],
        "gait": problem.space.describe(),
        "settings": problem.describe(),
        "draws": draws,
        "seed": seed,
        "nominal": scalars(nominal),
        "dt_half": scalars(half),
        "dt_half_change": dt_change,
        "dt_half_within_tolerance": dt_ok,
        "other_contact_model": other_settings.describe(),
        "contact_model": scalars(other),
        "contact_model_change": contact_change,
        "contact_model_within_tolerance": contact_ok,
        "feasible_rate": rate,
        "survival_rate": breaks["survival_rate"],
        "breaks": breaks,
        "by_factor": by_factor,
        "weakest_factor": weakest,
        "push_impulse_survived_ns": largest_push_survived(problem, x, tick),
        "verdict": "robust" if runs and rate >= ROBUST_RATE and dt_ok and contact_ok else "fragile",
        "ranges": asdict(problem.perturbation_ranges),
    }
    for key in SPREAD_KEYS:
        report[key] = _spread([r[key] for r in runs])
    report["perturbed"] = [{**scalars(r), "failed": f} for r, f in zip(runs, failed)]
    return report, nominal_walk


def walk_identity(problem: GaitProblem, x) -> dict:
    """What makes a nominal walk the walk of (problem, x): the design's hash, the single-walk problem's key
    (foot, physics setting, servo model, design space, constraints), the gaitopt and MuJoCo versions."""
    import mujoco

    return {"design": design_hash(np.asarray(x, dtype=float)), "problem": problem.single_walk().key(),
            "gaitopt version": __version__, "MuJoCo version": mujoco.__version__}


def nominal_walk_path(verify_json: str | Path, x) -> Path:
    """Where the nominal walk of design x is kept beside a verify report: VERIFY.nominal-HASH.npz, HASH the
    first 12 hex digits of the design's hash (storage.rundb.design_hash)."""
    path = Path(verify_json)
    return path.with_name(f"{path.stem}.nominal-{design_hash(np.asarray(x, dtype=float))[:12]}.npz")


def write_nominal_walk(verify_json: str | Path, problem: GaitProblem, x, walk: Trajectory) -> Path:
    """Keep verify's nominal walk of x beside `verify_json` (storage.walk_file), removing the nominal walks of
    other designs kept there before; returns its path."""
    path = nominal_walk_path(verify_json, x)
    for old in path.parent.glob(f"{Path(verify_json).stem}.nominal-*.npz"):
        if old != path:
            old.unlink(missing_ok=True)
    return write_walk(path, walk, walk_identity(problem, x))


def read_nominal_walk(verify_json: str | Path, problem: GaitProblem, x):
    """(Trajectory, path, "") of verify's nominal walk of x kept beside `verify_json` when it is the walk of this
    problem (foot, setting, servo model, space) and design; else (None, path, why): missing, unreadable or stale."""
    path = nominal_walk_path(verify_json, x)
    walk, why = read_walk(path, walk_identity(problem, x), x, problem.simulator())
    return walk, path, why


def _holds(violations: dict, names) -> str:
    bad = [n for n in names if violations.get(n, 0.0) > 0.0]
    return "fails: " + ", ".join(bad) if bad else "holds"


def result_rows(problem: GaitProblem, nominal: dict, search: dict | None = None,
                holdout: dict | None = None) -> list[tuple[str, str, str]]:
    """(what, gaitopt's value, the paper's) of how a result is judged, in the same words for `gaitopt optimize`'s
    table and the report, each constraint set under its own name.

    nominal: the metrics of the nominal walk at the verify setting, judged by the paper's Eq. 11-14 and, when the
    problem requires it, by walking required, and its F of Eq. 16; search: the result's own evaluation in the
    search ({"objective", "feasible"} and, for a robust problem, "walks_feasible_share", "n_walks"); holdout: its
    robust score on the nominal walk and the hold-out draws (verify.holdout_choice's "score").
    """
    single = problem.single_walk()
    v = single.constraint_violations(nominal)
    f = single.score(nominal)["objective"]
    rows = [("nominal walk: Eq. 11-14 (straight, upright, no fall)", _holds(v, PAPER_CONSTRAINTS), "holds")]
    if single.walking is not None:
        rows.append(("nominal walk: walking required", _holds(v, WALKING_CONSTRAINTS), "-"))
    rows.append(("nominal walk: F = -Z_f + 1000 P (Eq. 16), mm", f"{f:.3f}", f"{-PAPER_FORWARD_MM:.3f}"))
    robust = hasattr(problem, "chance")
    if search is not None:
        if robust:
            rows.append((f"search: robust score -Z_f p{problem.quantile * 100:g} + 1000 P_chance, mm",
                         f"{float(search['objective']):.3f}", "-"))
            share = search.get("walks_feasible_share")
            ran = search.get("n_walks")
            rows.append((f"search: chance constraint, >= {problem.chance * 100:g} % of {problem.walks_per_evaluation} "
                         "walks", ("holds" if search["feasible"] else "fails")
                         + (f", {share * 100:.0f} % of {ran} walks run feasible" if share is not None else ""), "-"))
        else:
            rows.append(("search: F at the search setting, mm", f"{float(search['objective']):.3f}", "-"))
    if holdout is not None:
        n = int(holdout["n_walks"])
        rows.append((f"hold-out: robust score -Z_f p{problem.quantile * 100:g} + 1000 P_chance, mm",
                     f"{float(holdout['objective']):.3f}", "-"))
        rows.append((f"hold-out: chance constraint, >= {problem.chance * 100:g} % of {n} walks (nominal + draws)",
                     f"{'holds' if holdout['feasible'] else 'fails'}, "
                     f"{round(holdout['walks_feasible_share'] * n)} of {n} feasible", "-"))
    return rows


def choose_result(judged, evaluations, top: int, draws: int, nthread: int = 1, cached: dict | None = None,
                  progress=None) -> dict:
    """The result of a run at the verify setting; `judged` is the run's problem at that setting.

    A robust problem: the best of the run's `top` best evaluations (ranking.rank_key) by the robust
    score on the nominal walk and `draws` hold-out draws (`holdout_choice`; `cached`, a stored
    earlier choice of the same candidates and draws, is used as it is). Otherwise, or with no
    hold-out draws: the run's best, its nominal walk at the verify setting.
    Returns {"x", "feasible", "objective", "nominal" (scalar metrics), "by", "holdout" (or None)};
    `progress(done, total)` is called in walks while the hold-out walks run.
    """
    ok = ranked(e for e in evaluations if getattr(e, "status", "ok") == "ok")
    if not ok:
        raise ValueError("evaluations: no finished evaluation to choose from")
    if not hasattr(judged, "holdout_scores") or draws == 0:
        x = np.asarray(ok[0].x, dtype=float)
        out = judged.single_walk().evaluate(x)
        return {"x": x, "feasible": bool(out["feasible"]), "objective": float(out["objective"]),
                "nominal": scalars(out), "score": scalars(out), "holdout": None,
                "by": "the search's best, walked at the verify setting"}
    seqs = [int(e.seq) for e in ok[:top]]
    if not cached or cached.get("seqs") != seqs or cached.get("draws") != draws:
        cached = holdout_choice(judged, ok[:top], draws, nthread=nthread, progress=progress)
    pick = cached["chosen"]
    score = pick["score"]
    return {"x": np.asarray(pick["x"], dtype=float), "feasible": bool(score["feasible"]),
            "objective": float(score["objective"]), "nominal": score["nominal"], "score": score, "holdout": cached,
            "by": f"the best of the search's top {len(seqs)} on the nominal walk and {draws} hold-out draws"}


def holdout_choice(problem, candidates, draws: int, nthread: int = 1, progress=None) -> dict:
    """The run's result: the best of `candidates` (rows with x and seq) by the robust score of
    `problem` (a RobustGaitProblem at the verify setting) over the nominal walk and `draws` hold-out
    draws, a stream no batch of the search used. JSON-ready: every candidate's score and the choice."""
    candidates = list(candidates)
    scores = problem.holdout_scores([c.x for c in candidates], draws, nthread=nthread, progress=progress)
    table = [{"seq": int(c.seq), "x": [float(v) for v in c.x], "score": s} for c, s in zip(candidates, scores)]
    chosen = min(table, key=lambda t: rank_key(t["score"]["feasible"], t["score"]["objective"], t["seq"]))
    return {"seqs": [t["seq"] for t in table], "draws": int(draws), "settings": problem.describe(),
            "candidates": table, "chosen": chosen}
