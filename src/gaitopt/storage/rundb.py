"""The run database: one SQLite file (WAL mode) per run directory, a row per evaluation.

Words (one meaning each, everywhere): a *walk* is one simulation of 4.8 s; an *evaluation* is
one candidate design scored from one or more walks (`n_walks` in its metrics); a *sample* is one
of a walk's 240 records (the paper's N).

Tables:
- `run`: key/value facts of the run (config JSON, code version, seed, method, created).
- `evaluations`: one row per distinct design vector: `seq` (order proposed), `x_hash`
  (SHA-256 of the float64 bytes), `x` (JSON, deg), `status` (running / ok / failed),
  `objective` (F), `penalty`, `feasible`, the paper metrics of its nominal walk as columns, every
  metric as JSON, `wall_s`, `error`, `tag` (which part of the method proposed it), `batch` (the
  batch it was admitted in: its perturbation draws), timestamps.
- `method_state`: what a method saved of itself to resume from (`save_state`: one value per name,
  replaced each time; sao's state after each round, so a resume need not replay every round's fit).

A row is written `running` before its walks are sent out and updated when they return, each in
its own transaction, so a crash loses at most the evaluations in flight, which resume re-runs
under the same batch. A database of an older version (table `simulations`, no `batch`) is
brought up to date when opened for writing, and read as it is when opened read-only.
"""

from __future__ import annotations

import hashlib
import json
import math
import sqlite3
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..jsonable import dumps

DB_NAME = "run.db"

_SCHEMA = """
CREATE TABLE IF NOT EXISTS run (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS evaluations (
    seq INTEGER PRIMARY KEY,
    x_hash TEXT NOT NULL UNIQUE,
    x TEXT NOT NULL,
    status TEXT NOT NULL CHECK (status IN ('running', 'ok', 'failed')),
    tag TEXT NOT NULL DEFAULT '',
    objective REAL,
    penalty REAL,
    feasible INTEGER,
    forward_mm REAL,
    lateral_mm REAL,
    yaw_deg REAL,
    com_height_mm REAL,
    samples INTEGER,
    slip_mm REAL,
    metrics TEXT,
    wall_s REAL,
    error TEXT,
    started_at REAL NOT NULL,
    finished_at REAL,
    batch INTEGER
);
CREATE TABLE IF NOT EXISTS method_state (name TEXT PRIMARY KEY, value BLOB NOT NULL, saved_at REAL NOT NULL);
"""
TABLE = "evaluations"
_LEGACY_TABLE = "simulations"
_COLUMNS = ("forward_mm", "lateral_mm", "yaw_deg", "com_height_mm", "samples", "slip_mm")


def design_hash(x) -> str:
    """Stable identity of a design vector: SHA-256 of its float64 bytes (-0.0 counted as 0.0)."""
    return hashlib.sha256((np.ascontiguousarray(x, dtype=np.float64) + 0.0).tobytes()).hexdigest()


def _finite_or_none(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _json(obj) -> str:
    return dumps(obj)


@dataclass
class Row:
    """An evaluation as stored: design (deg), status, objective F and all metrics."""

    seq: int
    x: np.ndarray
    status: str
    tag: str
    objective: float
    feasible: bool
    metrics: dict
    wall_s: float
    error: str
    #: The batch it was admitted in (its perturbation draws); its seq for databases of older versions.
    batch: int = 0
    #: When it was admitted and when its outcome was stored, s since the epoch (None while running).
    started_at: float = 0.0
    finished_at: float | None = None


class RunDatabase:
    """SQLite store of a run: config, and every evaluation with its outcome."""

    def __init__(self, path: str | Path, readonly: bool = False):
        self.path = Path(path)
        if readonly and not self.path.exists():
            raise InputError(f"run database: '{self.path}' does not exist")
        try:
            uri = f"file:{self.path}?mode=ro" if readonly else str(self.path)
            self.conn = sqlite3.connect(uri, uri=readonly, timeout=30.0, isolation_level=None)
            self.table = TABLE
            if not readonly:
                self.conn.execute("PRAGMA journal_mode=WAL")
                self.conn.execute("PRAGMA synchronous=NORMAL")
                self._upgrade()
                self.conn.executescript(_SCHEMA)
            elif TABLE not in self._tables() and _LEGACY_TABLE in self._tables():
                self.table = _LEGACY_TABLE
            self._check()
        except sqlite3.DatabaseError as exc:
            raise InputError(f"run database: '{self.path}' is not a readable gaitopt database ({exc})") from None

    def _tables(self) -> set:
        return {r[0] for r in self.conn.execute("SELECT name FROM sqlite_master WHERE type='table'")}

    def _upgrade(self) -> None:
        """Bring a database of an older version up to date (rename its table, add the batch column)."""
        tables = self._tables()
        with self.conn:
            if _LEGACY_TABLE in tables and TABLE not in tables:
                self.conn.execute(f"ALTER TABLE {_LEGACY_TABLE} RENAME TO {TABLE}")
            if TABLE in self._tables():
                columns = {r[1] for r in self.conn.execute(f"PRAGMA table_info({TABLE})")}
                if "batch" not in columns:
                    self.conn.execute(f"ALTER TABLE {TABLE} ADD COLUMN batch INTEGER")

    def _check(self) -> None:
        row = self.conn.execute("PRAGMA quick_check").fetchone()
        if row is None or row[0] != "ok":
            raise InputError(f"run database: '{self.path}' is corrupted ({row[0] if row else 'no answer'})")
        if not {"run", self.table} <= self._tables():
            raise InputError(f"run database: '{self.path}' has no gaitopt tables")

    @classmethod
    def in_directory(cls, directory: str | Path, readonly: bool = False) -> "RunDatabase":
        """The database of a run directory (created unless readonly)."""
        return cls(Path(directory) / DB_NAME, readonly=readonly)

    def close(self) -> None:
        """Close the connection."""
        self.conn.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # ---- run facts -------------------------------------------------------------------------
    def set_info(self, **values) -> None:
        """Store run facts (JSON-encoded)."""
        with self.conn:
            for key, value in values.items():
                self.conn.execute("INSERT OR REPLACE INTO run (key, value) VALUES (?, ?)", (key, json.dumps(value)))

    def info(self) -> dict:
        """All run facts."""
        return {k: json.loads(v) for k, v in self.conn.execute("SELECT key, value FROM run")}

    def save_state(self, name: str, value: bytes) -> None:
        """Store a method's state under `name`, replacing the one saved before (one transaction)."""
        with self.conn:
            self.conn.execute("INSERT OR REPLACE INTO method_state (name, value, saved_at) VALUES (?, ?, ?)",
                              (name, sqlite3.Binary(value), time.time()))

    def load_state(self, name: str) -> bytes | None:
        """The state last saved under `name`; None if none was (or the database predates the table)."""
        if "method_state" not in self._tables():
            return None
        row = self.conn.execute("SELECT value FROM method_state WHERE name = ?", (name,)).fetchone()
        return None if row is None else bytes(row[0])

    # ---- evaluations -----------------------------------------------------------------------
    def lookup(self, x) -> Row | None:
        """The stored row of design x, if any."""
        cur = self.conn.execute(f"SELECT * FROM {self.table} WHERE x_hash = ?", (design_hash(x),))
        row = cur.fetchone()
        return None if row is None else self._row(cur.description, row)

    def insert_running(self, x, tag: str = "", batch: int | None = None) -> int:
        """Record x as sent out in `batch` (default: its own seq); returns its seq."""
        with self.conn:
            cur = self.conn.execute(
                f"INSERT INTO {TABLE} (seq, x_hash, x, status, tag, started_at, batch) VALUES "
                f"((SELECT COALESCE(MAX(seq), -1) + 1 FROM {TABLE}), ?, ?, 'running', ?, ?, ?)",
                (design_hash(x), json.dumps([float(v) for v in x]), tag, time.time(), batch),
            )
            seq = int(self.conn.execute(f"SELECT seq FROM {TABLE} WHERE rowid = ?", (cur.lastrowid,)).fetchone()[0])
            if batch is None:
                self.conn.execute(f"UPDATE {TABLE} SET batch = seq WHERE seq = ?", (seq,))
            return seq

    def finish(self, seq: int, outcome: dict) -> None:
        """Store an evaluation's outcome (status ok or failed, objective, metrics)."""
        status = outcome.get("status", "ok")
        values = [_finite_or_none(float(outcome[c])) if c in outcome and outcome[c] is not None else None for c in _COLUMNS]
        metrics = {k: v for k, v in outcome.items() if k not in ("status", "error")}
        with self.conn:
            self.conn.execute(
                f"UPDATE {TABLE} SET status = ?, objective = ?, penalty = ?, feasible = ?, "
                + ", ".join(f"{c} = ?" for c in _COLUMNS)
                + ", metrics = ?, wall_s = ?, error = ?, finished_at = ? WHERE seq = ?",
                (status, _finite_or_none(float(outcome.get("objective", math.inf))),
                 _finite_or_none(float(outcome["penalty"])) if "penalty" in outcome else None,
                 int(bool(outcome.get("feasible", False))), *values, _json(metrics),
                 float(outcome.get("wall_s", 0.0)), outcome.get("error"), time.time(), seq),
            )

    def count(self, status: str | None = None) -> int:
        """Number of rows (of one status)."""
        if status is None:
            return int(self.conn.execute(f"SELECT COUNT(*) FROM {self.table}").fetchone()[0])
        return int(self.conn.execute(f"SELECT COUNT(*) FROM {self.table} WHERE status = ?", (status,)).fetchone()[0])

    def rows(self, status: str | None = None) -> list[Row]:
        """All rows in seq order (optionally of one status)."""
        sql = f"SELECT * FROM {self.table}" + (" WHERE status = ?" if status else "") + " ORDER BY seq"
        cur = self.conn.execute(sql, (status,) if status else ())
        return [self._row(cur.description, r) for r in cur.fetchall()]

    @staticmethod
    def _row(description, values) -> Row:
        d = {col[0]: v for col, v in zip(description, values)}
        metrics = json.loads(d["metrics"]) if d["metrics"] else {}
        objective = d["objective"] if d["objective"] is not None else math.inf
        return Row(seq=d["seq"], x=np.array(json.loads(d["x"])), status=d["status"], tag=d["tag"],
                   objective=float(objective), feasible=bool(d["feasible"]), metrics=metrics,
                   wall_s=float(d["wall_s"] or 0.0), error=d["error"] or "",
                   batch=int(d["batch"]) if d.get("batch") is not None else int(d["seq"]),
                   started_at=float(d["started_at"]),
                   finished_at=float(d["finished_at"]) if d["finished_at"] is not None else None)
