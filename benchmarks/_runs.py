"""What the optimization benchmarks share: one resumable run of a method (sao by default), then `gaitopt verify`
of its best gait."""

from __future__ import annotations

import json
import resource
import statistics
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from gaitopt.config import load_config, to_dict
from gaitopt.executors import make_executor
from gaitopt.executors.cores import available_cores
from gaitopt.optimizers import minimize
from gaitopt.storage import RunDatabase
from gaitopt.verify import choose_result, verify_design


def spread(values) -> str:
    """median [min - max] of the values given (None left out), 3 significant digits; "-" for none."""
    values = [v for v in values if v is not None]
    if not values:
        return "-"
    return f"{statistics.median(values):.3g} [{min(values):.3g} - {max(values):.3g}]"


def walking_gaits(rows_path) -> list[tuple[int, list]]:
    """(seed, design vector) of each `walking` run in benchmarks/robust.py's cached rows, by seed."""
    rows = json.loads(Path(rows_path).read_text())
    gaits = sorted(((r["seed"], r["x"]) for r in rows.values() if r["config"] == "walking"), key=lambda g: g[0])
    if not gaits:
        raise SystemExit(f"{rows_path}: no `walking` rows; run benchmarks/robust.py --configs walking first")
    return gaits


def cpu_s(who: int = resource.RUSAGE_SELF) -> float:
    """CPU seconds (user + system) of this process (RUSAGE_SELF) or of its children that have ended
    (RUSAGE_CHILDREN): a machine's load slows the wall clock, not these."""
    usage = resource.getrusage(who)
    return usage.ru_utime + usage.ru_stime


def verify_draw_walks(judged, x, draws: int, threads: int, change=None) -> list[dict]:
    """x walked on the first `draws` of verify's perturbations (its seed, VERIFY_SEED, of the problem's own
    ranges) under `judged` (a problem at the verify setting, scored as a single walk): the walks `gaitopt
    verify` judges, scored. `change(perturbations)`, if given, returns the list walked instead."""
    from gaitopt.simulation.perturbations import draw_perturbations
    from gaitopt.verify import VERIFY_SEED

    judged = judged.single_walk()
    sim = judged.simulator()
    perturbations = draw_perturbations(draws, sim.model.nbody, sim.model.nu, VERIFY_SEED, judged.perturbation_ranges)
    if change is not None:
        perturbations = change(perturbations)
    return judged.score_walks(sim.walk_batch([np.asarray(x, dtype=float)] * draws, nthread=threads,
                                             perturbations=perturbations))


def optimize_and_verify(out: Path, overrides: dict, seed: int, budget: int, workers, draws: int) -> dict:
    """The config's method (sao unless `overrides` names one) under the config `overrides` (dotted names) into
    `out` (resumed if there), as `gaitopt optimize` does it: the search at the search setting, the result chosen
    at the verify setting (verify.choose_result, cached in the run database), then verified with `draws` new
    perturbations.

    One row: what the run found, the chosen gait's nominal walk at the verify setting and its
    verification, and the wall time of each part (of a resumed run, this call's part: `search_resumed_evaluations`
    were stored before it); with a process pool also the search's CPU seconds:
    the method's own process (`search_own_cpu_s`) and the walkers (`search_walker_cpu_s`, their start included),
    which the machine's load does not inflate as it does walls, and the walk engine's planning inside
    the walkers (`search_plan_s`, its wall time there: under load, more than its CPU time).
    """
    config = load_config(None, {**overrides, "budget": budget, "seed": seed})
    problem, judged = config.problem("search"), config.problem("verify")
    out.mkdir(parents=True, exist_ok=True)
    executor = make_executor(workers)
    own = isinstance(executor, ProcessPoolExecutor)  # the walks in child processes: their CPU apart from the method's
    start, began_at = time.perf_counter(), time.time()
    own_cpu, child_cpu = cpu_s(), cpu_s(resource.RUSAGE_CHILDREN)
    try:
        with RunDatabase.in_directory(out) as store:
            if "config" not in store.info():  # as `gaitopt optimize` keeps it: report, verify read the run's space
                store.set_info(config=to_dict(config), identity=config.identity(), seed=seed, method=config.method)
            resumed = store.count("ok")  # evaluations stored before this call
            result = minimize(problem, method=config.method, budget=budget, seed=seed, executor=executor, store=store,
                              options=config.method_options(), prior=config.prior)
            search_s = time.perf_counter() - start
            own_cpu = cpu_s() - own_cpu
            executor.shutdown()  # its processes end, so their CPU time is counted
            child_cpu = cpu_s(resource.RUSAGE_CHILDREN) - child_cpu
            rows = store.rows()
            cached = store.info().get("holdout")
            chosen = choose_result(judged, rows, config.robust.holdout_top, config.robust.holdout_draws,
                                   nthread=available_cores(), cached=cached)
            if chosen["holdout"] is not None and chosen["holdout"] != cached:
                store.set_info(holdout=chosen["holdout"])
    finally:
        executor.shutdown()
    choose_s = time.perf_counter() - start - search_s
    m = chosen["nominal"]
    score = chosen["score"]
    row = {"seed": seed, "space": config.gait.describe(), "n_walks": result.n_walks,
           "n_evaluations": result.n_evaluations, "search_feasible": result.feasible,
           "feasible": chosen["feasible"], "forward_mm": m.get("forward_mm"), "forward_q_mm": score.get("forward_q_mm"),
           "walks_feasible_share": score.get("walks_feasible_share"), "slip_mm": m.get("slip_mm"),
           "steps": m.get("steps"), "air_fraction": m.get("air_fraction"), "clearance_mm": m.get("clearance_mm"),
           "cost_of_transport": m.get("cost_of_transport"), "rollover_share": m.get("rollover_share"),
           "toe_load_share_mean": m.get("toe_load_share_mean"), "electrical_j": m.get("electrical_j"),
           "toe_spring_stored_j": m.get("toe_spring_stored_j"), "toe_spring_returned_j": m.get("toe_spring_returned_j"),
           "foot": config.foot,
           "search_settings": problem.describe(), "verify_settings": judged.describe(),
           "x": [float(v) for v in chosen["x"]], "search_s": search_s, "choose_s": choose_s,
           "search_resumed_evaluations": resumed}
    if own:  # CPU s of this call's search (of a resumed run, its last part): the method's process, the walkers, and
        # the walk engine's planning inside the walkers (its wall time, one plan per candidate walked here)
        plan_s = sum(float((r.metrics or {}).get("plan_s") or 0.0) for r in rows if r.started_at >= began_at)
        row.update(search_own_cpu_s=own_cpu, search_walker_cpu_s=child_cpu, search_plan_s=plan_s)
    tick = time.perf_counter()
    if draws:  # an infeasible result is verified too, as `gaitopt optimize` does
        v = verify_design(judged, chosen["x"], draws=draws)
        row.update(verified_feasible_rate=v["feasible_rate"], verified_forward_median_mm=v["forward_mm"]["median"],
                   dt_half_ok=v["dt_half_within_tolerance"], contact_model_ok=v["contact_model_within_tolerance"],
                   contact_model_feasible=v["contact_model"]["feasible"], weakest_factor=v["weakest_factor"],
                   push_ns=v["push_impulse_survived_ns"], verdict=v["verdict"],
                   verified_slip_median_mm=v["slip_mm"]["median"], verified_survival_rate=v["survival_rate"],
                   verified_breaks=v["breaks"])
    else:
        row.update(verified_feasible_rate=0.0, verified_forward_median_mm=None, dt_half_ok=False,
                   contact_model_ok=False, contact_model_feasible=False, weakest_factor="", push_ns=0.0,
                   verdict="none found", verified_slip_median_mm=None)
    row["verify_s"] = time.perf_counter() - tick
    return row


def verify_unsearched(out: Path, overrides: dict, seed: int, budget: int, workers, draws: int) -> dict:
    """A row of the same form for a design that is not searched: the config's prior centre (a space's default
    design, e.g. placo's default ZMP walk) verified as a search's result is (0 walks of search, no choice)."""
    config = load_config(None, {**overrides, "budget": budget, "seed": seed})
    judged = config.problem("verify")
    x = judged.prior_centre()
    m = judged.single_walk().evaluate(x)
    tick = time.perf_counter()
    v = verify_design(judged, x, draws=draws)
    return {"seed": seed, "space": config.gait.describe(), "n_walks": 0, "n_evaluations": 0, "search_feasible": None,
            "feasible": m["feasible"], "forward_mm": m["forward_mm"], "slip_mm": m["slip_mm"], "steps": m["steps"],
            "air_fraction": m["air_fraction"], "clearance_mm": m["clearance_mm"],
            "cost_of_transport": m.get("cost_of_transport"), "rollover_share": m.get("rollover_share"),
            "toe_load_share_mean": m.get("toe_load_share_mean"), "electrical_j": m.get("electrical_j"),
            "foot": config.foot, "verify_settings": judged.describe(), "x": [float(a) for a in x],
            "search_s": 0.0, "choose_s": 0.0, "verified_feasible_rate": v["feasible_rate"],
            "verified_forward_median_mm": v["forward_mm"]["median"], "dt_half_ok": v["dt_half_within_tolerance"],
            "contact_model_ok": v["contact_model_within_tolerance"],
            "contact_model_feasible": v["contact_model"]["feasible"], "weakest_factor": v["weakest_factor"],
            "push_ns": v["push_impulse_survived_ns"], "verdict": v["verdict"],
            "verified_slip_median_mm": v["slip_mm"]["median"], "verified_survival_rate": v["survival_rate"],
            "verified_breaks": v["breaks"], "verify_s": time.perf_counter() - tick}
