"""Run database and resume: a killed run ends with exactly the budget, no duplicates, same result."""

import signal
import sqlite3
import subprocess
import sys
import time

import numpy as np
import pytest

from gaitopt.storage import RunDatabase

# Bookkeeping tests: the fast (unconverged) integrator keeps them quick; physics is tested elsewhere.
FAST = """
[simulation]
integrator = "implicitfast"
[sao]
batch_size = 4
min_initial = 12
de_maxiter = 15
[sao.surrogate]
n_models = 2
first_epochs = 100
refit_epochs = 20
"""
BUDGET = 36


def optimize(out, config, *extra, **popen):
    cmd = [sys.executable, "-m", "gaitopt.cli.main", "optimize", "--method", "sao", "--budget", str(BUDGET),
           "--seed", "3", "--workers", "serial", "--config", str(config), "--out", str(out),
           "--no-report", "--no-verify", "--json", *extra]
    # A shell that starts jobs in the background hands them SIGINT ignored, and Python then installs
    # no KeyboardInterrupt handler: give the child the default disposition, as a terminal would.
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL), **popen)


def rows(out):
    with RunDatabase.in_directory(out, readonly=True) as db:
        return db.rows()


def wait_for_rows(out, n, proc, timeout=240):
    start = time.time()
    while time.time() - start < timeout:
        if (out / "run.db").exists():
            try:
                with sqlite3.connect(out / "run.db") as c:
                    if c.execute("SELECT COUNT(*) FROM simulations WHERE status != 'running'").fetchone()[0] >= n:
                        return
            except sqlite3.OperationalError:
                pass
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.2)
    raise AssertionError("run made no progress")


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    d = tmp_path_factory.mktemp("runs")
    cfg = d / "fast.toml"
    cfg.write_text(FAST)
    out = d / "whole"
    proc = optimize(out, cfg)
    assert proc.wait(timeout=600) == 0, proc.communicate()
    return cfg, rows(out)


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGINT])
def test_killed_run_resumes_to_exactly_the_budget_with_the_same_result(tmp_path, uninterrupted, sig):
    cfg, whole = uninterrupted
    out = tmp_path / "killed"
    proc = optimize(out, cfg)
    wait_for_rows(out, 14, proc)  # past the initial design (12), inside the surrogate rounds
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    if sig == signal.SIGINT:
        assert proc.returncode == 130 and "resume with:" in err
    partial = rows(out)
    assert 0 < len(partial) < BUDGET
    resumed = optimize(out, cfg)
    assert resumed.wait(timeout=600) == 0, resumed.communicate()
    final = rows(out)
    assert len(final) == BUDGET
    assert all(r.status == "ok" for r in final)
    assert len({tuple(r.x) for r in final}) == BUDGET  # no duplicate design vector
    # Same designs, same order, same outcomes as the uninterrupted run.
    assert [tuple(r.x) for r in final] == [tuple(r.x) for r in whole]
    assert [r.objective for r in final] == [r.objective for r in whole]


def test_resume_refuses_a_different_config_unless_forced(tmp_path, uninterrupted):
    cfg, _ = uninterrupted
    out = tmp_path / "run"
    assert optimize(out, cfg, "--budget", "4").wait(timeout=300) == 0
    other = optimize(out, cfg, "--budget", "4", "--foot", "flat")
    _, err = other.communicate(timeout=300)
    assert other.returncode == 2 and "different config" in err and "foot" in err
    assert len(rows(out)) == 4  # nothing lost, nothing added
    forced = optimize(out, cfg, "--budget", "4", "--foot", "flat", "--force")
    assert forced.wait(timeout=300) == 0


def test_corrupted_database_is_detected_not_restarted(tmp_path, uninterrupted):
    cfg, _ = uninterrupted
    out = tmp_path / "run"
    assert optimize(out, cfg, "--budget", "4").wait(timeout=300) == 0
    db = out / "run.db"
    size = db.stat().st_size
    with open(db, "r+b") as f:  # truncate mid-file and scribble over the header
        f.truncate(size // 2)
        f.seek(0)
        f.write(b"garbage" * 8)
    proc = optimize(out, cfg, "--budget", "8")
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 2 and "run database" in err and len(err.strip().splitlines()) == 1
    assert db.stat().st_size <= size  # not overwritten by a fresh run


def test_rows_record_config_code_version_and_every_simulation(tmp_path, uninterrupted):
    cfg, whole = uninterrupted
    assert len(whole) == BUDGET and [r.seq for r in whole] == list(range(BUDGET))
    r = whole[-1]
    for key in ("forward_mm", "lateral_mm", "yaw_deg", "com_height_mm", "samples", "slip_mm", "penalty"):
        assert key in r.metrics
    assert r.wall_s > 0 and r.tag.startswith("round-")
    assert np.isfinite(r.objective)
