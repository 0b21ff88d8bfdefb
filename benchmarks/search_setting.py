"""Which physics setting may the search walk its candidates at? The cheapest that ranks them as the verify setting does.

The verify setting (RK4 1 ms, elliptic cone, impratio 10: the converged default of docs/fidelity.md)
judges every reported gait. The search setting only has to rank candidates the same way: this
script takes the candidates of a run (`--run DIR`: a run database; without it, a short robust
search at implicitfast 2 ms is made first into OUT/candidates), keeps the `--top` best and
`--others` more drawn at random, scores each with the default robust problem's score (walking
required, the nominal walk plus `--draws` perturbations, the same draws for every candidate and
setting) at every candidate setting and at the verify setting, and prints per setting:

- ms per walk (one core, this host), and the ratio to the verify setting's;
- Spearman's rank correlation of the robust F with the verify setting's, over all candidates;
- how many of the setting's top 5 are in the verify setting's top 10;
- whether it passes (Spearman >= 0.9 and all of the top 5 in the top 10; issue 19).

Every setting's scores are cached in OUT/scores-<name>.json, so a stopped run resumes.

    python benchmarks/search_setting.py [--run DIR] [--out runs/search-setting] [--top 40] [--others 20]
        [--draws 4] [--workers 2] [--json]
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from scipy.stats import spearmanr

import gaitopt
from gaitopt.config import RunConfig
from gaitopt.gait.space import PAPER_SPACE
from gaitopt.executors import make_executor
from gaitopt.problem import ranking
from gaitopt.problem.defaults import DEFAULT_GAIT
from gaitopt.problem.problem import robust_score
from gaitopt.simulation import SimSettings
from gaitopt.simulation.perturbations import draw_perturbations
from gaitopt.storage import RunDatabase

VERIFY = SimSettings()
#: The candidates, spelled out in full (labels cannot drift with the defaults).
CANDIDATES = {
    "implicitfast 2 ms": replace(VERIFY, integrator="implicitfast", timestep_s=0.002),
    "implicitfast 2 ms, tol 1e-6": replace(VERIFY, integrator="implicitfast", timestep_s=0.002, tolerance=1e-6),
    "implicitfast 4 ms": replace(VERIFY, integrator="implicitfast", timestep_s=0.004),
    "implicitfast 1 ms": replace(VERIFY, integrator="implicitfast", timestep_s=0.001),
    "rk4 2 ms": replace(VERIFY, integrator="rk4", timestep_s=0.002),
    "rk4 2 ms, tol 1e-6": replace(VERIFY, integrator="rk4", timestep_s=0.002, tolerance=1e-6),
    "rk4 2.5 ms": replace(VERIFY, integrator="rk4", timestep_s=0.0025),
    "implicit 2 ms": replace(VERIFY, integrator="implicit", timestep_s=0.002),
}
VERIFY_NAME = "verify: rk4 1 ms"


def candidates(run: Path | None, out: Path, budget: int, workers) -> list[np.ndarray]:
    """The designs of a run (made here when no --run is given), best first by ranking.rank_key."""
    if run is None:
        run = out / "candidates"
        config = RunConfig(gait=PAPER_SPACE, search=CANDIDATES["implicitfast 2 ms"])
        problem = replace(config.problem("search"), stages=(1, 4))
        run.mkdir(parents=True, exist_ok=True)
        store = RunDatabase.in_directory(run)
        executor = make_executor(workers)
        try:
            gaitopt.minimize(problem, method="sao", budget=budget, seed=0, executor=executor, store=store)
        finally:
            executor.shutdown()
            store.close()
    with RunDatabase.in_directory(run, readonly=True) as db:
        rows = [r for r in db.rows() if r.status == "ok"]
    return [r.x for r in ranking.ranked(rows)]


def pick(designs: list[np.ndarray], top: int, others: int, seed: int = 0) -> list[np.ndarray]:
    """The `top` best designs and `others` more drawn at random from the rest."""
    rest = designs[top:]
    idx = np.random.default_rng(seed).choice(len(rest), size=min(others, len(rest)), replace=False) if rest else []
    return designs[:top] + [rest[i] for i in sorted(idx)]


def scores(settings: SimSettings, designs, n_draws: int, workers: int) -> dict:
    """Robust F of each design under `settings`: the nominal walk and n_draws common draws."""
    problem = replace(RunConfig(gait=PAPER_SPACE).problem(), settings=settings)
    sim = problem.simulator()
    draws = [None] + draw_perturbations(n_draws, sim.model.nbody, sim.model.nu, 777)
    sim.walk(DEFAULT_GAIT)  # warm up before timing
    start = time.perf_counter()
    walked = problem.score_walks(sim.walk_batch([x for x in designs for _ in draws], nthread=workers,
                                                perturbations=draws * len(designs)))
    wall = time.perf_counter() - start
    one = time.perf_counter()
    sim.walk(DEFAULT_GAIT)
    per_walk_s = time.perf_counter() - one
    out = []
    for i in range(len(designs)):
        w = walked[i * len(draws) : (i + 1) * len(draws)]
        out.append(robust_score([r["penalty"] for r in w], [r["forward_mm"] for r in w], len(draws),
                                problem.quantile, problem.chance)["objective"])
    return {"objective": out, "walk_ms": per_walk_s * 1e3, "batch_wall_s": wall, "settings": settings.describe()}


def compare(reference: list[float], other: list[float]) -> dict:
    """Spearman's rho over all candidates and how many of `other`'s top 5 are in `reference`'s top 10."""
    ref, oth = np.asarray(reference), np.asarray(other)
    rho = float(spearmanr(ref, oth).statistic)
    top10 = set(np.argsort(ref, kind="stable")[:10].tolist())
    in_top = sum(int(i in top10) for i in np.argsort(oth, kind="stable")[:5])
    return {"spearman": rho, "top5_in_top10": in_top, "passes": rho >= 0.9 and in_top == 5}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--run", type=Path, default=None, help="a run directory whose candidates are ranked")
    p.add_argument("--out", type=Path, default=Path("runs/search-setting"))
    p.add_argument("--budget", type=int, default=400, help="walks of the candidates' run when no --run is given")
    p.add_argument("--top", type=int, default=40)
    p.add_argument("--others", type=int, default=20)
    p.add_argument("--draws", type=int, default=4, help="perturbed walks per candidate (plus the nominal)")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--settings", nargs="*", default=list(CANDIDATES), help="candidate names (default: all)")
    p.add_argument("--json", action="store_true")
    args = p.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    designs = pick(candidates(args.run, args.out, args.budget, args.workers), args.top, args.others)
    results = {}
    for name in [VERIFY_NAME] + list(args.settings):
        cache = args.out / f"scores-{name.replace(' ', '_').replace(',', '').replace(':', '')}.json"
        if cache.exists() and json.loads(cache.read_text()).get("n") == len(designs):
            results[name] = json.loads(cache.read_text())
            continue
        settings = VERIFY if name == VERIFY_NAME else CANDIDATES[name]
        r = scores(settings, designs, args.draws, args.workers)
        r["n"] = len(designs)
        cache.write_text(json.dumps(r))
        results[name] = r
        print(f"scored {len(designs)} candidates x {args.draws + 1} walks at {name}: {r['batch_wall_s']:.0f} s",
              flush=True)
    ref = results[VERIFY_NAME]
    table = []
    for name, r in results.items():
        c = compare(ref["objective"], r["objective"])
        table.append({"setting": name, "walk_ms": r["walk_ms"], "cost_ratio": r["walk_ms"] / ref["walk_ms"], **c})
    if args.json:
        print(json.dumps({"candidates": len(designs), "draws": args.draws, "table": table}))
        return
    print(f"\n{len(designs)} candidates ({args.top} best of the run, {len(designs) - args.top} others), "
          f"robust F over the nominal walk and {args.draws} draws; reference: {VERIFY.describe()}")
    print(f"{'setting':30} {'ms/walk':>8} {'x verify':>8} {'Spearman':>9} {'top5 in top10':>14} {'passes':>7}")
    for t in table:
        print(f"{t['setting']:30} {t['walk_ms']:8.0f} {t['cost_ratio']:8.2f} {t['spearman']:9.3f} "
              f"{t['top5_in_top10']:14d} {str(t['passes']):>7}")


if __name__ == "__main__":
    main()
