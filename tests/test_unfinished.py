"""benchmarks/unfinished.py: a run database carried to the next session comes back whole, written
while its run was still open, and a restore never replaces a database that holds more."""

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from gaitopt.storage.rundb import RunDatabase

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "unfinished.py"


@pytest.fixture
def unfinished(tmp_path, monkeypatch):
    spec = importlib.util.spec_from_file_location("unfinished", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    monkeypatch.setattr(module, "ROOT", tmp_path)
    monkeypatch.setattr(module, "CARRIED", tmp_path / "benchmarks" / "results" / "unfinished")
    return module


def finished(db, k):
    db.finish(db.insert_running(np.full(7, float(k))), {"status": "ok", "objective": -k, "penalty": 0.0,
                                                        "feasible": True, "forward_mm": float(k), "wall_s": 0.5})


def test_a_live_run_is_carried_whole_and_a_newer_one_is_kept(tmp_path, unfinished):
    run_dir = tmp_path / "runs" / "bench" / "zmp-b9600-s0"
    run_dir.mkdir(parents=True)
    with RunDatabase.in_directory(run_dir) as db:  # still open: its last rows are in the WAL, not the file
        for k in range(3):
            finished(db, k)
        db.insert_running(np.full(7, 9.0))  # in flight when the session stops
        db.save_state("sao", b"round 3")
        copy = unfinished.save(run_dir)
        assert (run_dir / "run.db-wal").exists()
    assert copy.name == "runs+bench+zmp-b9600-s0.db.gz"
    assert unfinished.run_dir_of(copy) == run_dir

    for path in run_dir.iterdir():  # the next session's checkout has no runs/
        path.unlink()
    run_dir.rmdir()
    assert unfinished.restore(copy).startswith("restored")
    with RunDatabase.in_directory(run_dir, readonly=True) as db:
        assert [r.status for r in db.rows()] == ["ok", "ok", "ok", "running"]
        assert [r.objective for r in db.rows("ok")] == [0.0, -1.0, -2.0]
        assert db.load_state("sao") == b"round 3"

    with RunDatabase.in_directory(run_dir) as db:  # the resumed run goes on
        finished(db, 3)
    assert unfinished.restore(copy).startswith("kept")
    with RunDatabase.in_directory(run_dir, readonly=True) as db:
        assert db.count() == 5


def test_a_directory_outside_the_checkout_is_refused(tmp_path, unfinished, capsys):
    with pytest.raises(SystemExit, match="run_dirs: .* is outside the checkout"):
        unfinished.main(["save", str(tmp_path.parent)])
