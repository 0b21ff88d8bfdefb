"""Dask execution on a real LocalCluster bound to 127.0.0.1: row counts, a killed worker, a poison design."""

import json
import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

pytest.importorskip("distributed")

import dask  # noqa: E402
import psutil  # noqa: E402

import gaitopt  # noqa: E402
from gaitopt.errors import InputError  # noqa: E402
from gaitopt.executors import SerialExecutor, make_executor  # noqa: E402
from gaitopt.executors.dask import DaskExecutor, parse_scheduler  # noqa: E402
from gaitopt.config import load_config  # noqa: E402
from gaitopt.problem.problem import FunctionProblem  # noqa: E402
from gaitopt.storage import RunDatabase, design_hash  # noqa: E402

#: What `gaitopt optimize --objective paper` minimises: the paper's problem at the search setting.
PROBLEM = load_config(None, {"objective": "paper"}).problem("search")
#: `random` proposes one LHS block of 16 designs for a budget of 16.
BUDGET = 16


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """Rows of a serial in-process run: random, seed 0, BUDGET simulations."""
    d = tmp_path_factory.mktemp("serial")
    store = RunDatabase.in_directory(d)
    gaitopt.minimize(PROBLEM, method="random", budget=BUDGET, seed=0, executor=SerialExecutor(), store=store)
    rows = store.rows()
    store.close()
    return rows


def check_rows(rows, reference, n):
    """Exactly n rows, seq 0..n-1, all ok, no duplicate design, same designs and objectives as the reference."""
    assert len(rows) == n
    assert [r.seq for r in rows] == list(range(n))
    assert {r.status for r in rows} == {"ok"}
    assert len({design_hash(r.x) for r in rows}) == n
    for row, ref in zip(rows, reference[:n]):
        np.testing.assert_array_equal(row.x, ref.x)
        assert row.objective == ref.objective
        assert row.metrics["forward_mm"] == ref.metrics["forward_mm"]


@pytest.mark.parametrize("spec", ["local:0", "local:", "local:two", "local:-1", "local:100000", "tcp://", "tcp://:8786",
                                  "tcp://host", "tcp://host:0", "tcp://host:70000", "http://host:8786", "host:8786", ""])
def test_bad_scheduler_specs_are_input_errors(spec):
    with pytest.raises(InputError, match=r"allowed: local:N \(N in 1\.\.\d+\) or tcp://HOST:PORT"):
        parse_scheduler(spec)


@pytest.mark.parametrize("spec,parsed", [("local:1", ("local", 1)), ("local:2", ("local", 2)),
                                         ("tcp://10.0.0.5:8786", ("tcp", "tcp://10.0.0.5:8786")),
                                         ("tcp://node-01.cluster.example:8786", ("tcp", "tcp://node-01.cluster.example:8786")),
                                         ("tcp://[::1]:8786", ("tcp", "tcp://[::1]:8786"))])
def test_good_scheduler_specs_parse(spec, parsed):
    assert parse_scheduler(spec) == parsed


def test_cli_bad_scheduler_exits_2_on_one_line(tmp_path, capsys):
    from gaitopt.cli.main import main

    rc = main(["optimize", "--scheduler", "local:0", "--budget", "4", "--out", str(tmp_path / "run")])
    lines = capsys.readouterr().err.strip().splitlines()
    assert rc == 2
    assert len(lines) == 1 and "scheduler: 'local:0'" in lines[0] and "tcp://HOST:PORT" in lines[0]


def test_cli_optimize_on_local_cluster(tmp_path, reference):
    out = tmp_path / "run"
    proc = subprocess.run(
        [sys.executable, "-c", "import sys; from gaitopt.cli.main import main; sys.exit(main(sys.argv[1:]))",
         "optimize", "--objective", "paper", "--method", "random", "--budget", str(BUDGET), "--seed", "0", "--scheduler", "local:2", "--foot", "toed",
         "--out", str(out), "--json", "--no-report", "--no-verify"],
        capture_output=True, text=True, timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout.strip().splitlines()[-1])
    assert summary["n_walks"] == BUDGET
    with RunDatabase.in_directory(out, readonly=True) as store:
        check_rows(store.rows(), reference, BUDGET)


def test_local_cluster_is_private_and_closed_by_shutdown():
    ex = make_executor(scheduler="local:2")
    assert isinstance(ex, DaskExecutor)
    try:
        info = ex.client.scheduler_info()
        assert ex.client.scheduler.address.startswith("tcp://127.0.0.1:")
        assert len(info["workers"]) == 2
        assert all(addr.startswith("tcp://127.0.0.1:") for addr in info["workers"])
        assert all(w["nthreads"] == 1 for w in info["workers"].values())
        assert ex.cluster.scheduler_spec["options"]["dashboard"] is False
        pids = list(ex.client.run(os.getpid).values())
        assert len(set(pids)) == 2 and os.getpid() not in pids  # worker processes, not threads of this one
        # Scheduler (in this process) and workers listen on the loopback interface only.
        listening = [c.laddr.ip for p in (os.getpid(), *pids) for c in psutil.Process(p).net_connections("tcp")
                     if c.status == psutil.CONN_LISTEN]
        assert len(listening) >= 3 and set(listening) == {"127.0.0.1"}
        assert ex.submit(sum, [1, 2, 3]).result(timeout=60) == 6
    finally:
        ex.shutdown()
    assert ex.client.status == "closed"
    assert str(ex.cluster.status) == "Status.closed"
    deadline = time.monotonic() + 20
    while any(_alive(p) for p in pids) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not any(_alive(p) for p in pids)
    with pytest.raises(RuntimeError):
        ex.submit(sum, [1])


def _alive(pid: int) -> bool:
    try:
        return psutil.Process(pid).status() != psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        return False


def test_killed_worker_loses_and_duplicates_nothing(tmp_path, reference):
    ex = make_executor(scheduler="local:2")
    store = RunDatabase.in_directory(tmp_path)
    killed: dict = {}

    def kill_a_busy_worker():
        """SIGKILL one worker while both are simulating."""
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:  # wait until the batch is running on both workers
            busy = {addr: tasks for addr, tasks in ex.client.processing().items() if tasks}
            if len(busy) == 2:
                break
            time.sleep(0.05)
        time.sleep(0.15)  # a walk takes ~0.3 s: mid-simulation
        victim = sorted(busy)[0]
        pid = ex.client.run(os.getpid, workers=[victim])[victim]
        killed.update(addr=victim, pid=pid, tasks=len(ex.client.processing()[victim]),
                      running=store_count_running(tmp_path))
        os.kill(pid, signal.SIGKILL)

    killer = threading.Thread(target=kill_a_busy_worker, daemon=True)
    killer.start()
    try:
        r = gaitopt.minimize(PROBLEM, method="random", budget=BUDGET, seed=0, executor=ex, store=store)
        killer.join(timeout=60)
        rows = store.rows()
        deadline = time.monotonic() + 60
        while len(ex.client.nthreads()) < 2 and time.monotonic() < deadline:  # the nanny restarts the worker
            time.sleep(0.2)
        workers_after = ex.client.run(os.getpid)
        simulators = ex.client.run(_cached_simulators)
    finally:
        ex.shutdown()
        store.close()
    assert killed, "the worker was not killed"
    assert killed["tasks"] >= 1 and killed["running"] >= 1  # it died with a simulation in hand
    assert killed["pid"] not in workers_after.values()
    assert len(workers_after) == 2
    assert r.n_walks == BUDGET
    check_rows(rows, reference, BUDGET)
    # Every worker, the restarted one included, holds the model once (built by the warm-up plugin).
    assert set(simulators.values()) == {1}


def store_count_running(directory) -> int:
    """Rows left `running` in a run database (read from another connection)."""
    with RunDatabase.in_directory(directory, readonly=True) as db:
        return db.count("running")


def _cached_simulators() -> int:
    from gaitopt.problem import problem

    return len(problem._SIMULATORS)


def test_a_design_that_kills_every_worker_is_recorded_as_failed(tmp_path):
    """The deadly design runs alone in its batch, so no innocent design shares its dying workers."""
    def deadly(x):
        """x0 > 0.75: SIGKILL the process running it; else a sphere."""
        if x[0] > 0.75:
            os.kill(os.getpid(), signal.SIGKILL)
        return float(np.sum(np.asarray(x) ** 2))

    from gaitopt.optimizers import Evaluator

    problem = FunctionProblem(deadly, [(0.0, 1.0)] * 2)
    with dask.config.set({"distributed.scheduler.allowed-failures": 1}):
        ex = make_executor(scheduler="local:2")
    store = RunDatabase.in_directory(tmp_path)
    try:
        ev = Evaluator(problem, budget=4, executor=ex, store=store)
        ev.evaluate([np.array([0.1, 0.2])])
        ev.evaluate([np.array([0.9, 0.5])])
        ev.evaluate([np.array([0.3, 0.4]), np.array([0.5, 0.6])])
        rows = store.rows()
        nfev = ev.n_evaluations
    finally:
        ex.shutdown()
        store.close()
    assert nfev == 4 == len(rows)
    failed = [row for row in rows if row.status == "failed"]
    assert len(failed) == 1 and failed[0].x[0] > 0.75 and "KilledWorker" in failed[0].error
    ok = [row for row in rows if row.status == "ok"]
    assert len(ok) == 3 and all(row.objective == pytest.approx(float(np.sum(row.x ** 2))) for row in ok)