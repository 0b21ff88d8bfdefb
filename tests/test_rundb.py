"""The run database on its own: WAL journal, one row per distinct design, rows that survive a crash
and are resumed without loss or repeat, and what it does with a config that differs."""

import json
import sqlite3
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from gaitopt.errors import InputError
from gaitopt.storage.rundb import RunDatabase, design_hash

X = [np.full(16, float(k)) for k in range(6)]


def ok(value, **metrics):
    return {"status": "ok", "objective": value, "penalty": 0.0, "feasible": True, "forward_mm": -value,
            "wall_s": 0.01, **metrics}


def test_journal_is_wal_and_stays_so_for_any_reader(tmp_path):
    with RunDatabase.in_directory(tmp_path) as db:
        assert db.conn.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
        db.finish(db.insert_running(X[0]), ok(1.0))
        assert (tmp_path / "run.db-wal").exists()  # writes go to the log first
        # WAL is a property of the file: a plain connection that never asked for it sees it too.
        with sqlite3.connect(tmp_path / "run.db") as other:
            assert other.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
            assert other.execute("SELECT COUNT(*) FROM evaluations").fetchone()[0] == 1


def test_design_hash_is_the_designs_identity():
    assert design_hash(X[1]) == design_hash(X[1].copy()) == design_hash([1.0] * 16) == design_hash(np.ones(16, int))
    assert design_hash(X[1]) != design_hash(X[2])
    assert design_hash(X[1]) != design_hash(np.nextafter(X[1], 2.0))  # any change of a bit is another design
    assert len(design_hash(X[0])) == 64  # SHA-256, hex
    assert design_hash([0.0] * 16) == design_hash([-0.0] * 16)  # the same design, whatever the sign of zero


def test_the_same_design_is_stored_once(tmp_path):
    with RunDatabase.in_directory(tmp_path) as db:
        seq = db.insert_running(X[1], "initial")
        db.finish(seq, ok(-5.0))
        with pytest.raises(sqlite3.IntegrityError):
            db.insert_running(X[1].copy(), "again")
        with pytest.raises(sqlite3.IntegrityError):
            db.insert_running(list(X[1]))
        assert db.count() == 1
        row = db.lookup(X[1].copy())
        assert row.seq == seq and row.tag == "initial" and row.objective == -5.0 and row.status == "ok"
        assert db.lookup(X[2]) is None
        assert db.insert_running(X[2]) == seq + 1  # seq goes on from the last row


def test_outcomes_round_trip_and_failures_keep_their_error(tmp_path):
    with RunDatabase.in_directory(tmp_path) as db:
        db.finish(db.insert_running(X[0]), ok(-12.5, lateral_mm=3.0, samples=240, slip_mm=float("nan")))
        db.finish(db.insert_running(X[1]), {"status": "failed", "objective": float("inf"), "feasible": False,
                                            "error": "RuntimeError: boom", "wall_s": 0.5})
        good, bad = db.rows()
        raw = db.conn.execute("SELECT metrics FROM evaluations WHERE seq = 0").fetchone()[0]
    np.testing.assert_array_equal(good.x, X[0])
    assert good.objective == -12.5 and good.feasible and good.metrics["lateral_mm"] == 3.0
    assert good.metrics["slip_mm"] is None and "NaN" not in raw and json.loads(raw)  # strict JSON: no NaN
    assert bad.status == "failed" and bad.objective == float("inf") and not bad.feasible
    assert bad.error == "RuntimeError: boom" and bad.wall_s == 0.5


def test_rows_carry_when_they_were_admitted_and_finished(tmp_path):
    """The timestamps a benchmark's wall-time-to-target reads: admission, then the stored outcome."""
    import time

    before = time.time()
    with RunDatabase.in_directory(tmp_path) as db:
        first = db.insert_running(X[0])
        pending = db.insert_running(X[1])
        db.finish(first, ok(1.0))
        done, running = db.rows()
    after = time.time()
    assert before <= done.started_at <= done.finished_at <= after
    assert before <= running.started_at <= after and running.finished_at is None
    assert running.seq == pending and running.status == "running"


CRASH = textwrap.dedent("""
    import os, signal, sys
    import numpy as np
    from gaitopt.storage.rundb import RunDatabase
    db = RunDatabase(sys.argv[1])
    for k in range(4):
        seq = db.insert_running(np.full(16, float(k)), "round-0")
        if k < 3:  # the fourth is in flight when the process dies
            db.finish(seq, {"status": "ok", "objective": -float(k), "feasible": True, "forward_mm": float(k)})
    os.kill(os.getpid(), signal.SIGKILL)
""")


def crashed_run(tmp_path):
    """A database whose writer was killed with three simulations finished and one in flight."""
    proc = subprocess.run([sys.executable, "-c", CRASH, str(tmp_path / "run.db")], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == -9, proc.stderr
    return tmp_path


def test_rows_survive_the_writer_being_killed(tmp_path):
    with RunDatabase.in_directory(crashed_run(tmp_path), readonly=True) as db:
        rows = db.rows()
    assert [(r.seq, r.status) for r in rows] == [(0, "ok"), (1, "ok"), (2, "ok"), (3, "running")]
    assert [r.objective for r in rows[:3]] == [0.0, -1.0, -2.0]
    assert [r.metrics["forward_mm"] for r in rows[:3]] == [0.0, 1.0, 2.0]


def test_resume_reruns_running_rows_in_place_and_nothing_else(tmp_path):
    """The evaluator on the crashed database, asked for the same designs and two more: only the one
    in flight and the new ones are simulated; the in-flight one keeps its row."""
    from gaitopt.executors import SerialExecutor
    from gaitopt.optimizers.evaluator import Evaluator
    from gaitopt.problem.problem import FunctionProblem

    calls = []

    def f(x):
        calls.append(float(x[0]))
        return -float(x[0])

    with RunDatabase.in_directory(crashed_run(tmp_path)) as db:
        ev = Evaluator(FunctionProblem(f, [(-10.0, 10.0)] * 16), budget=6, executor=SerialExecutor(), store=db)
        out = ev.evaluate(X)
        rows = db.rows()
    assert calls == [3.0, 4.0, 5.0]  # the three finished designs are not simulated again
    assert [(r.seq, r.x[0], r.status) for r in rows] == [(k, float(k), "ok") for k in range(6)]
    assert [e.objective for e in out] == [0.0, -1.0, -2.0, -3.0, -4.0, -5.0]
    assert len({design_hash(r.x) for r in rows}) == 6


def test_config_facts_come_back_exactly_and_a_different_config_is_not_judged_here(tmp_path):
    """The database stores the run's facts; comparing a new config with them (and refusing it
    unless --force) is the command's job, tested in tests/test_resume.py. Here: what was stored
    comes back exactly after reopening, and a later write replaces only the keys it names."""
    first = {"foot": "toed", "seed": 3, "simulation": {"timestep_s": 0.001, "integrator": "implicitfast"}}
    with RunDatabase.in_directory(tmp_path) as db:
        db.set_info(config=first, identity=first, created=1.5)
    with RunDatabase.in_directory(tmp_path) as db:
        assert db.info() == {"config": first, "identity": first, "created": 1.5}
        db.set_info(config={**first, "foot": "flat"})
    with RunDatabase.in_directory(tmp_path, readonly=True) as db:
        info = db.info()
    assert info["config"]["foot"] == "flat" and info["identity"] == first and info["created"] == 1.5


def test_a_file_that_is_no_run_database_is_an_input_error(tmp_path):
    with pytest.raises(InputError, match="does not exist"):
        RunDatabase(tmp_path / "none.db", readonly=True)
    text = tmp_path / "text.db"
    text.write_text("not a database at all, " * 100)
    with pytest.raises(InputError, match="not a readable gaitopt database") as err:
        RunDatabase(text)
    assert "\n" not in str(err.value)
    other = tmp_path / "other.db"
    with sqlite3.connect(other) as c:
        c.execute("CREATE TABLE notes (t TEXT)")
    with pytest.raises(InputError, match="no gaitopt tables"):
        RunDatabase(other, readonly=True)
