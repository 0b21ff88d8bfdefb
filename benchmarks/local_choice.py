"""How sao's ways of picking the local points differ, on stored runs: a replay, no walks.

For each finished sao run (a run database of benchmarks/sample_efficiency.py, paper objective) the
ensemble is fitted as sao fits it on the run's first N evaluations; then one round is proposed from
that ensemble and data with each `[sao] local_choice`, and at its local points the script reports:

- the share of member predictions that violate a constraint (a member predicts a violation where
  its F exceeds -Z_f: F = -Z_f + gamma * P, Eq. 16);
- the members' mean predicted Z_f (mm);
- the proposal's CPU time (s, time.process_time, so another job does not inflate it).

It also counts, from the run's own tags, how many of the local points the run walked were feasible.

    python benchmarks/local_choice.py RUN.db [RUN.db ...] [--at 300] [--json]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time

import numpy as np

from gaitopt.config import RunConfig
from gaitopt.gait.space import PAPER_SPACE
from gaitopt.optimizers.initial import to_unit
from gaitopt.optimizers.sao import LOCAL_CHOICES, SaoOptions, _responses, propose_batch
from gaitopt.optimizers.surrogate import MLPEnsemble
from gaitopt.storage import RunDatabase


def replay(rows, problem, at: int, seed: int = 0) -> dict:
    """One round proposed each way from the ensemble fitted on the first `at` evaluations."""
    head = rows[:at]
    options = SaoOptions()
    ensemble = MLPEnsemble(options.surrogate, seed=seed).fit(to_unit(problem, np.array([r.x for r in head])),
                                                             _responses(problem, head))
    out = {}
    for choice in LOCAL_CHOICES:
        start = time.process_time()
        points, tags = propose_batch(problem, head, ensemble, dataclasses.replace(options, local_choice=choice),
                                     np.random.default_rng(seed), options.batch_size, options.trust_initial)
        spent = time.process_time() - start
        local = np.array([p for p, t in zip(points, tags) if t == "local"])
        predicted = ensemble.predict(local)  # (members, points, responses); responses[0] is Z_f
        F = np.stack([problem.objective_from_responses(member) for member in predicted])
        out[choice] = {"violating_share": float(np.mean(F + predicted[..., 0] > 1e-6)),
                       "predicted_forward_mm": float(predicted[..., 0].mean()), "propose_s": spent}
    walked = [r for r in rows if r.tag.split(":", 1)[-1] == "local"]
    out["walked_local"] = {"n": len(walked), "feasible": sum(1 for r in walked if r.status == "ok" and r.feasible)}
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("databases", nargs="+", help="run databases of finished sao runs (paper objective)")
    parser.add_argument("--at", type=int, default=300, help="evaluations the ensemble is fitted on (default 300)")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    problem = dataclasses.replace(RunConfig(gait=PAPER_SPACE), objective="paper").problem("search")
    results = {}
    for path in args.databases:
        with RunDatabase(path, readonly=True) as store:
            rows = sorted((r for r in store.rows() if r.status != "running"), key=lambda r: r.seq)
        if len(rows) < args.at:
            parser.error(f"--at: {path} holds {len(rows)} evaluations, fewer than {args.at}")
        results[path] = replay(rows, problem, args.at)
    if args.json:
        print(json.dumps(results))
        return
    print(f"one round proposed from the ensemble fitted on the first {args.at} evaluations; at its local points: "
          "share of member predictions that violate a constraint, mean predicted Z_f, proposal CPU s")
    print("| run | " + " | ".join(LOCAL_CHOICES) + " | local points walked, feasible |")
    print("| --- |" + " --- |" * (len(LOCAL_CHOICES) + 1))
    for path, r in results.items():
        cells = [f"{r[c]['violating_share']:.2f}, {r[c]['predicted_forward_mm']:.0f} mm, {r[c]['propose_s']:.2f} s"
                 for c in LOCAL_CHOICES]
        walked = r["walked_local"]
        print(f"| {path} | " + " | ".join(cells) + f" | {walked['feasible']} / {walked['n']} |")


if __name__ == "__main__":
    main()
