"""Faults: a worker process killed mid-run, a full disk, determinism whatever the worker count."""

import sqlite3
import subprocess
import sys
import time

import numpy as np
import psutil
import pytest

from gaitopt.cli.main import main
from gaitopt.storage import RunDatabase
from gaitopt.storage.rundb import RunDatabase as DB


def fast_config(directory):
    """Bookkeeping tests: the fast (unconverged) integrator keeps them quick; physics is tested elsewhere."""
    path = directory / "fast.toml"
    path.write_text('[search]\nintegrator = "implicitfast"\ntimestep_s = 0.002\n')
    return path


def optimize_cmd(out, *extra):
    return [sys.executable, "-m", "gaitopt.cli.main", "optimize", "--objective", "paper", "--method", "random", "--seed", "1",
            "--out", str(out), "--no-report", "--no-verify", "--json", "--config", str(fast_config(out.parent)), *extra]


def rows(out):
    with RunDatabase.in_directory(out, readonly=True) as db:
        return db.rows()


def test_worker_process_killed_mid_run_loses_and_repeats_nothing(tmp_path):
    out = tmp_path / "run"
    proc = subprocess.Popen(optimize_cmd(out, "--budget", "32", "--workers", "2"), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    killed = None
    deadline = time.time() + 240
    while killed is None and time.time() < deadline:
        assert proc.poll() is None, proc.communicate()
        done = 0
        if (out / "run.db").exists():
            try:
                with sqlite3.connect(out / "run.db") as c:
                    done = c.execute("SELECT COUNT(*) FROM evaluations WHERE status = 'ok'").fetchone()[0]
            except sqlite3.OperationalError:
                pass
        workers = [p for p in psutil.Process(proc.pid).children(recursive=True) if "spawn_main" in " ".join(p.cmdline())
                   and "resource_tracker" not in " ".join(p.cmdline())]
        if done >= 8 and workers:
            workers[0].kill()
            killed = workers[0].pid
        time.sleep(0.05)
    assert killed, "no worker to kill"
    assert proc.wait(timeout=300) == 0, proc.communicate()
    final = rows(out)
    assert len(final) == 32 and all(r.status == "ok" for r in final)
    assert len({tuple(r.x) for r in final}) == 32


def test_disk_full_is_reported_without_losing_rows(tmp_path, monkeypatch, capsys):
    out = tmp_path / "run"
    args = ["optimize", "--objective", "paper", "--method", "random", "--seed", "1", "--budget", "24", "--workers", "serial", "--out", str(out),
            "--no-report", "--no-verify", "--config", str(fast_config(tmp_path))]
    real_finish = DB.finish
    calls = {"n": 0}

    def finish_until_full(self, seq, outcome):
        calls["n"] += 1
        if calls["n"] > 10:
            raise sqlite3.OperationalError("database or disk is full")
        return real_finish(self, seq, outcome)

    monkeypatch.setattr(DB, "finish", finish_until_full)
    assert main(args) == 1
    err = capsys.readouterr().err
    assert "disk is full" in err and "resume with" in err
    kept = [r for r in rows(out) if r.status == "ok"]
    assert len(kept) == 10
    monkeypatch.setattr(DB, "finish", real_finish)
    assert main(args) == 0
    final = rows(out)
    assert len(final) == 24 and all(r.status == "ok" for r in final)
    assert [tuple(r.x) for r in final[:10]] == [tuple(r.x) for r in kept]


@pytest.mark.parametrize("method", ["cmaes"])
def test_same_result_whatever_the_worker_count(tmp_path, method):
    """Batches are synchronous and gathered in proposal order: workers change the speed, not the run."""
    results = {}
    for workers in ("serial", "2"):
        out = tmp_path / workers
        proc = subprocess.run(optimize_cmd(out, "--budget", "16", "--workers", workers, "--method", method),
                              capture_output=True, text=True, timeout=300)
        assert proc.returncode == 0, proc.stderr
        results[workers] = rows(out)
    a, b = results["serial"], results["2"]
    assert [tuple(r.x) for r in a] == [tuple(r.x) for r in b]
    assert [r.objective for r in a] == [r.objective for r in b]
    assert np.array_equal([r.metrics["forward_mm"] for r in a], [r.metrics["forward_mm"] for r in b])
