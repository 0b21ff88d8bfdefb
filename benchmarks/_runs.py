"""What the optimization benchmarks share: one resumable run of sao, then `gaitopt verify` of its best gait."""

from __future__ import annotations

from pathlib import Path

from gaitopt.config import load_config
from gaitopt.executors import make_executor
from gaitopt.optimizers import minimize
from gaitopt.storage import RunDatabase
from gaitopt.verify import verify_design


def optimize_and_verify(out: Path, overrides: dict, seed: int, budget: int, workers, samples: int) -> dict:
    """sao under the config `overrides` (dotted names) into `out` (resumed if there), then verify its best.

    One row: what the run found (nominal and, for the robust objective, the K-walk score) and what
    verification with `samples` new perturbations says of it.
    """
    config = load_config(None, {**overrides, "budget": budget, "seed": seed})
    problem = config.problem()
    out.mkdir(parents=True, exist_ok=True)
    executor = make_executor(workers)
    try:
        with RunDatabase.in_directory(out) as store:
            result = minimize(problem, method="sao", budget=budget, seed=seed, executor=executor, store=store,
                              options=config.sao, prior=config.prior)
            simulations = sum(int(r.metrics.get("walks", 1)) for r in store.rows() if r.status != "running")
    finally:
        executor.shutdown()
    m = result.metrics
    row = {"seed": seed, "space": config.gait.describe(), "nfev": result.nfev, "simulations": simulations,
           "feasible": result.feasible, "forward_mm": m.get("forward_mm"), "forward_q_mm": m.get("forward_q_mm"),
           "walk_feasible_rate": m.get("feasible_rate"), "slip_mm": m.get("slip_mm"), "x": [float(v) for v in result.x]}
    if result.feasible:
        v = verify_design(problem, result.x, draws=samples)
        row.update(verified_feasible_rate=v["feasible_rate"], verified_forward_median_mm=v["forward_mm"]["median"],
                   dt_half_ok=v["dt_half_within_tolerance"], contact_model_ok=v["contact_model_within_tolerance"],
                   contact_model_feasible=v["contact_model"]["feasible"], weakest_factor=v["weakest_factor"],
                   push_ns=v["push_impulse_survived_ns"], verdict=v["verdict"])
    else:
        row.update(verified_feasible_rate=0.0, verified_forward_median_mm=None, dt_half_ok=False,
                   contact_model_ok=False, contact_model_feasible=False, weakest_factor="", push_ns=0.0,
                   verdict="none found")
    return row
