"""Simulations each method needs on the toed robot: to the first feasible gait, to Z_f = 178 mm, best Z_f at the budget.

Every method (sao, de, cmaes, random) runs from each seed with the same budget on the same
problem (the paper's Eq. 10-16, default bounds and settings). Each run keeps its run database
in DIR/<foot>/<method>/seed<S>-budget<B>/run.db: running the command again resumes unfinished
runs (a finished one is only read) and redraws the plot, so a long benchmark can be stopped
and continued. Figures per method are the median and range over seeds:

- first feasible: 1-based index of the first simulation whose gait satisfies every constraint;
- to 178 mm: index of the first feasible simulation with forward distance Z_f >= 178 mm (the
  paper's optimum, 177.96 mm); a run that never gets there counts as "> B" in the median;
- best Z_f: the best feasible forward distance, mm, after all B simulations.

The convergence plot (DIR/convergence.png) shows the best feasible Z_f after each simulation
for every run.

    python benchmarks/sample_efficiency.py [--budget 1000] [--seeds 0-4] [--methods sao,de,cmaes,random]
        [--workers N | --scheduler local:N] [--out DIR] [--quick] [--json]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from gaitopt.executors import make_executor
from gaitopt.optimizers.minimize import METHODS, minimize
from gaitopt.problem.problem import GaitProblem
from gaitopt.simulation import SimSettings
from gaitopt.storage import RunDatabase

#: The paper's best forward distance, 177.96 mm, rounded: the Z_f every method is timed to.
TARGET_MM = 178.0
QUICK = {"budget": 48, "seeds": [0, 1]}


def parse_seeds(text: str) -> list[int]:
    """'0-4' or '0,2,5' -> a list of seeds."""
    seeds: list[int] = []
    for part in text.split(","):
        part = part.strip()
        if "-" in part[1:]:
            lo, hi = part.split("-", 1) if not part.startswith("-") else (part, part)
            seeds.extend(range(int(lo), int(hi) + 1))
        elif part:
            seeds.append(int(part))
    if not seeds:
        raise ValueError(f"seeds: '{text}' names no seed")
    return seeds


def run_dir(out: Path, foot: str, method: str, seed: int, budget: int) -> Path:
    """Where one run's database lives."""
    return Path(out) / foot / method / f"seed{seed}-budget{budget}"


def run_one(problem: GaitProblem, method: str, seed: int, budget: int, executor, out: Path, log=print) -> list:
    """Run (or resume, or only read when finished) one method from one seed; its rows in proposal order."""
    directory = run_dir(out, problem.foot, method, seed, budget)
    directory.mkdir(parents=True, exist_ok=True)
    key = {"method": method, "seed": seed, "budget": budget, "problem": problem.key()}
    with RunDatabase.in_directory(directory) as store:
        info = store.info()
        if "benchmark_key" in info and info["benchmark_key"] != key:
            raise SystemExit(f"{directory}: holds a run with other settings; use another --out")
        store.set_info(benchmark_key=key)
        done = store.count("ok") + store.count("failed")
        if done < budget:
            start = time.perf_counter()
            minimize(problem, method=method, budget=budget, seed=seed, executor=executor, store=store)
            log(f"  {problem.foot} {method} seed {seed}: {budget - done} simulations in {time.perf_counter() - start:.0f} s")
        return [r for r in store.rows() if r.status != "running"]


def run_stats(rows, budget: int, target_mm: float = TARGET_MM, foot: str = "toed") -> dict:
    """first_feasible, to_target (1-based, inf when never), best feasible Z_f (mm), and the Z_f curve."""
    best = math.nan
    curve = np.full(len(rows), np.nan)
    feasible_so_far = np.zeros(len(rows), dtype=int)
    first = to_target = math.inf
    feasible = 0
    for i, r in enumerate(rows):
        if r.status == "ok" and r.feasible:
            feasible += 1
            z = float(r.metrics["forward_mm"])
            first = min(first, i + 1)
            if z >= target_mm:
                to_target = min(to_target, i + 1)
            best = z if math.isnan(best) else max(best, z)
        curve[i] = best
        feasible_so_far[i] = feasible
    return {"simulations": len(rows), "first_feasible": first, "to_target": to_target, "best_forward_mm": best,
            "feasible_fraction": feasible / max(len(rows), 1), "curve": curve, "feasible_so_far": feasible_so_far,
            "budget": budget, "foot": foot}


def summarise(values: list[float]) -> dict:
    """Median and range of per-seed figures (inf: not reached; NaN: no feasible gait)."""
    arr = np.array(values, dtype=float)
    finite = arr[~np.isnan(arr)]
    if finite.size == 0:
        return {"median": math.nan, "min": math.nan, "max": math.nan}
    return {"median": float(np.median(finite)), "min": float(finite.min()), "max": float(finite.max())}


def _count(v: float, budget: int) -> str:
    return f">{budget}" if math.isinf(v) else ("-" if math.isnan(v) else f"{v:.0f}")


def _mm(v: float) -> str:
    return "none" if math.isnan(v) else f"{v:.1f}"


def ratio(de_median: float, sao_median: float, budget: int) -> dict:
    """de's median over sao's; when de never got there (> budget) the value is a lower bound, budget / sao."""
    if not math.isfinite(sao_median):
        return {"value": None, "lower_bound": False}
    if math.isinf(de_median):
        return {"value": budget / sao_median, "lower_bound": True}
    return {"value": de_median / sao_median, "lower_bound": False}


def clean(obj):
    """JSON-ready copy: numpy scalars to Python, inf and NaN to None (not reached / no feasible gait)."""
    if isinstance(obj, dict):
        return {str(k): clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [clean(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


def _spread(s: dict, fmt) -> str:
    return f"{fmt(s['median'])} [{fmt(s['min'])} - {fmt(s['max'])}]"


def plot(stats: dict, out: Path, budget: int, target_mm: float) -> Path:
    """PNG: best feasible Z_f after each simulation (top) and feasible simulations so far (bottom), every run."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colours = {"sao": "tab:red", "de": "tab:blue", "cmaes": "tab:green", "random": "tab:gray"}
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 7.5), dpi=120, sharex=True, height_ratios=(3, 2))
    for method, runs in stats.items():
        none = all(np.isnan(s["curve"]).all() for s in runs.values())
        for k, (seed, s) in enumerate(sorted(runs.items())):
            x = np.arange(1, len(s["curve"]) + 1)
            label = (f"{method} (no feasible gait)" if none else method) if k == 0 else None
            top.step(x, s["curve"], where="post", color=colours.get(method), alpha=0.8, lw=1.2, label=label)
            bottom.step(x, s["feasible_so_far"], where="post", color=colours.get(method), alpha=0.8, lw=1.2,
                        label=method if k == 0 else None)
    top.axhline(target_mm, color="k", ls="--", lw=0.8, label=f"{target_mm:.0f} mm (paper's optimum)")
    top.set_ylabel("best feasible forward distance Z_f, mm")
    top.set_title(f"{next(iter(next(iter(stats.values())).values()))['foot']} foot, budget {budget}, one line per seed")
    top.legend(loc="lower right", fontsize=8)
    bottom.set_ylabel("feasible simulations so far")
    bottom.set_xlabel("simulations")
    bottom.legend(loc="upper left", fontsize=8)
    for ax in (top, bottom):
        ax.set_xlim(0, budget)
        ax.grid(alpha=0.3)
    path = Path(out) / "convergence.png"
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def main() -> None:
    """Parse the flags, run or resume every run, print the table or the JSON object, draw the plot."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--budget", type=int, default=1000, help="simulations per run (default 1000, the CLI's)")
    parser.add_argument("--seeds", default="0-4", help="e.g. 0-4 or 0,3")
    parser.add_argument("--methods", default=",".join(METHODS))
    parser.add_argument("--foot", choices=("toed", "flat"), default="toed")
    parser.add_argument("--workers", default=None, help="N processes, 'serial' or 'threads:N' (default: the cores)")
    parser.add_argument("--scheduler", default=None, help="Dask: local:N or tcp://HOST:PORT")
    parser.add_argument("--target-mm", type=float, default=TARGET_MM)
    parser.add_argument("--out", default="runs/benchmarks", metavar="DIR", help="run databases and the plot")
    parser.add_argument("--quick", action="store_true", help=f"budget {QUICK['budget']}, seeds {QUICK['seeds']}")
    parser.add_argument("--integrator", default=None, choices=("rk4", "implicitfast", "euler", "implicit"),
                        help="simulation integrator (default: the project's default setting)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args()
    budget = QUICK["budget"] if args.quick else args.budget
    seeds = QUICK["seeds"] if args.quick else parse_seeds(args.seeds)
    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    unknown = [m for m in methods if m not in METHODS]
    if unknown or budget < 1:
        parser.error(f"methods: {unknown} not in {METHODS}" if unknown else "budget must be >= 1")
    log = (lambda *a: print(*a, file=sys.stderr)) if args.json else print
    out = Path(args.out)
    settings = SimSettings() if args.integrator is None else SimSettings(integrator=args.integrator)
    problem = GaitProblem(foot=args.foot, settings=settings)
    executor = make_executor(args.workers, args.scheduler)
    start = time.perf_counter()
    stats: dict = {m: {} for m in methods}
    try:
        for seed in seeds:
            for method in methods:
                rows = run_one(problem, method, seed, budget, executor, out, log)
                stats[method][seed] = run_stats(rows, budget, args.target_mm, args.foot)
    finally:
        executor.shutdown(wait=True)
    png = plot(stats, out, budget, args.target_mm)

    summary: dict = {}
    for method, runs in stats.items():
        per_seed = [runs[s] for s in seeds]
        summary[method] = {
            "first_feasible": summarise([r["first_feasible"] for r in per_seed]),
            "to_target": summarise([r["to_target"] for r in per_seed]),
            "best_forward_mm": summarise([r["best_forward_mm"] for r in per_seed]),
            "feasible_fraction": summarise([r["feasible_fraction"] for r in per_seed]),
            "per_seed": {s: {k: v for k, v in runs[s].items() if k not in ("curve", "feasible_so_far")} for s in seeds},
        }
    ratios = {}
    if "sao" in summary and "de" in summary:
        for what in ("first_feasible", "to_target"):
            ratios[f"de_over_sao_{what}"] = ratio(summary["de"][what]["median"], summary["sao"][what]["median"], budget)
    result = {"budget": budget, "seeds": seeds, "foot": args.foot, "target_mm": args.target_mm, "methods": summary,
              "ratios": ratios, "plot": str(png), "wall_s": time.perf_counter() - start,
              "command": " ".join(["python", "benchmarks/sample_efficiency.py", *sys.argv[1:]])}
    if args.json:
        print(json.dumps(clean(result)))
        return
    count = lambda v: _count(v, budget)  # noqa: E731
    print(f"\n{args.foot} foot, budget {budget}, seeds {seeds}: median [min - max] over seeds")
    head = f"to Z_f >= {args.target_mm:.0f} mm"
    print(f"{'method':8} {'first feasible':>22} {head:>22} {'best feasible Z_f, mm':>28} {'feasible':>9}")
    for method, s in summary.items():
        print(f"{method:8} {_spread(s['first_feasible'], count):>22} {_spread(s['to_target'], count):>22} "
              f"{_spread(s['best_forward_mm'], _mm):>28} {100 * s['feasible_fraction']['median']:8.1f}%")
    for name, r in ratios.items():
        if r["value"] is None:
            text = "n/a (sao did not get there within the budget)"
        elif r["lower_bound"]:
            text = f">= {r['value']:.2f}x (de did not get there within the budget)"
        else:
            text = f"{r['value']:.2f}x"
        print(f"simulations, de / sao, {name.removeprefix('de_over_sao_')}: {text}   (target >= 3x)")
    print(f"plot: {png}; run databases under {out}")


if __name__ == "__main__":
    main()
