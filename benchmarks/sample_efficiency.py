"""The optimizer benchmark: every method, with and without the prior, and the sao ablation, on the toed robot.

One command runs (or resumes) every (objective, variant, seed) run and prints one table per
objective: the paper's (Eq. 16 on the nominal walk) and the robust default of `gaitopt optimize`
(a low quantile of Z_f over K walks under a chance constraint; budgets count walks). A variant
is a method with the problem's prior designs offered (`prior`, the same designs for every method,
see gaitopt/optimizers/initial.py) or not (`no-prior`), or a part of sao switched off (the
ablation, with the prior, on the first objective only): `sao-no-trust-region`, `sao-no-local`,
`sao-no-confidence-bound`, `sao-single-network`, `sao-refit-30` (30 epochs for each warm
refit, half the default's), and changes rather than removals: `sao-thompson` (the local points
by Thompson sampling over the ensemble instead of by its lower confidence bound), `sao-spaced`
(the local points at least a trust-region side apart), `sao-ei` (the local points by expected
improvement with the constraints over the ensemble) and `sao-lean` (a cheaper fit). Each run keeps
its database in DIR/<foot>/<objective>/<prior|no-prior>/<variant>/seed<S>-budget<B>/run.db:
running the command again resumes unfinished runs, only reads finished ones, and reuses each run's
verification (verify.json beside it). Per variant, median [min - max] over seeds of:

Every run searches at the search setting (`[search]`, unless --integrator/--timestep say otherwise)
and its final gait is verified at the verify setting (`[simulation]`), as `gaitopt optimize` does.

- first feasible: the walk (1-based) after which the run holds a gait that satisfies every
  constraint, and the wall time until then (s, from the run database's timestamps);
- to Z_f >= 178 mm: the walk after which it holds a feasible gait that walks at least the
  paper's 177.96 mm (for the robust objective: whose low quantile of Z_f does), and the wall
  time until then; a run that never gets there counts as "> B" walks and "never";
- best feasible Z_f, mm, after all B walks, at the search setting;
- verified: the feasible rate and median Z_f of the run's result under `--verify-samples` perturbed
  walks at the verify setting (gaitopt.verify.verify_design, seed 12345); the result is what
  `gaitopt optimize` would return: the best evaluation (paper objective), or the best of the top 5
  on 15 hold-out draws at the verify setting (robust objective, verify.choose_result);
- ask/tell overhead: the method's own time per simulation, ms: wall time of the run minus the time
  it waited on simulations (submitting and collecting them), over the simulations it ran. It
  includes the run database's bookkeeping, which every method shares.

The ECDF plot (DIR/ecdf-<objective>.png) shows, against simulations, the share of (seed, target) pairs
reached, for targets Z_f = 50, 60, ..., 300 mm (a pair is reached once a feasible gait walks that
far): a higher curve reaches more targets with fewer simulations.

    python benchmarks/sample_efficiency.py [--budget 600] [--seeds 0-4] [--methods sao,de,...]
        [--objective both|paper|robust] [--prior both|on|off] [--no-ablation] [--ablations A,B] [--integrator NAME]
        [--timestep S] [--verify-samples 20] [--prior-from PARAMS.json]
        [--workers N | --scheduler local:N] [--out DIR] [--quick] [--json]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time
from concurrent.futures import Executor, Future
from pathlib import Path

import numpy as np

from gaitopt.cli.common import with_prior_from
from gaitopt.config import DEFAULT_BUDGET, RunConfig, to_dict, without_later_defaults
from gaitopt.errors import InputError
from gaitopt.executors import make_executor
from gaitopt.gait.space import PAPER_SPACE
from gaitopt.optimizers.minimize import METHODS, minimize
from gaitopt.problem import ranking
from gaitopt.problem.problem import GaitProblem
from gaitopt.robot.parameters import FOOT_NAMES
from gaitopt.simulation.settings import INTEGRATORS
from gaitopt.storage import RunDatabase

#: The paper's best forward distance, 177.96 mm, rounded: the Z_f every method is timed to.
TARGET_MM = 178.0
#: Targets of the ECDF plot, mm.
ECDF_TARGETS_MM = tuple(range(50, 301, 10))
QUICK = {"budget": 48, "seeds": [0, 1]}
#: The methods the sao target is measured against (the best of them).
PEERS_OF_SAO = ("de", "cmaes", "optuna-tpe", "optuna-gp", "nevergrad")


def ablations(sao) -> dict:
    """The sao ablation: variant name -> SaoOptions with one part switched off."""
    return {
        "sao-no-trust-region": dataclasses.replace(sao, trust_region=False),
        "sao-no-local": dataclasses.replace(sao, local_points=0),
        "sao-no-confidence-bound": dataclasses.replace(sao, kappa=0.0),
        "sao-single-network": dataclasses.replace(sao, surrogate=dataclasses.replace(sao.surrogate, n_models=1)),
        # 30 epochs for each warm refit: half the fit's cost, the same look-ahead ranking (benchmarks/sao_cost.py)
        "sao-refit-30": dataclasses.replace(sao, surrogate=dataclasses.replace(sao.surrogate, refit_epochs=30)),
        # not a part switched off but one changed: local points by Thompson sampling over the ensemble
        "sao-thompson": dataclasses.replace(sao, local_choice="thompson"),
        # a batch chosen for diversity: a round's local points at least one trust-region side apart
        "sao-spaced": dataclasses.replace(sao, local_spacing=1.0),
        # a better acquisition: local points by expected improvement with the constraints
        "sao-ei": dataclasses.replace(sao, local_choice="ei"),
        # the fit made cheaper: 64-row steps at every fit, and no refit for fewer than a round's new points
        "sao-lean": dataclasses.replace(sao, refit_every=sao.batch_size,
                                        surrogate=dataclasses.replace(sao.surrogate, minibatch_at_first_fit=False)),
    }


@dataclasses.dataclass(frozen=True)
class Variant:
    """One line of the table: a method, its options, and whether the prior designs are offered."""

    name: str
    method: str
    prior: bool
    options: object

    @property
    def label(self) -> str:
        return self.name if self.prior else f"{self.name} (no prior)"


def variants(methods: list[str], priors: list[bool], ablation, only_ablation: list[str] | None = None) -> list[Variant]:
    """Every method under every prior setting, then the sao ablation (with the prior; `only_ablation`:
    just those of its variants)."""
    config = RunConfig()
    out = [Variant(m, m, p, getattr(config, m.replace("-", "_"))) for p in priors for m in methods]
    if ablation and "sao" in methods:
        out += [Variant(name, "sao", True, options) for name, options in ablations(config.sao).items()
                if not only_ablation or name in only_ablation]
    return out


def parse_seeds(text: str) -> list[int]:
    """'0-4' or '0,2,5' -> a list of seeds."""
    seeds: list[int] = []
    for part in text.split(","):
        part = part.strip()
        if "-" in part[1:]:
            lo, hi = part.split("-", 1)
            seeds.extend(range(int(lo), int(hi) + 1))
        elif part:
            seeds.append(int(part))
    if not seeds:
        raise ValueError(f"seeds: '{text}' names no seed")
    return seeds


def objective_name(problem: GaitProblem) -> str:
    """'robust' for a problem scored over several walks, else 'paper'."""
    return "robust" if int(getattr(problem, "walks_per_evaluation", 1)) > 1 else "paper"


def make_problems(objective: str, foot: str, integrator: str | None = None,
                  timestep_s: float | None = None, prior_from: str | None = None) -> tuple[GaitProblem, GaitProblem]:
    """The benchmark's problems, `gaitopt optimize`'s for that objective and foot: the one searched (at
    the search setting, or the integrator and time step given) and the one each final gait is judged by
    (at the verify setting). `prior_from`: a params file the prior designs are drawn around, as
    `gaitopt optimize --prior-from` takes it."""
    config = RunConfig(gait=PAPER_SPACE)  # Eq. 1's space, as every stored run of this benchmark
    changes = {k: v for k, v in (("integrator", integrator), ("timestep_s", timestep_s)) if v is not None}
    config = dataclasses.replace(config, objective=objective, foot=foot,
                                 search=dataclasses.replace(config.search, **changes))
    if prior_from is not None:
        config = with_prior_from(config, prior_from)
    return config.problem("search"), config.problem("verify")


def run_dir(out: Path, problem: GaitProblem, variant: Variant, seed: int, budget: int) -> Path:
    """Where one run's database and verification live."""
    return (Path(out) / problem.foot / objective_name(problem) / ("prior" if variant.prior else "no-prior")
            / variant.name / f"seed{seed}-budget{budget}")


class _TimedFuture(Future):
    """A future whose `result()` adds the time spent waiting to its clock."""

    def __init__(self, inner: Future, clock: "TimedExecutor"):
        super().__init__()
        self._inner, self._clock = inner, clock

    def result(self, timeout=None):
        start = time.perf_counter()
        try:
            return self._inner.result(timeout)
        finally:
            self._clock.waited_s += time.perf_counter() - start


class TimedExecutor(Executor):
    """Wraps an executor and counts the seconds the optimizer spends submitting and waiting on simulations."""

    def __init__(self, inner: Executor):
        self.inner = inner
        self.waited_s = 0.0
        if hasattr(inner, "evaluate_batch"):  # a batch executor (threads): time the whole batch
            self.evaluate_batch = self._evaluate_batch

    def submit(self, fn, /, *args, **kwargs) -> Future:
        start = time.perf_counter()
        try:
            return _TimedFuture(self.inner.submit(fn, *args, **kwargs), self)
        finally:
            self.waited_s += time.perf_counter() - start

    def _evaluate_batch(self, problem, xs):
        start = time.perf_counter()
        try:
            return self.inner.evaluate_batch(problem, xs)
        finally:
            self.waited_s += time.perf_counter() - start

    def shutdown(self, wait=True, *, cancel_futures=False):
        self.inner.shutdown(wait=wait, cancel_futures=cancel_futures)


def run_one(problem: GaitProblem, method: str, seed: int, budget: int, executor, out: Path, log=print) -> list:
    """Rows of one method's run with the prior and default options (what foot_comparison.py reuses)."""
    config = RunConfig()
    variant = Variant(method, method, True, getattr(config, method.replace("-", "_")))
    return run_variant(problem, variant, seed, budget, executor, out, log).get("rows", [])


def run_variant(problem: GaitProblem, variant: Variant, seed: int, budget: int, executor, out: Path, log=print) -> dict:
    """Run (or resume, or only read when finished) one variant from one seed.

    Returns its finished rows in proposal order and its accumulated timing (wall, waited on
    simulations, simulations run), or `skipped` with the reason when the method cannot run here.
    """
    directory = run_dir(out, problem, variant, seed, budget)
    directory.mkdir(parents=True, exist_ok=True)
    key = {"variant": variant.name, "method": variant.method, "prior": variant.prior,
           "options": without_later_defaults(to_dict(variant.options), variant.method.replace("-", "_")),
           "seed": seed, "budget": budget, "problem": problem.key()}
    key = json.loads(json.dumps(key))  # as stored: tuples become lists
    with RunDatabase.in_directory(directory) as store:
        info = store.info()
        if "benchmark_key" in info and info["benchmark_key"] != key:
            raise SystemExit(f"{directory}: holds a run with other settings; use another --out")
        store.set_info(benchmark_key=key)
        k = int(getattr(problem, "walks_per_evaluation", 1))
        done = walks(store.rows())
        timing = info.get("timing", {"wall_s": 0.0, "waited_s": 0.0, "simulations": 0})
        if budget - done >= k:  # another full-cost evaluation still fits
            timed = TimedExecutor(executor)
            start = time.perf_counter()
            try:
                minimize(problem, method=variant.method, budget=budget, seed=seed, executor=timed, store=store,
                         options=variant.options, prior=variant.prior)
            except InputError as exc:
                log(f"  {variant.label} seed {seed}: skipped: {exc}")
                return {"skipped": str(exc)}
            wall = time.perf_counter() - start
            new = walks(store.rows()) - done
            timing = {"wall_s": timing["wall_s"] + wall, "waited_s": timing["waited_s"] + timed.waited_s,
                      "simulations": timing["simulations"] + new}
            store.set_info(timing=timing)
            log(f"  {variant.label} seed {seed}: {new} simulations in {wall:.0f} s "
                f"(own time {1000 * (wall - timed.waited_s) / max(new, 1):.1f} ms per simulation)")
        rows = sorted((r for r in store.rows() if r.status != "running"), key=lambda r: r.seq)
    return {"rows": rows, "timing": timing, "directory": directory}


def final_design(rows):
    """The run's final gait: its best feasible row, else its best row (lowest F); None without rows."""
    finite = [r for r in rows if math.isfinite(r.objective)]
    if not finite:
        return None
    return min(finite, key=lambda r: (not r.feasible, r.objective, r.seq))


def chosen_design(rows, directory: Path, judged: GaitProblem, log=print):
    """The run's result as `gaitopt optimize` chooses it (verify.choose_result): for a robust problem,
    the best of its top `robust.holdout_top` on `robust.holdout_draws` hold-out draws at the verify
    setting (cached in the run database), else its best row. None without rows."""
    if objective_name(judged) != "robust":
        return final_design(rows)
    from types import SimpleNamespace

    from gaitopt.executors.cores import available_cores
    from gaitopt.verify import choose_result

    if not any(r.status == "ok" for r in rows):
        return None
    robust = RunConfig().robust
    with RunDatabase.in_directory(directory) as store:
        cached = store.info().get("holdout")
        start = time.perf_counter()
        chosen = choose_result(judged, rows, robust.holdout_top, robust.holdout_draws, nthread=available_cores(),
                               cached=cached)
        if chosen["holdout"] is not None and chosen["holdout"] != cached:
            store.set_info(holdout=chosen["holdout"])
            log(f"    chose the result on hold-out draws in {time.perf_counter() - start:.0f} s")
    return SimpleNamespace(x=chosen["x"], feasible=chosen["feasible"])


def verified(row, directory: Path, judged: GaitProblem, samples: int, log=print) -> dict:
    """The final gait under `samples` perturbed walks at the verify setting (verify_design, seed 12345):
    its feasible rate and median Z_f (mm), cached in verify.json beside the run."""
    none = {"verified_rate": math.nan, "verified_forward_mm": math.nan}
    if row is None or samples <= 0:
        return none
    path = Path(directory) / "verify.json"
    settings = judged.settings.describe()
    if path.exists():
        stored = json.loads(path.read_text())
        if (stored.get("samples") == samples and stored.get("x") == [float(v) for v in row.x]
                and stored.get("settings") == settings and "forward_median_mm" in stored):
            return {"verified_rate": float(stored["feasible_rate"]),
                    "verified_forward_mm": float(stored["forward_median_mm"])}
    from gaitopt.verify import verify_design

    start = time.perf_counter()
    report = verify_design(judged, row.x, draws=samples, factor_draws=0)
    path.write_text(json.dumps({"x": [float(v) for v in row.x], "samples": samples, "settings": settings,
                                "feasible_rate": report["feasible_rate"],
                                "forward_median_mm": report["forward_mm"]["median"], "verdict": report["verdict"],
                                "nominal_feasible": bool(row.feasible)}))
    log(f"    verified in {time.perf_counter() - start:.0f} s: feasible rate {report['feasible_rate']:.2f}, "
        f"median Z_f {report['forward_mm']['median']:.1f} mm")
    return {"verified_rate": float(report["feasible_rate"]),
            "verified_forward_mm": float(report["forward_mm"]["median"])}


def row_walks(row) -> int:
    """Simulations (walks) a finished row cost, as the evaluator's budget counts them (ranking.n_walks:
    the walks a robust candidate ran before racing stopped it, else one)."""
    return ranking.n_walks(row.metrics)


def walks(rows) -> int:
    """Simulations (walks) the finished rows cost."""
    return sum(row_walks(r) for r in rows if r.status != "running")


def forward_mm(row) -> float:
    """The Z_f a row is scored by, mm: the robust quantile when it has one, else the nominal walk's."""
    return float(row.metrics.get("forward_q_mm", row.metrics["forward_mm"]))


def best_forward_curve(rows) -> np.ndarray:
    """Best feasible Z_f (mm) after each simulation (walk), NaN before the first feasible gait.

    A row counts once all its walks are done: at the last of them.
    """
    curve = np.full(walks(rows), np.nan)
    best, done = math.nan, 0
    for r in rows:
        done += row_walks(r)
        if r.status == "ok" and r.feasible:
            best = forward_mm(r) if math.isnan(best) else max(best, forward_mm(r))
        curve[done - 1] = best
    for i in range(1, len(curve)):  # hold the best between rows
        if math.isnan(curve[i]):
            curve[i] = curve[i - 1]
    return curve


def first_reaching(curve: np.ndarray, target_mm: float) -> float:
    """1-based simulation at which the curve first reaches target_mm (inf: never; -inf target: first feasible)."""
    hits = np.flatnonzero(~np.isnan(curve) & (np.nan_to_num(curve, nan=0.0) >= target_mm))
    return float(hits[0] + 1) if hits.size else math.inf


def wall_to(rows, n_walk: float) -> float:
    """Seconds from the run's first admission until the evaluation that completed walk `n_walk` was
    stored (inf when never); from the rows' timestamps, so a run resumed after a stop counts its pause."""
    if not math.isfinite(n_walk) or not rows:
        return math.inf
    done, start = 0, min(r.started_at for r in rows)
    for r in rows:
        done += row_walks(r)
        if done >= n_walk:
            return float((r.finished_at or r.started_at) - start)
    return math.inf


def run_stats(rows, budget: int, target_mm: float = TARGET_MM, foot: str = "toed") -> dict:
    """first_feasible, to_target (walks, 1-based, inf when never) and the wall time to each (s), best
    feasible Z_f (mm), the share of feasible evaluations, the Z_f curve (one entry per walk)."""
    curve = best_forward_curve(rows)
    feasible = sum(1 for r in rows if r.status == "ok" and r.feasible)
    first, to_target = first_reaching(curve, -math.inf), first_reaching(curve, target_mm)
    return {"simulations": len(curve), "evaluations": len(rows), "first_feasible": first, "to_target": to_target,
            "wall_to_first_feasible_s": wall_to(rows, first),
            "wall_to_target_s": wall_to(rows, to_target),
            "best_forward_mm": float(curve[-1]) if len(curve) else math.nan,
            "feasible_fraction": feasible / max(len(rows), 1), "curve": curve, "budget": budget, "foot": foot}


def ecdf(curves: list[np.ndarray], budget: int, targets=ECDF_TARGETS_MM) -> np.ndarray:
    """Share of (run, target) pairs reached after 1..budget simulations, (budget,)."""
    reached = np.zeros(budget)
    for curve in curves:
        for target in targets:
            n = first_reaching(curve, target)
            if n <= budget:
                reached[int(n) - 1 :] += 1
    return reached / max(len(curves) * len(targets), 1)


def ecdf_ratio(curves: dict, budget: int, variant: str = "sao") -> dict:
    """Over all targets at once: the best peer's share of (seed, target) pairs reached after the whole
    budget, and the walks sao (or the sao `variant`) needed to reach that share; budget / those walks
    is how many times fewer walks it needed for what the best peer reached (None when it never did)."""
    peers = {name: ecdf(runs, budget)[-1] for name, runs in curves.items() if name in PEERS_OF_SAO}
    if variant not in curves or not peers:
        return {"value": None, "lower_bound": False}
    best = max(peers, key=peers.get)
    share = peers[best]
    sao = ecdf(curves[variant], budget)
    reached = np.flatnonzero(sao >= share - 1e-12)
    if share <= 0 or not reached.size:
        return {"value": None, "lower_bound": False, "against": best, "share": share}
    walks = int(reached[0]) + 1
    return {"value": budget / walks, "lower_bound": False, "against": best, "share": share, "sao_walks": walks}


def summarise(values: list[float]) -> dict:
    """Median and range of per-seed figures (inf: not reached; NaN ignored: no feasible gait)."""
    arr = np.array(values, dtype=float)
    finite = arr[~np.isnan(arr)]
    if finite.size == 0:
        return {"median": math.nan, "min": math.nan, "max": math.nan}
    return {"median": float(np.median(finite)), "min": float(finite.min()), "max": float(finite.max())}


def ratio(other_median: float, sao_median: float, budget: int) -> dict:
    """other's median over sao's; when the other never got there (> budget) the value is a lower bound, budget / sao."""
    if not math.isfinite(sao_median):
        return {"value": None, "lower_bound": False}
    if math.isinf(other_median):
        return {"value": budget / sao_median, "lower_bound": True}
    return {"value": other_median / sao_median, "lower_bound": False}


def clean(obj):
    """JSON-ready copy: numpy scalars to Python, inf and NaN to None (not reached / no feasible gait)."""
    if isinstance(obj, dict):
        return {str(k): clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [clean(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return clean(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, Path):
        return str(obj)
    return obj


def _count(v: float, budget: int) -> str:
    return f">{budget}" if math.isinf(v) else ("-" if math.isnan(v) else f"{v:.0f}")


def _mm(v: float) -> str:
    return "none" if math.isnan(v) else f"{v:.1f}"


def _rate(v: float) -> str:
    return "-" if math.isnan(v) else f"{v:.2f}"


def _spread(s: dict, fmt) -> str:
    return f"{fmt(s['median'])} [{fmt(s['min'])} - {fmt(s['max'])}]"


COLOURS = {"sao": "tab:red", "de": "tab:blue", "cmaes": "tab:green", "random": "tab:gray", "optuna-tpe": "tab:orange",
           "optuna-gp": "tab:brown", "nevergrad": "tab:purple", "sao-no-trust-region": "tab:pink",
           "sao-no-local": "tab:olive", "sao-no-confidence-bound": "tab:cyan", "sao-single-network": "black",
           "sao-refit-30": "goldenrod", "sao-thompson": "darkred", "sao-spaced": "indigo",
           "sao-ei": "teal"}


def plot_ecdf(curves: dict, out: Path, budget: int, title: str, n_seeds: int, name: str = "ecdf.png") -> Path:
    """PNG: share of (seed, target) pairs reached against simulations; methods left (no prior dashed), ablation right."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    has_ablation = any(v.name.startswith("sao-") for v in curves)
    fig, axes = plt.subplots(1, 2 if has_ablation else 1, figsize=(13 if has_ablation else 7.5, 5), dpi=120,
                             sharey=True, squeeze=False)
    x = np.arange(1, budget + 1)
    for variant, runs in curves.items():
        ablated = variant.name.startswith("sao-")
        ax = axes[0, 1] if ablated else axes[0, 0]
        ax.step(x, ecdf(runs, budget), where="post", color=COLOURS.get(variant.name), lw=1.5,
                ls="-" if variant.prior else "--", label=variant.label)
    if has_ablation and "sao" in {v.name for v in curves}:  # sao itself beside its ablation
        sao = next(v for v in curves if v.name == "sao" and v.prior)
        axes[0, 1].step(x, ecdf(curves[sao], budget), where="post", color=COLOURS["sao"], lw=1.5, label="sao")
    titles = ["methods (dashed: no prior)", "sao ablation (with the prior)"]
    top = max((ecdf(runs, budget)[-1] for runs in curves.values()), default=1.0)
    for k, ax in enumerate(axes[0]):
        ax.set_xlim(0, budget)
        ax.set_ylim(0, min(1.0, max(0.1, 1.1 * top)))  # the whole range once any method reaches most targets
        ax.set_xlabel("simulations")
        ax.set_title(titles[k], fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(loc="upper left", fontsize=8)
    axes[0, 0].set_ylabel(f"share of (seed, target) pairs reached\ntargets Z_f = {ECDF_TARGETS_MM[0]}..."
                          f"{ECDF_TARGETS_MM[-1]} mm, {n_seeds} seed(s)")
    fig.suptitle(f"{title}, budget {budget} simulations")
    path = Path(out) / name
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def run_objective(problem: GaitProblem, judged: GaitProblem, methods: list[str], priors: list[bool], ablation: bool,
                  seeds: list[int], budget: int, executor, out: Path, args, log=print) -> dict:
    """Every variant and seed on one problem (searched as `problem`, final gaits verified as `judged`):
    per-variant summaries, the sao ratios and the ECDF plot."""
    table: dict = {}
    curves: dict = {}
    for seed in seeds:
        for variant in variants(methods, priors, ablation, args.ablations):
            run = run_variant(problem, variant, seed, budget, executor, out, log)
            if "skipped" in run:
                table.setdefault(variant, {"skipped": run["skipped"]})
                continue
            stats = run_stats(run["rows"], budget, args.target_mm, problem.foot)
            result = chosen_design(run["rows"], run["directory"], judged, log)
            stats.update(verified(result, run["directory"], judged, args.verify_samples, log))
            t = run["timing"]
            stats["own_ms_per_simulation"] = (1000 * (t["wall_s"] - t["waited_s"]) / t["simulations"]
                                              if t["simulations"] else math.nan)
            stats["simulation_ms"] = 1000 * t["waited_s"] / t["simulations"] if t["simulations"] else math.nan
            table.setdefault(variant, {})[seed] = stats
            curves.setdefault(variant, []).append(stats["curve"])
    objective = objective_name(problem)
    png = plot_ecdf(curves, out, budget, f"{problem.foot} foot, {objective} objective", len(seeds),
                    f"ecdf-{objective}.png") if curves else None
    summary: dict = {}
    for variant, runs in table.items():
        if "skipped" in runs:
            summary[variant.label] = {"skipped": runs["skipped"]}
            continue
        per_seed = [runs[s] for s in seeds]
        summary[variant.label] = {
            "method": variant.method, "prior": variant.prior,
            **{what: summarise([r[what] for r in per_seed])
               for what in ("first_feasible", "to_target", "wall_to_first_feasible_s", "wall_to_target_s",
                         "best_forward_mm", "feasible_fraction", "verified_rate", "verified_forward_mm",
                         "own_ms_per_simulation", "simulation_ms")},
            "per_seed": {s: {key: v for key, v in runs[s].items() if key != "curve"} for s in seeds},
        }
    ratios = {}
    for prior in priors:
        ran = {v.name: summary[v.label] for v in table if v.prior == prior and "skipped" not in summary[v.label]}
        others = {name: s for name, s in ran.items() if name in PEERS_OF_SAO}
        if "sao" in ran and others:
            for what in ("first_feasible", "to_target"):
                best_name = min(others, key=lambda n: others[n][what]["median"])
                r = ratio(others[best_name][what]["median"], ran["sao"][what]["median"], budget)
                ratios[f"{'prior' if prior else 'no-prior'}:{what}"] = {**r, "against": best_name}
            by_label = {v.name: curves[v] for v in curves if v.prior == prior}
            ratios[f"{'prior' if prior else 'no-prior'}:ecdf"] = ecdf_ratio(by_label, budget)
            for name in by_label:
                if name.startswith("sao-"):  # the ablation's variants, against the same peers
                    ratios[f"{'prior' if prior else 'no-prior'}:ecdf {name}"] = ecdf_ratio(by_label, budget, name)
    return {"objective": objective, "settings": problem.settings.describe(), "verify_settings": judged.settings.describe(),
            "variants": summary, "ratios": ratios, "plot": png}


def print_table(result: dict, budget: int, seeds: list[int], foot: str, target_mm: float) -> None:
    """One objective's table (markdown), the sao ratios and the simulation time."""
    count = lambda v: _count(v, budget)  # noqa: E731
    print(f"\n{foot} foot, {result['objective']} objective, searched at {result['settings']}, final gaits verified "
          f"at {result['verify_settings']}, budget {budget} walks, seeds {seeds}: median [min - max] over seeds")
    head = f"to Z_f >= {target_mm:.0f} mm"
    seconds = lambda v: "never" if math.isinf(v) else ("-" if math.isnan(v) else f"{v:.0f}")  # noqa: E731
    print(f"| variant | walks to first feasible | walks {head} | wall s to first feasible | wall s {head} | "
          "best feasible Z_f, mm | feasible evaluations | verified feasible rate | verified median Z_f, mm | "
          "own ms/walk |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for label, s in result["variants"].items():
        if "skipped" in s:
            print(f"| {label} | not run: {s['skipped']} | | | | | | | | |")
            continue
        print(f"| {label} | {_spread(s['first_feasible'], count)} | {_spread(s['to_target'], count)} | "
              f"{_spread(s['wall_to_first_feasible_s'], seconds)} | {_spread(s['wall_to_target_s'], seconds)} | "
              f"{_spread(s['best_forward_mm'], _mm)} | {100 * s['feasible_fraction']['median']:.1f} % | "
              f"{_spread(s['verified_rate'], _rate)} | {_spread(s['verified_forward_mm'], _mm)} | "
              f"{s['own_ms_per_simulation']['median']:.1f} |")
    for name, r in result["ratios"].items():
        prior, what = name.split(":")
        if what.startswith("ecdf"):
            who = what[len("ecdf "):] or "sao"
            if r["value"] is None:
                text = f"n/a ({who} did not reach the best peer's share within the budget)"
            else:
                text = (f"{r['value']:.2f}x ({who} reached {r['against']}'s share after {budget} walks, "
                        f"{r['share']:.3f} of (seed, target) pairs, after {r['sao_walks']} walks)")
            print(f"walks, best peer / {who}, every ECDF target at once, {prior}: {text}")
            continue
        if r["value"] is None:
            text = "n/a (sao did not get there within the budget)"
        elif r["lower_bound"]:
            text = f">= {r['value']:.2f}x ({r['against']} did not get there within the budget)"
        else:
            text = f"{r['value']:.2f}x"
        print(f"simulations, best peer ({r['against']}) / sao, {what.replace('_', ' ')}, {prior}: {text}")
    print(f"(peers: {', '.join(PEERS_OF_SAO)}; target: >= 3x to Z_f >= 178 mm, with the prior, paper objective)")
    sims = [s["simulation_ms"]["median"] for s in result["variants"].values() if "skipped" not in s]
    if sims:
        print(f"simulation time: median {np.nanmedian(sims):.0f} ms per simulation as the optimizer waited for it")
    print(f"plot: {result['plot']}")


def main() -> None:
    """Parse the flags, run or resume every run, verify the final gaits, print the tables, draw the plots."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--budget", type=int, default=DEFAULT_BUDGET,
                        help=f"simulations (walks) per run (default {DEFAULT_BUDGET})")
    parser.add_argument("--seeds", default="0-4", help="e.g. 0-4 or 0,3")
    parser.add_argument("--methods", default=",".join(METHODS), help="comma-separated (default: all)")
    parser.add_argument("--objective", choices=("both", "paper", "robust"), default="both",
                        help="the paper's objective, the robust default, or both (default)")
    parser.add_argument("--prior", choices=("both", "on", "off"), default="both",
                        help="run the methods with the prior designs, without, or both (default)")
    parser.add_argument("--no-ablation", action="store_true", help="skip the sao ablation")
    parser.add_argument("--ablations", default=None, type=lambda t: [v.strip() for v in t.split(",") if v.strip()],
                        help="only these variants of the sao ablation (comma-separated; default all)")
    parser.add_argument("--foot", choices=FOOT_NAMES, default="toed")
    parser.add_argument("--integrator", default=None, choices=tuple(INTEGRATORS),
                        help="integrator of the search (default: the search setting's)")
    parser.add_argument("--timestep", type=float, default=None, metavar="S",
                        help="time step of the search, s (default: the search setting's)")
    parser.add_argument("--verify-samples", type=int, default=20, metavar="N",
                        help="perturbed walks verifying each run's final gait (0: skip)")
    parser.add_argument("--workers", default=None, help="N processes, 'serial' or 'threads:N' (default: the cores)")
    parser.add_argument("--scheduler", default=None, help="Dask: local:N or tcp://HOST:PORT")
    parser.add_argument("--prior-from", default=None, metavar="PARAMS.json",
                        help="draw every method's prior designs around this gait (e.g. gaitopt zmp's zmp_fit.json); "
                             "the runs go under DIR/prior-from-<file name>")
    parser.add_argument("--target-mm", type=float, default=TARGET_MM)
    parser.add_argument("--out", default="runs/benchmarks", metavar="DIR", help="run databases and the plots")
    parser.add_argument("--quick", action="store_true", help=f"budget {QUICK['budget']}, seeds {QUICK['seeds']}")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args()
    budget = QUICK["budget"] if args.quick else args.budget
    seeds = QUICK["seeds"] if args.quick else parse_seeds(args.seeds)
    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    unknown = [m for m in methods if m not in METHODS]
    if unknown or budget < 1:
        parser.error(f"methods: {unknown} not in {METHODS}" if unknown else "budget must be >= 1")
    priors = {"both": [True, False], "on": [True], "off": [False]}[args.prior]
    objectives = ["paper", "robust"] if args.objective == "both" else [args.objective]
    log = (lambda *a: print(*a, file=sys.stderr, flush=True)) if args.json else (lambda *a: print(*a, flush=True))
    out = Path(args.out)
    if args.prior_from is not None:
        if args.prior == "off":
            parser.error("--prior-from gives the prior designs' centre: not with --prior off")
        out = out / f"prior-from-{Path(args.prior_from).stem}"
    out.mkdir(parents=True, exist_ok=True)
    executor = make_executor(args.workers, args.scheduler)
    start = time.perf_counter()
    results = []
    try:
        for k, objective in enumerate(objectives):
            problem, judged = make_problems(objective, args.foot, args.integrator, args.timestep, args.prior_from)
            log(f"{objective} objective:")
            results.append(run_objective(problem, judged, methods, priors, not args.no_ablation and k == 0, seeds,
                                         budget, executor, out, args, log))
    finally:
        executor.shutdown(wait=True)
    result = {"budget": budget, "seeds": seeds, "foot": args.foot, "target_mm": args.target_mm,
              "objectives": {r["objective"]: r for r in results}, "wall_s": time.perf_counter() - start,
              "command": " ".join(["python", "benchmarks/sample_efficiency.py", *sys.argv[1:]])}
    if args.json:
        print(json.dumps(clean(result)))
        return
    for r in results:
        print_table(r, budget, seeds, args.foot, args.target_mm)
    print(f"run databases under {out}; {time.perf_counter() - start:.0f} s")


if __name__ == "__main__":
    main()
