"""The command line as a user meets it: facts, walks, and one-line errors with exit status 2."""

import json
import math
import subprocess
import sys

import pytest

from conftest import cli_in_process

GAITOPT = [sys.executable, "-m", "gaitopt.cli.main"]


def run(*args, cwd=None):
    """The real command in a subprocess (what a user sees, tracebacks included)."""
    return subprocess.run([*GAITOPT, *args], capture_output=True, text=True, cwd=cwd, timeout=300)


def run_here(capsys, monkeypatch, *args, cwd=None):
    """The same command in this process (fast), exit status and output captured."""
    if cwd is not None:
        monkeypatch.chdir(cwd)
    return cli_in_process(capsys, *args)


def test_model_json_has_the_documented_facts():
    out = run("model", "--json")
    assert out.returncode == 0
    facts = json.loads(out.stdout)
    for key in ("total_mass_kg", "height_mm", "standing_com_height_mm", "toe_joints_per_foot",
                "toe_stiffness_nmm_per_deg", "servo_joints"):
        assert key in facts
    assert facts["toe_joints_per_foot"] == 10 and len(facts["servo_joints"]) == 17
    flat = json.loads(run("model", "--foot", "flat", "--json").stdout)
    assert flat["toe_joints_per_foot"] == 0


def test_walk_json_prints_the_paper_metrics(tmp_path):
    out = run("walk", "--json")
    assert out.returncode == 0
    m = json.loads(out.stdout.strip().splitlines()[-1])
    for key in ("forward_mm", "lateral_mm", "yaw_deg", "com_height_mm", "samples", "completed"):
        assert key in m
    assert m["completed"] is True and m["samples"] == 240
    toml = tmp_path / "gait.toml"
    toml.write_text("x = [" + ", ".join(["0.0"] * 16) + "]\n")
    out = run("walk", "--params", str(toml), "--foot", "flat", "--json")
    assert out.returncode == 0 and json.loads(out.stdout)["completed"] is True


BAD_PARAMS = {
    "missing.json": None,
    "malformed.json": "{not json",
    "malformed.toml": "x = [1, 2",
    "short.json": json.dumps({"x": [0.0] * 15}),
    "nan.json": '{"x": [' + ", ".join(["NaN"] + ["0"] * 15) + "]}",
    "inf.json": '{"x": [' + ", ".join(["Infinity"] + ["0"] * 15) + "]}",
    "text.json": json.dumps({"x": ["a"] + [0.0] * 15}),
    "unknown.json": json.dumps({"x": [0.0] * 16, "speed": 3}),
    "nokey.json": json.dumps({"y": [0.0] * 16}),
    "list.json": json.dumps([0.0] * 16),
}


@pytest.mark.parametrize("name", sorted(BAD_PARAMS))
def test_bad_params_file_is_one_line_exit_2(tmp_path, name, capsys, monkeypatch):
    path = tmp_path / name
    if BAD_PARAMS[name] is not None:
        path.write_text(BAD_PARAMS[name])
    out = run_here(capsys, monkeypatch, "walk", "--params", str(path))
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("gaitopt: error: params") and "Traceback" not in out.stderr


@pytest.mark.parametrize("args,field", [
    (["walk", "--foot", "wooden"], "--foot"),
    (["optimize", "--method", "magic", "--out", "X"], "--method"),
    (["optimize", "--budget", "0", "--out", "X"], "budget"),
    (["optimize", "--budget", "-5", "--out", "X"], "budget"),
    (["optimize", "--budget", "ten", "--out", "X"], "budget"),
    (["optimize", "--workers", "1000", "--out", "X"], "workers"),
    (["optimize", "--workers", "threads:0", "--out", "X"], "workers"),
    (["optimize", "--seed", "-1", "--out", "X"], "seed"),
    (["optimize", "--max-slip", "nan", "--out", "X"], "max-slip"),
    (["verify", "--params", "nope.json"], "params"),
    (["verify"], "source"),
    (["optimize", "--prior-from", "nope.json", "--out", "X"], "prior-from"),
    (["optimize", "--no-prior", "--prior-from", "nope.json", "--out", "X"], "prior-from"),
])
def test_bad_flags_are_one_line_exit_2_and_write_nothing(tmp_path, args, field, capsys, monkeypatch):
    out = run_here(capsys, monkeypatch, *args, cwd=tmp_path)
    assert out.returncode == 2, out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and field in lines[0] and "Traceback" not in out.stderr
    assert not (tmp_path / "X" / "run.db").exists()


BAD_CONFIGS = {
    "unknown key": ("speed = 3\n", "unknown key 'speed'"),
    "unknown nested": ("[sao]\nbatchsize = 3\n", "sao.batchsize"),
    "wrong type": ("budget = \"many\"\n", "budget"),
    "float for int": ("budget = 10.5\n", "budget"),
    "out of range": ("[sao]\nbatch_size = 0\n", "sao.batch_size"),
    "bad choice": ("method = \"magic\"\n", "method"),
    "bad bounds": ("[bounds]\na1 = [3, -3]\n", "bounds.a1"),
    "bad bound name": ("[bounds]\nz9 = [0, 1]\n", "bounds.z9"),
    "nan": ("[simulation]\nfloor_friction = nan\n", "simulation.floor_friction"),
    "timestep": ("[simulation]\ntimestep_s = 0.0007\n", "timestep_s"),
    "malformed": ("budget = = 3\n", "not valid TOML"),
    "error out of range": ("[perturbations]\ntrim_deg = 9\n", "perturbations.trim_deg"),
    "error range reversed": ("[perturbations]\nfriction = [0.9, 0.4]\n", "friction"),
}


@pytest.mark.parametrize("name", sorted(BAD_CONFIGS))
def test_bad_config_is_one_line_exit_2(tmp_path, name, capsys, monkeypatch):
    text, field = BAD_CONFIGS[name]
    cfg = tmp_path / "run.toml"
    cfg.write_text(text)
    out = run_here(capsys, monkeypatch, "optimize", "--config", str(cfg), "--out", str(tmp_path / "X"))
    assert out.returncode == 2, out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and field in lines[0], lines
    assert not (tmp_path / "X" / "run.db").exists()


def test_prior_from_centres_every_methods_prior_designs_on_the_given_gait(tmp_path, capsys, monkeypatch):
    """`--prior-from`: the first design walked is the file's gait clipped into the bounds, as it is
    (not made sole-flat, as the other prior designs are); the run's config keeps it, a resume with
    another is refused."""
    import numpy as np

    from gaitopt.config import RunConfig
    from gaitopt.gait.functions import PARAMETER_NAMES
    from gaitopt.gait.space import PAPER_SPACE
    from gaitopt.params_io import save_params
    from gaitopt.problem.defaults import DEFAULT_GAIT
    from gaitopt.storage import RunDatabase

    x = np.array(DEFAULT_GAIT, dtype=float)
    x[PARAMETER_NAMES.index("b3")] += 5.0
    x[PARAMETER_NAMES.index("a1")] = 90.0  # far outside the bounds: clipped
    save_params(tmp_path / "fit.json", x)
    args = ["optimize", "--objective", "paper", "--method", "random", "--budget", "2", "--workers", "serial",
            "--no-verify", "--no-report", "--out", str(tmp_path / "run")]
    out = run_here(capsys, monkeypatch, *args, "--prior-from", str(tmp_path / "fit.json"))
    assert out.returncode == 0, out.stderr
    assert "1 of 16 values lie outside the bounds and are clipped: a1 90.0 ->" in out.stderr
    problem = RunConfig(objective="paper", gait=PAPER_SPACE, prior_centre=tuple(x)).problem("search")
    expected = problem.prior_centre()
    assert not np.allclose(problem.prior_designs(expected[None, :])[0], expected)  # the sole-flat map would move it
    assert expected[0] == problem.upper[0] and expected[1:].tolist() == x[1:].tolist()
    with RunDatabase.in_directory(tmp_path / "run") as store:
        first = min(store.rows(), key=lambda r: r.seq)
    assert np.allclose(first.x, expected, atol=1e-9)
    other = x.copy()
    other[PARAMETER_NAMES.index("b3")] += 1.0
    save_params(tmp_path / "other.json", other)
    out = run_here(capsys, monkeypatch, *args, "--prior-from", str(tmp_path / "other.json"))
    assert out.returncode == 2 and "prior_centre" in out.stderr


def test_fields_added_later_stay_out_of_a_run_identity_at_their_old_value():
    """A run stored before `prior_centre`, `sao.local_choice`, `sao.local_spacing`, `sao.refit_every`
    and the surrogate's minibatch fields existed resumes: at the values that reproduce it they are not
    part of the identity; at any other they are."""
    from dataclasses import replace

    from gaitopt.config import RunConfig
    from gaitopt.gait.space import PAPER_SPACE

    default = RunConfig().identity()
    assert "prior_centre" not in default and "local_choice" not in default["sao"]
    assert "refit_every" not in default["sao"] and "minibatch" not in default["sao"]["surrogate"]
    assert "local_spacing" not in default["sao"]
    assert "minibatch_at_first_fit" not in default["sao"]["surrogate"]
    sao = RunConfig().sao
    lean = replace(sao, local_choice="thompson", local_spacing=1.0, refit_every=8,
                   surrogate=replace(sao.surrogate, minibatch=32, minibatch_at_first_fit=False))
    other = RunConfig(gait=PAPER_SPACE, prior_centre=(1.0,) * 16, sao=lean).identity()
    assert other["prior_centre"] == [1.0] * 16 and other["sao"]["local_choice"] == "thompson"
    assert other["sao"]["refit_every"] == 8 and other["sao"]["surrogate"]["minibatch"] == 32
    assert other["sao"]["local_spacing"] == 1.0
    assert other["sao"]["surrogate"]["minibatch_at_first_fit"] is False


def test_errors_reach_the_user_as_one_line_without_traceback(tmp_path):
    """Through the real console entry point: argparse errors and InputErrors alike."""
    bad = tmp_path / "bad.json"
    bad.write_text("{")
    for args in (["walk", "--params", str(bad)], ["walk", "--foot", "wooden"]):
        out = run(*args)
        assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1 and "Traceback" not in out.stderr


def test_out_dir_that_is_a_file_or_cannot_be_created_is_refused(tmp_path):
    f = tmp_path / "file"
    f.write_text("")
    out = run("optimize", "--budget", "2", "--out", str(f))
    assert out.returncode == 2 and "out:" in out.stderr and len(out.stderr.strip().splitlines()) == 1
    # /proc refuses new directories even to root: the same path as a read-only or full disk.
    out = run("optimize", "--budget", "2", "--out", "/proc/gaitopt-test/run")
    assert out.returncode == 2 and "out: cannot create" in out.stderr


def test_a_refused_resume_names_each_field_that_differs_with_both_values():
    from gaitopt.config import RunConfig, identity_differences, load_config

    now = RunConfig().identity()
    # A run stored before skipped_walks became "share": its identity leaves the field out (its old value).
    before = load_config(None, {"robust.skipped_walks": "nominal"}).identity()
    assert identity_differences(before, now) == ["robust.skipped_walks: 'nominal' stored, 'share' now"]
    flat = load_config(None, {"foot": "flat", "robust.chance": 0.9}).identity()
    assert identity_differences(now, flat) == ["foot: 'toed' stored, 'flat' now", "robust.chance: 0.8 stored, 0.9 now"]
    assert identity_differences(now, now) == []


def test_the_progress_bar_says_how_close_the_best_is_while_none_is_feasible():
    from gaitopt.cli.commands import progress_text
    from gaitopt.optimizers.evaluator import Progress

    base = dict(n_evaluations=3, n_walks=40, budget_walks=600, best_objective=-100.0)
    assert progress_text(Progress(**base, best_forward_mm=174.5, best_feasible=True, best_walks=16,
                                  best_walks_feasible_share=0.875)) == "best feasible Z_f 174.5 mm"
    assert progress_text(Progress(**base, best_forward_mm=math.nan, best_feasible=False, best_walks=16,
                                  best_walks_feasible_share=0.75)) == \
        "no feasible gait yet (the best so far held 12 of its 16 walks)"
    assert progress_text(Progress(**base, best_forward_mm=math.nan, best_feasible=False)) == "no feasible gait yet"


def test_example_config_holds_every_option_at_its_default():
    from pathlib import Path

    from gaitopt.config import RunConfig, load_config, to_dict
    from gaitopt.gait.space import PAPER_SPACE

    import tomllib

    example = Path(__file__).parents[1] / "configs" / "example.toml"
    assert to_dict(load_config(example)) == to_dict(RunConfig())

    def keys(d, prefix=""):
        return {f"{prefix}{k}" for k in d} | {x for k, v in d.items() if isinstance(v, dict) for x in keys(v, f"{prefix}{k}.")}

    # Every option of either space: the walk engine's (the default) and Eq. 1's, each at its off value.
    every = keys(to_dict(RunConfig())) | keys(to_dict(RunConfig(gait=PAPER_SPACE)))
    assert keys(tomllib.loads(example.read_text())) == every


def test_the_gyro_config_is_the_default_with_the_gyro_and_the_rule_it_was_measured_under():
    from pathlib import Path

    from gaitopt.config import load_config

    gyro = load_config(Path(__file__).parents[1] / "configs" / "gyro.toml")
    assert gyro.identity() == load_config(None, {"gait.stabilizer": "gyro", "robust.skipped_walks": "nominal"}).identity()
    assert gyro.problem("search").skipped_walks == "nominal" and gyro.gait.stabilizer == "gyro"


def test_config_file_sets_the_error_a_gait_is_judged_under_only_when_it_has_the_table(tmp_path):
    """`--config` with a `[perturbations]` table judges a gait under that error (a calibrated robot's trims);
    one without it changes the physics and leaves the error the run's own."""
    from argparse import Namespace

    from gaitopt.cli.common import load_gait

    calibrated, physics = tmp_path / "calibrated.toml", tmp_path / "physics.toml"
    calibrated.write_text("[perturbations]\ntrim_deg = 0.5\n")
    physics.write_text("[simulation]\ntimestep_s = 0.0005\n")
    args = dict(run_dir=None, params=None, frames=None, foot=None, servo=None, space=None)
    _, problem, _ = load_gait(Namespace(**args, config=str(calibrated)))
    assert problem.perturbation_ranges.trim_deg == 0.5 and "trim_deg 0.5" in problem.describe()
    _, problem, _ = load_gait(Namespace(**args, config=str(physics)))
    assert problem.perturbation_ranges.trim_deg == 1.0 and problem.settings.timestep_s == 0.0005
    assert "perturbations" not in problem.describe()


def _refuse_walks(monkeypatch):
    """A walk simulated from here on fails the test: the error must come before any."""
    from gaitopt.simulation import WalkSimulator

    def refuse(*args, **kwargs):
        raise AssertionError("a walk was simulated before the output path was checked")

    monkeypatch.setattr(WalkSimulator, "walk", refuse)
    monkeypatch.setattr(WalkSimulator, "simulate", refuse)


@pytest.mark.parametrize("args,field", [
    (["log", "-o", "/proc/x.rrd"], "output"),           # was rerun's RuntimeError after the walk, exit 1
    (["model", "--write-urdf", "/proc/nope"], "write-urdf"),  # was FileNotFoundError
    (["model", "--write-mjcf", "/proc/nope"], "write-mjcf"),
    (["log", "-o", "FILE/x.rrd"], "output"),            # its folder is a regular file
    (["model", "--write-urdf", "FILE/urdf"], "write-urdf"),
    (["video", "-o", "/proc/x.mp4"], "output"),
])
def test_unwritable_output_path_is_one_line_exit_2_before_any_walk(tmp_path, args, field, capsys, monkeypatch):
    (tmp_path / "FILE").write_text("")
    _refuse_walks(monkeypatch)
    out = run_here(capsys, monkeypatch, *args, cwd=tmp_path)
    assert out.returncode == 2, out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"gaitopt: error: {field}: ") and "Traceback" not in out.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["FILE"]  # nothing written, the probe removed


def test_a_reader_that_goes_away_ends_the_command_quietly():
    """`gaitopt model | head`: stdout's reader is gone before the command writes; the command stops with
    128 + SIGPIPE and no traceback (it printed a BrokenPipeError traceback before)."""
    import os
    import subprocess
    import sys

    read_end, write_end = os.pipe()
    os.close(read_end)  # the reader is gone before the first byte: every write fails
    try:
        out = subprocess.run([sys.executable, "-m", "gaitopt.cli.main", "model"], stdout=write_end,
                             stderr=subprocess.PIPE, text=True, timeout=300)
    finally:
        os.close(write_end)
    assert out.returncode == 141 and "Traceback" not in out.stderr and out.stderr == ""
