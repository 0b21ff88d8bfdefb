"""Carry a benchmark run that did not finish to the next session: its run database, committed.

A benchmark's run directories live under runs/, which git ignores, and a session's checkout starts
from what was committed. A piece that takes longer than a session (a 9600-walk search) would start
again from nothing each time. So, before a session stops:

    .venv/bin/python benchmarks/unfinished.py save runs/bench-spaces/zmp-b9600-s0

writes a consistent copy of that run's run.db (SQLite's online backup, safe while the run is
writing), gzipped, to benchmarks/results/unfinished/<out>+<run>.db.gz, to commit. The next session
puts every such copy back where it came from before resuming:

    .venv/bin/python benchmarks/unfinished.py restore

A copy is restored only where the run's database is absent or holds fewer evaluations than the copy,
so a restore never replaces newer work. The run then resumes as after any stop: it re-runs no walk
that finished and, for sao, starts from its last saved round (the `method_state` table travels with
the rest). When the piece has finished and its row is committed, `drop` removes its copy.
"""

from __future__ import annotations

import argparse
import contextlib
import gzip
import shutil
import sqlite3
import sys
import tempfile
from pathlib import Path

from gaitopt.storage.rundb import DB_NAME, RunDatabase

ROOT = Path(__file__).resolve().parents[1]
CARRIED = ROOT / "benchmarks" / "results" / "unfinished"
#: "/" of a run directory's path below the checkout, as it stands in a copy's file name.
SEPARATOR = "+"


def copy_name(run_dir: Path) -> str:
    """The copy's file name for a run directory under the checkout: runs/bench-spaces/zmp-b9600-s0 ->
    runs+bench-spaces+zmp-b9600-s0.db.gz."""
    relative = run_dir.resolve().relative_to(ROOT)
    return SEPARATOR.join(relative.parts) + ".db.gz"


def run_dir_of(copy: Path) -> Path:
    """The run directory a copy came from (the inverse of copy_name)."""
    return ROOT.joinpath(*copy.name.removesuffix(".db.gz").split(SEPARATOR))


def evaluations(db_path: Path) -> int:
    """How many evaluations a run database holds, finished or not (0 where there is no database)."""
    if not db_path.exists():
        return 0
    with RunDatabase(db_path, readonly=True) as db:
        return db.count()


def save(run_dir: Path) -> Path:
    """Write the gzipped online backup of run_dir's database to CARRIED; return the copy's path."""
    db_path = run_dir / DB_NAME
    if not db_path.exists():
        raise SystemExit(f"run_dir: {run_dir} holds no {DB_NAME}")
    CARRIED.mkdir(parents=True, exist_ok=True)
    target = CARRIED / copy_name(run_dir)
    with tempfile.TemporaryDirectory() as tmp:
        snapshot = Path(tmp) / DB_NAME
        with (contextlib.closing(sqlite3.connect(f"file:{db_path}?mode=ro", uri=True)) as source,
              contextlib.closing(sqlite3.connect(snapshot)) as dest):
            source.backup(dest)
            dest.execute("PRAGMA journal_mode=DELETE")
        with snapshot.open("rb") as raw, gzip.open(target.with_suffix(".part"), "wb", compresslevel=9) as packed:
            shutil.copyfileobj(raw, packed)
    target.with_suffix(".part").replace(target)
    return target


def restore(copy: Path) -> str:
    """Put one copy back as its run's database unless the run already holds as many evaluations; say what was done."""
    run_dir = run_dir_of(copy)
    db_path = run_dir / DB_NAME
    with tempfile.TemporaryDirectory() as tmp:
        unpacked = Path(tmp) / DB_NAME
        with gzip.open(copy, "rb") as packed, unpacked.open("wb") as raw:
            shutil.copyfileobj(packed, raw)
        carried, present = evaluations(unpacked), evaluations(db_path)
        if present >= carried:
            return f"kept {db_path} ({present} evaluations; the copy has {carried})"
        run_dir.mkdir(parents=True, exist_ok=True)
        for stale in (db_path.with_name(DB_NAME + "-wal"), db_path.with_name(DB_NAME + "-shm")):
            stale.unlink(missing_ok=True)
        shutil.copyfile(unpacked, db_path)
    return f"restored {db_path} ({carried} evaluations)"


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)
    for name, text in (("save", "copy these run directories' databases to commit"),
                       ("drop", "remove the copies of these finished run directories")):
        sub.add_parser(name, help=text).add_argument("run_dirs", nargs="+", type=Path)
    sub.add_parser("restore", help="put every committed copy back where it came from")
    args = p.parse_args(argv)
    if args.command == "restore":
        copies = sorted(CARRIED.glob("*.db.gz")) if CARRIED.exists() else []
        for copy in copies:
            print(restore(copy))
        if not copies:
            print(f"no unfinished runs in {CARRIED.relative_to(ROOT)}")
        return
    for run_dir in args.run_dirs:
        if not run_dir.resolve().is_relative_to(ROOT):
            sys.exit(f"run_dirs: {run_dir} is outside the checkout {ROOT}")
        if args.command == "save":
            target = save(run_dir)
            print(f"saved {target.relative_to(ROOT)} ({evaluations(run_dir / DB_NAME)} evaluations, "
                  f"{target.stat().st_size / 1e6:.1f} MB)")
        else:
            target = CARRIED / copy_name(run_dir)
            target.unlink(missing_ok=True)
            print(f"dropped {target.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
