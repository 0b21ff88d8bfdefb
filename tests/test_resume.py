"""Run database and resume: an interrupted run keeps its rows, resumes to exactly the budget, same result."""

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
[search]
integrator = "implicitfast"
timestep_s = 0.002
[sao]
batch_size = 4
min_initial = 12
initial_fraction = 0.0
de_maxiter = 15
[sao.surrogate]
n_models = 2
first_epochs = 100
refit_epochs = 20
"""
BUDGET = 36
#: Hours of simulation: a run asked for this much provably has work left whenever it is interrupted.
#: With `initial_fraction = 0` sao's designs do not depend on the budget (its initial design is
#: `min_initial` whatever the budget), and the budget is not part of a run's identity, so such a
#: run can be resumed to BUDGET and must then equal the uninterrupted run of BUDGET.
LONG_BUDGET = 100_000


def optimize(out, config, *extra, **popen):
    cmd = [sys.executable, "-m", "gaitopt.cli.main", "optimize", "--objective", "paper", "--method", "sao", "--budget", str(BUDGET),
           "--seed", "3", "--workers", "serial", "--config", str(config), "--out", str(out),
           "--no-report", "--no-verify", "--json", *extra]
    # A shell that starts jobs in the background hands them SIGINT ignored, and Python then installs
    # no KeyboardInterrupt handler: give the child the default disposition, as a terminal would.
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL), **popen)


def rows(out):
    with RunDatabase.in_directory(out, readonly=True) as db:
        return db.rows()


def finished_rows(out) -> int:
    """Finished simulations (ok or failed) in DIR/run.db; 0 until it exists with its tables."""
    if not (out / "run.db").exists():
        return 0
    try:
        c = sqlite3.connect(f"file:{out / 'run.db'}?mode=ro", uri=True, timeout=30.0)
        try:
            return c.execute("SELECT COUNT(*) FROM evaluations WHERE status != 'running'").fetchone()[0]
        finally:
            c.close()
    except sqlite3.OperationalError:  # created, tables not yet
        return 0


def stored(out) -> dict:
    """seq -> (design hash, status, objective, finished_at) of every row."""
    c = sqlite3.connect(f"file:{out / 'run.db'}?mode=ro", uri=True, timeout=30.0)
    try:
        return {r[0]: r[1:] for r in c.execute("SELECT seq, x_hash, status, objective, finished_at FROM evaluations")}
    finally:
        c.close()


def wait_for_rows(out, n, proc, timeout=600):
    """Until n simulations are finished (generous timeout: the machine may be loaded)."""
    start = time.monotonic()
    while finished_rows(out) < n:
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() - start < timeout, "run made no progress"
        time.sleep(0.2)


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
def test_interrupted_run_keeps_its_rows_and_resumes_to_the_same_result(tmp_path, uninterrupted, sig):
    """The signal goes to a run asked for LONG_BUDGET simulations once at least 14 are finished
    (past the initial design of 12, inside the surrogate rounds): it cannot have finished, however
    loaded the machine, so Ctrl-C must end it with 130. The resume to BUDGET simulates only what
    was not finished, re-runs the rows left running in place, and gives the uninterrupted run."""
    cfg, whole = uninterrupted
    out = tmp_path / "interrupted"
    proc = optimize(out, cfg, "--budget", str(LONG_BUDGET))
    try:
        wait_for_rows(out, 14, proc)
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:  # the signal was lost: the run would go on for hours
            proc.kill()
            proc.communicate()
    if sig == signal.SIGINT:
        assert proc.returncode == 130 and "resume with:" in err, err[-3000:]
    else:
        assert proc.returncode == -signal.SIGKILL
    before = stored(out)
    finished = {seq: row for seq, row in before.items() if row[1] != "running"}
    assert len(finished) >= 14 and len(before) < LONG_BUDGET
    budget = max(BUDGET, len(before))  # a heavily loaded test may have let the run pass BUDGET
    resumed = optimize(out, cfg, "--budget", str(budget))
    assert resumed.wait(timeout=600) == 0, resumed.communicate()
    after = stored(out)
    # Nothing lost, nothing repeated: each finished row is untouched (same finish time: not
    # simulated again), each row left running is finished under its own seq, nothing duplicated.
    assert all(after[seq] == row for seq, row in finished.items())
    assert all(after[seq][0] == row[0] and after[seq][1] == "ok" for seq, row in before.items())
    assert sorted(after) == list(range(budget)) and {row[1] for row in after.values()} == {"ok"}
    assert len({row[0] for row in after.values()}) == budget
    # Same designs, same order, same outcomes as the uninterrupted run.
    final = rows(out)[:BUDGET]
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
    # The run now goes on under the forced config: resuming it again needs no --force.
    again = optimize(out, cfg, "--budget", "6", "--foot", "flat")
    assert again.wait(timeout=300) == 0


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


#: The robust objective in three racing stages, walking not required (bookkeeping: any gait will do).
STAGED = FAST + """
[robust]
stages = [1, 2, 4]
holdout_draws = 0
[walking]
required = false
"""
STAGED_BUDGET = 80


def staged_optimize(out, config, budget):
    cmd = [sys.executable, "-m", "gaitopt.cli.main", "optimize", "--method", "sao", "--budget", str(budget),
           "--seed", "4", "--foot", "flat", "--workers", "serial", "--config", str(config), "--out", str(out),
           "--no-report", "--no-verify", "--json"]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def walks_of(out) -> dict:
    """seq -> (design, batch, walks' Z_f) of every finished row."""
    return {r.seq: (tuple(r.x), r.batch, tuple(r.metrics["walk_forward_mm"])) for r in rows(out) if r.status == "ok"}


def test_killed_staged_run_resumes_without_a_lost_or_repeated_walk(tmp_path):
    """The robust objective with racing stages and fresh draws per batch: a run killed mid-way and
    resumed walks every candidate under its own batch's draws, loses no finished walk, repeats none,
    and ends as the uninterrupted run does, with exactly the walks its rows report."""
    cfg = tmp_path / "staged.toml"
    cfg.write_text(STAGED)
    whole_dir = tmp_path / "whole"
    assert staged_optimize(whole_dir, cfg, STAGED_BUDGET).wait(timeout=900) == 0
    whole = walks_of(whole_dir)
    out = tmp_path / "killed"
    proc = staged_optimize(out, cfg, 100 * STAGED_BUDGET)
    try:
        wait_for_rows(out, 14, proc)
        proc.send_signal(signal.SIGKILL)
        proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    before = stored(out)
    finished = {seq: row for seq, row in before.items() if row[1] != "running"}
    walked_before = sum(r.metrics["n_walks"] for r in rows(out) if r.status == "ok")
    assert len(finished) >= 14 and walked_before < STAGED_BUDGET  # killed well inside the budget
    resumed = staged_optimize(out, cfg, STAGED_BUDGET)
    assert resumed.wait(timeout=900) == 0, resumed.communicate()
    after = stored(out)
    assert all(after[seq] == row for seq, row in finished.items())  # not walked again
    assert walks_of(out) == whole  # same designs, same batches, the same walks
    assert sum(r.metrics["n_walks"] for r in rows(out)) <= STAGED_BUDGET
