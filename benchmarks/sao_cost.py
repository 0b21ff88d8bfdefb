"""sao's own cost per walk, and what cheaper surrogate training would give up: a replay of stored runs.

No walks: the script reads finished sao runs (run databases of benchmarks/sample_efficiency.py or
`gaitopt optimize`) and replays the surrogate's work on them in the order the run asked. For each
training setting it fits the ensemble as sao does (a first fit on the initial design, then a warm
refit after every batch) and measures:

- fit and propose CPU seconds per evaluation (one walk on the paper's objective, 1-16 on the
  robust one; time.process_time, so another job on the machine does not inflate it), at the round sizes the run had; propose is `sao.propose_batch` at the last round;
- the surrogate's rank correlation (Spearman) between its predicted F and the F the run then
  measured, on the next 48 evaluations after each checkpoint (the designs sao must rank), and
  whether the best of those 48 is among the surrogate's top 8 of them (a batch).

A setting is worth having if it cuts the fit's cost and keeps the correlation. Compare the cost with
a search walk (benchmarks/sim_speed.py at the search setting, or the own time sample_efficiency
prints): the target of issue 20 is sao's own time <= 20 % of a walk.

    python benchmarks/sao_cost.py RUN.db [RUN.db ...] [--settings default,refit30,refit20,members3,members1] [--json]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import time

import numpy as np
from scipy.stats import spearmanr

from gaitopt.config import RunConfig
from gaitopt.gait.space import PAPER_SPACE
from gaitopt.optimizers.initial import initial_size, to_unit
from gaitopt.optimizers.sao import SaoOptions, _responses, _SurrogateObjective, propose_batch
from gaitopt.optimizers.surrogate import MLPEnsemble, SurrogateOptions
from gaitopt.storage import RunDatabase

#: Checkpoints of the replay (evaluations so far) and the look-ahead window, evaluations.
CHECKPOINTS = (150, 300, 450)
AHEAD = 48
DEFAULT = SurrogateOptions()
#: The training settings compared: name -> SurrogateOptions.
SETTINGS = {
    "default": DEFAULT,
    "refit30": dataclasses.replace(DEFAULT, refit_epochs=30),
    "refit20": dataclasses.replace(DEFAULT, refit_epochs=20),
    "members3": dataclasses.replace(DEFAULT, n_models=3),
    "members1": dataclasses.replace(DEFAULT, n_models=1),
}


def replay(rows, problem, options: SurrogateOptions, seed: int = 0) -> dict:
    """Fit the ensemble along the run as sao did; CPU seconds and look-ahead rank quality."""
    sao = SaoOptions(surrogate=options)
    n0 = initial_size(len(rows), sao.initial_fraction, sao.min_initial)
    X = to_unit(problem, np.array([r.x for r in rows]))
    Y = _responses(problem, rows)
    F = np.array([r.objective for r in rows], dtype=float)
    ensemble = MLPEnsemble(options, seed=seed)
    fit_s, quality = 0.0, []
    n, checkpoints = n0, list(CHECKPOINTS)
    first = True
    while n <= len(rows):
        start = time.process_time()
        ensemble.fit(X[:n], Y[:n])
        spent = time.process_time() - start
        if not first:
            fit_s += spent
        first = False
        if checkpoints and n >= checkpoints[0] and n + AHEAD <= len(rows):
            checkpoints.pop(0)
            ahead = slice(n, n + AHEAD)
            predicted = _SurrogateObjective(problem, ensemble).mean_and_spread(X[ahead])[0]
            finite = np.isfinite(F[ahead])
            rho = float(spearmanr(predicted[finite], F[ahead][finite])[0]) if finite.sum() > 3 else math.nan
            best = int(np.nanargmin(np.where(finite, F[ahead], np.inf)))
            top = set(np.argsort(predicted)[: sao.batch_size].tolist())
            quality.append({"n": n, "spearman": rho, "best_in_top_batch": best in top})
        n += sao.batch_size
    refits = max(1, (len(rows) - n0) // sao.batch_size)
    start = time.process_time()
    propose_batch(problem, rows, ensemble, sao, np.random.default_rng(seed), sao.batch_size, sao.trust_initial)
    propose_s = time.process_time() - start
    walks_after_initial = len(rows) - n0
    return {"fit_ms_per_walk": 1000 * fit_s / max(walks_after_initial, 1),
            "last_fit_ms": 1000 * spent, "propose_ms_per_walk": 1000 * propose_s / sao.batch_size,
            "refits": refits, "quality": quality}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("databases", nargs="+", help="run databases of finished sao runs (paper objective)")
    parser.add_argument("--settings", default=",".join(SETTINGS), help=f"comma-separated of {', '.join(SETTINGS)}")
    parser.add_argument("--objective", choices=("paper", "robust"), default="paper",
                        help="the objective the runs optimized (default paper)")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    names = [s.strip() for s in args.settings.split(",") if s.strip()]
    unknown = [s for s in names if s not in SETTINGS]
    if unknown:
        parser.error(f"settings: {unknown} not in {list(SETTINGS)}")
    problem = dataclasses.replace(RunConfig(gait=PAPER_SPACE), objective=args.objective).problem("search")
    results = {}
    for path in args.databases:
        with RunDatabase(path, readonly=True) as store:
            rows = [r for r in store.rows() if r.status != "running"]
        for name in names:
            results.setdefault(name, []).append(replay(rows, problem, SETTINGS[name]))
    if args.json:
        print(json.dumps(results))
        return
    print(f"replay of {len(args.databases)} run(s); CPU ms per evaluation; Spearman on the next {AHEAD} evaluations "
          f"at {', '.join(map(str, CHECKPOINTS))} evaluations; best of them in the surrogate's top 8")
    print("| setting | fit ms | propose ms | sao ms | last refit ms | median Spearman | best in top 8 |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for name, runs in results.items():
        fit = float(np.median([r["fit_ms_per_walk"] for r in runs]))
        propose = float(np.median([r["propose_ms_per_walk"] for r in runs]))
        last = float(np.median([r["last_fit_ms"] for r in runs]))
        rhos = [q["spearman"] for r in runs for q in r["quality"]]
        hits = [q["best_in_top_batch"] for r in runs for q in r["quality"]]
        print(f"| {name} | {fit:.0f} | {propose:.0f} | {fit + propose:.0f} | {last:.0f} | "
              f"{np.nanmedian(rhos):.2f} [{np.nanmin(rhos):.2f} - {np.nanmax(rhos):.2f}] | {sum(hits)}/{len(hits)} |")


if __name__ == "__main__":
    main()
