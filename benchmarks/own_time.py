"""An optimizer's own time in stored runs, from the rows' timestamps: what the walks waited for between batches.

No walks. For each run database (`gaitopt optimize`'s, or a benchmark's) the script groups the rows
by the batch they were walked in. A batch's span runs from its first walk's start to its last
walk's end; the time between one batch's end and the next one's start is the optimizer's own
(fitting, proposing, storing), when no walk ran. Printed per run: evaluations, walks, batches,
the whole span, the walking and the own time, each in s and in ms per walk. A run resumed after a
stop counts its pause as own time, so read only runs made in one go. (benchmarks/sample_efficiency.py
measures the same from the optimizer's side, as wall time less the time it waited on walks.)

    python benchmarks/own_time.py RUN.db [RUN.db ...] [--json]
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict

from gaitopt.problem import ranking
from gaitopt.storage import RunDatabase


def own_time(path) -> dict:
    """Walking and own seconds of one stored run (finished rows only)."""
    with RunDatabase(path, readonly=True) as db:
        rows = [r for r in db.rows() if r.status == "ok"]
    batches = defaultdict(list)
    for r in rows:
        batches[r.batch].append(r)
    spans = sorted((min(r.started_at for r in b), max(r.finished_at for r in b)) for b in batches.values())
    walks = sum(ranking.n_walks(r.metrics) for r in rows)
    walking_s = sum(end - start for start, end in spans)
    own_s = sum(max(0.0, spans[i + 1][0] - spans[i][1]) for i in range(len(spans) - 1))
    return {"run": str(path), "evaluations": len(rows), "walks": walks, "batches": len(spans),
            "span_s": spans[-1][1] - spans[0][0] if spans else 0.0, "walking_s": walking_s, "own_s": own_s,
            "walking_ms_per_walk": 1000 * walking_s / max(walks, 1), "own_ms_per_walk": 1000 * own_s / max(walks, 1)}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("databases", nargs="+", help="run databases")
    p.add_argument("--json", action="store_true")
    args = p.parse_args()
    runs = [own_time(path) for path in args.databases]
    if args.json:
        print(json.dumps(runs))
        return
    print("| run | evaluations | walks | batches | span, s | walking, s | own, s | walking ms/walk | own ms/walk |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for r in runs:
        print(f"| {r['run']} | {r['evaluations']} | {r['walks']} | {r['batches']} | {r['span_s']:.0f} | "
              f"{r['walking_s']:.0f} | {r['own_s']:.0f} | {r['walking_ms_per_walk']:.0f} | "
              f"{r['own_ms_per_walk']:.0f} |")


if __name__ == "__main__":
    main()
