"""Reading finished (or interrupted) runs from a run directory's database, for the report.

A run directory holds `run.db` (and `best.json`); a directory may also hold several runs as
subdirectories, one `run.db` each (one line per run in Fig. 5). Nothing here optimizes: the
database is opened read-only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..problem import ranking
from ..storage.rundb import DB_NAME, RunDatabase


@dataclass
class RunData:
    """One run as stored: its directory, facts, and every finished evaluation in proposal order."""

    directory: Path
    info: dict
    #: Finished rows (status ok or failed), seq order.
    rows: list
    label: str = ""

    @property
    def config(self) -> dict:
        """The run's config (method, foot, budget, seed, simulation settings ...)."""
        return self.info.get("config", {})

    @property
    def method(self) -> str:
        """Optimization method name ('sao', 'de', 'cmaes', 'random'; '?' if unknown)."""
        return str(self.config.get("method") or self.info.get("method") or "?")

    @property
    def foot(self) -> str:
        """Foot variant of the run ('toed' or 'flat')."""
        return str(self.config.get("foot", "toed"))

    def best(self):
        """The run's result: the row its hold-out choice picked, else the best row by
        ranking.rank_key; None for an empty run."""
        ok = [r for r in self.rows if r.status == "ok"]
        chosen = ((self.info.get("holdout") or {}).get("chosen") or {}).get("seq")
        picked = [r for r in ok if r.seq == chosen]
        return picked[0] if picked else ranking.best(ok)

    def history(self) -> dict[str, np.ndarray]:
        """Per evaluation, with the walks spent so far (a robust candidate costs its walks):
        best feasible objective F (ranking.best_so_far) and forward distance Z_f of that design, mm;
        and, feasible or not, the least F so far (`any_objective`: a robust run's best score, the penalty
        of its chance constraint included) and the largest share of a candidate's walks that were
        feasible so far (`feasible_share`; NaN for a run that does not record it)."""
        objective = ranking.best_so_far(self.rows)
        forward, best_z = [], math.nan
        for k, r in enumerate(self.rows):
            if k == 0 or objective[k] < objective[k - 1]:
                best_z = float(r.metrics.get("forward_mm", math.nan)) if math.isfinite(objective[k]) else math.nan
            forward.append(best_z)
        n = np.cumsum([ranking.n_walks(r.metrics) for r in self.rows]) if self.rows else np.zeros(0, dtype=int)
        f = np.array([r.objective if r.status == "ok" and math.isfinite(r.objective) else math.inf
                      for r in self.rows], dtype=float)
        share = np.array([r.metrics.get("walks_feasible_share", math.nan) if r.status == "ok" else math.nan
                          for r in self.rows], dtype=float)
        return {"n_walks": n, "objective": objective, "forward_mm": np.array(forward),
                "any_objective": np.minimum.accumulate(f) if len(f) else f,
                "feasible_share": np.fmax.accumulate(share) if len(share) else share}


@dataclass
class RunSet:
    """All runs found under one directory, and the overall best design among them."""

    root: Path
    runs: list = field(default_factory=list)

    def best(self):
        """(run, row) of the overall best: feasible first, then smallest objective; (None, None) if empty."""
        candidates = [(run, run.best()) for run in self.runs]
        candidates = [(run, row) for run, row in candidates if row is not None]
        if not candidates:
            return None, None
        return min(candidates, key=lambda c: ranking.rank_key(c[1].feasible, c[1].objective, 0))


def find_runs(directory: str | Path) -> RunSet:
    """The runs in `directory`: its own run.db and those of its subdirectories (one level, then two)."""
    root = Path(directory)
    if not root.is_dir():
        raise InputError(f"run_dir: '{root}' is not a directory")
    paths = []
    if (root / DB_NAME).is_file():
        paths.append(root)
    for depth in ("*", "*/*"):
        paths += sorted(p.parent for p in root.glob(f"{depth}/{DB_NAME}") if p.is_file())
    if not paths:
        raise InputError(f"run_dir: '{root}' holds no {DB_NAME} (nor do its subdirectories); "
                         "make one with gaitopt optimize --out DIR")
    runs = []
    for path in dict.fromkeys(paths):
        db = RunDatabase.in_directory(path, readonly=True)
        try:
            rows = [r for r in db.rows() if r.status in ("ok", "failed")]
            runs.append(RunData(directory=path, info=db.info(), rows=rows))
        finally:
            db.close()
    _label(runs, root)
    return RunSet(root=root, runs=runs)


def _label(runs: list, root: Path) -> None:
    """Legend labels: the method, with the seed or folder where two runs share a method."""
    methods = [r.method for r in runs]
    for run in runs:
        run.label = run.method
        if methods.count(run.method) > 1:
            seed = run.config.get("seed")
            rel = run.directory.relative_to(root).as_posix() if run.directory != root else "."
            run.label = f"{run.method} (seed {seed}, {rel})"
