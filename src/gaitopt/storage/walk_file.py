"""One walk kept on disk: a Trajectory's records in an .npz, with the identity of the walk they belong to.

The file holds the raw records of `simulation.Trajectory` (time s, qpos, ctrl rad and sensordata,
a row per physics step, float64 as simulated, compressed), its scalars (samples, failure, total
mass kg, rollout wall time s), the design vector x (problem units) and `identity`, a JSON object
that names what was walked (design hash, problem and setting, code and MuJoCo versions: chosen by
the writer, verify.walk_identity). Everything a trajectory's named views compute comes from these
records, so a walk read back gives the same metrics, figures, video and replay to the last bit.

`read_walk` returns the walk only when the file's identity and x equal the ones asked for; a file
of another design, problem, setting or version is stale and is never used. Written to a temporary
file, then renamed.
"""

from __future__ import annotations

import json
import os
import tempfile
import zipfile
from pathlib import Path

import numpy as np

#: The record arrays of a Trajectory, each (rows, ...), kept exactly.
RECORDS = ("time_s", "qpos", "ctrl", "sensordata")
#: Format of the file; a file of another format is stale.
FORMAT = 1


def _canonical(identity: dict) -> str:
    return json.dumps(identity, sort_keys=True, separators=(",", ":"))


def write_walk(path: str | Path, trajectory, identity: dict) -> Path:
    """Write a Trajectory's records, x and `identity` (JSON-ready) to `path` (.npz); returns the path."""
    path = Path(path)
    arrays = {name: np.asarray(getattr(trajectory, name), dtype=np.float64) for name in RECORDS}
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}-", suffix=".npz", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            np.savez_compressed(f, **arrays, x=np.asarray(trajectory.x, dtype=np.float64),
                                samples=np.int64(trajectory.samples), failure=np.str_(trajectory.failure),
                                total_mass_kg=np.float64(trajectory.total_mass_kg),
                                wall_s=np.float64(trajectory.wall_s), format=np.int64(FORMAT),
                                identity=np.str_(_canonical(identity)))
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def read_walk(path: str | Path, identity: dict, x, simulator):
    """(Trajectory, "") of the walk kept in `path` when it is the walk of `identity` and design x, rebuilt by
    `simulator` (simulation.WalkSimulator of that problem and setting); else (None, why): "missing",
    "unreadable", or "stale (...)" naming what differs."""
    path = Path(path)
    if not path.is_file():
        return None, "missing"
    try:
        with np.load(path, allow_pickle=False) as z:
            stored = {k: z[k] for k in z.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError):
        return None, "unreadable"
    try:
        if int(stored["format"]) != FORMAT:
            return None, f"stale (file format {int(stored['format'])}, not {FORMAT})"
        kept = json.loads(str(stored["identity"]))
        x = np.asarray(x, dtype=np.float64)
        if stored["x"].shape != x.shape or not np.array_equal(stored["x"], x):
            return None, "stale (another design)"
        wanted = json.loads(_canonical(identity))  # as read back: tuples become lists
        if kept != wanted:
            differ = sorted(k for k in set(kept) | set(wanted) if kept.get(k) != wanted.get(k))
            return None, f"stale (another {', '.join(differ)})"
        records = {name: stored[name] for name in RECORDS}
        trajectory = simulator.trajectory(**records, samples=int(stored["samples"]), failure=str(stored["failure"]),
                                          x=stored["x"], total_mass_kg=float(stored["total_mass_kg"]),
                                          wall_s=float(stored["wall_s"]))
    except (KeyError, ValueError, TypeError):
        return None, "unreadable"
    rows = len(trajectory.time_s)
    if any(len(records[name]) != rows for name in RECORDS) or trajectory.sample_rows[-1] >= rows:
        return None, "unreadable"
    return trajectory, ""
