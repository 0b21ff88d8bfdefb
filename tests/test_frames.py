"""Joint frames as a gait source (gait.frames, issue 22 item 2): load, walk, verify, report, export.

The first part needs no placo (a small hand-made frames file); the last walks a frames file
written by `gaitopt zmp -o` and skips without placo.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from gaitopt.cli.main import main
from gaitopt.errors import InputError
from gaitopt.gait.frames import FrameGait, load_frames
from gaitopt.gait.functions import LEG_COMMAND_NAMES

FRAME_S = 0.02
START_S = 0.3


def _crouch_frames(n: int = 60) -> np.ndarray:
    """Legs in a crouch with a small sway of the knees and ankles, (n, 10) deg: stands, moves every frame."""
    t = np.arange(n) * FRAME_S
    rows = np.zeros((n, len(LEG_COMMAND_NAMES)))
    for side in ("left", "right"):
        sway = 3.0 * np.sin(2 * np.pi * t / 1.2)
        rows[:, LEG_COMMAND_NAMES.index(f"{side}_hip_pitch")] = 15.0 + sway
        rows[:, LEG_COMMAND_NAMES.index(f"{side}_knee_pitch")] = 30.0 + 2 * sway
        rows[:, LEG_COMMAND_NAMES.index(f"{side}_ankle_pitch")] = 15.0 + sway
    return rows


def _write(path, **over) -> str:
    rows = _crouch_frames()
    data = {"joint_names": list(LEG_COMMAND_NAMES), "frame_s": FRAME_S,
            "times_s": [START_S + k * FRAME_S for k in range(len(rows))], "joints_deg": rows.tolist(), "foot": "toed"}
    data.update(over)
    path.write_text(json.dumps(data))
    return str(path)


@pytest.fixture
def frames_file(tmp_path):
    return _write(tmp_path / "frames.json")


def test_frames_time_line_crouches_plays_the_frames_and_returns_home(frames_file):
    gait = load_frames(frames_file)
    rows = _crouch_frames()
    legs = gait.leg_commands_deg(np.zeros(0), START_S + np.arange(len(rows)) * FRAME_S)
    np.testing.assert_allclose(legs, rows, atol=1e-9)  # the frames at their own times
    ends = gait.leg_commands_deg(np.zeros(0), np.array([0.0, gait.end_s + 0.3, 4.8]))
    assert np.abs(ends).max() < 1e-9  # home (straight legs) before and after
    fixed = {"head_yaw": 7.0}
    assert gait.joint_commands_deg(np.zeros(0), np.array([1.0]), 0.1, ("head_yaw",), fixed)[0, 0] == 7.0
    assert gait.dim == 0 and gait == load_frames(frames_file) and hash(gait) == hash(load_frames(frames_file))


def test_held_commands_take_each_frame_at_the_start_of_its_period(frames_file):
    from gaitopt.simulation import WalkSimulator
    from gaitopt.simulation.settings import SimSettings

    gait = load_frames(frames_file)
    sim = WalkSimulator("toed", SimSettings(command_period_s=FRAME_S), space=gait)
    ctrl = np.degrees(sim.controls(np.zeros(0)))[:, sim.index.leg_actuators]
    t = sim.step_times() - sim.params.servo.delay_s
    k = np.floor(t / FRAME_S + 1e-9).astype(int) - round(START_S / FRAME_S)
    inside = (k >= 0) & (k < gait.n_frames)
    np.testing.assert_allclose(ctrl[inside], _crouch_frames()[k[inside]], atol=1e-9)


@pytest.mark.parametrize("change, field", [
    ({"joint_names": ["left_hip_roll", "left_tail"] + list(LEG_COMMAND_NAMES[2:])}, "joint_names"),
    ({"joint_names": list(LEG_COMMAND_NAMES[:-1])}, "joint_names"),
    ({"frame_s": 0.0}, "frame_s"),
    ({"times_s": [START_S + k * FRAME_S * (1.5 if k == 7 else 1.0) for k in range(60)]}, "times_s"),
    ({"joints_deg": [[None] * 10] + _crouch_frames().tolist()[1:]}, "joints_deg"),
    ({"joints_deg": [[float("nan")] * 10] * 60}, "joints_deg"),
])
def test_bad_frames_are_one_line_errors_naming_the_field(tmp_path, capsys, change, field):
    path = _write(tmp_path / "bad.json", **change)
    assert main(["walk", "--frames", path]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith(f"gaitopt: error: {field}"), err
    with pytest.raises(InputError, match=field):
        load_frames(path)


def test_missing_frames_file_and_two_sources_are_one_line_errors(tmp_path, frames_file, capsys):
    assert main(["walk", "--frames", str(tmp_path / "none.json")]) == 2
    assert "frames: file" in capsys.readouterr().err
    assert main(["walk", "--frames", frames_file, "--params", frames_file]) == 2
    assert "source:" in capsys.readouterr().err


def test_hand_made_frames_walk_and_verify_without_placo(frames_file, capsys, monkeypatch):
    """A walk of the frames file is the walk of its FrameGait; verify runs the same checks on it, the
    design-noise factor included (on the commands). 1 + 3 + 2 + 2 walks."""
    import gaitopt.verify as verify

    assert main(["walk", "--frames", frames_file, "--json"]) == 0
    walked = json.loads(capsys.readouterr().out)
    assert walked["samples"] == 240 and abs(walked["forward_mm"]) < 10.0
    assert "gait source joint frames of frames.json" in walked["settings"]
    monkeypatch.setattr(verify, "PUSH_FORCES_N", (1.0,))
    assert main(["verify", "--frames", frames_file, "--draws", "2", "--factor-draws", "0", "--json"]) == 0
    v = json.loads(capsys.readouterr().out)
    assert v["nominal"]["forward_mm"] == pytest.approx(walked["forward_mm"], abs=1e-9)
    assert v["x"] == [] and "design" in v["by_factor"] and "trim" in v["by_factor"]
    assert v["draws"] == 2 and v["settings"] == walked["settings"]
    stored = json.loads(Path(frames_file).with_name("frames.verify.json").read_text())
    assert len(stored["perturbed"]) == 2 and stored["gait"] == v["gait"]


def test_export_of_frames_round_trips_within_one_krs_unit(frames_file, tmp_path, capsys):
    from gaitopt.hardware import krs

    out = tmp_path / "walk.json"
    assert main(["export", "--frames", frames_file, "-o", str(out)]) == 0
    capsys.readouterr()
    frames = krs.read_frames(out)
    assert frames.period_s == pytest.approx(FRAME_S) and frames.sample == "start"
    robot = krs.load_robot()
    rows = _crouch_frames()
    k0 = round(START_S / FRAME_S)
    for j, name in enumerate(LEG_COMMAND_NAMES):
        col = frames.joints.index(name)
        sent = robot.servo(name).joint_deg(frames.units[k0 : k0 + len(rows), col])
        assert np.abs(sent - rows[:, j]).max() <= 1.0 / krs.UNITS_PER_DEG, name
    # the limit table stands: a frame beyond a joint's limit is refused, nothing written
    far = _crouch_frames()
    far[10, LEG_COMMAND_NAMES.index("left_knee_pitch")] = -60.0
    bad = _write(tmp_path / "far.json", joints_deg=far.tolist())
    assert main(["export", "--frames", bad, "-o", str(tmp_path / "far_out.json")]) == 2
    assert "left_knee_pitch" in capsys.readouterr().err and not (tmp_path / "far_out.json").exists()


def test_frames_report_page_is_titled_with_the_source(frames_file, tmp_path, capsys):
    out = tmp_path / "report"
    assert main(["report", "--frames", frames_file, "--no-video", "-o", str(out)]) == 0
    page = (out / "index.html").read_text()
    assert "joint frames in" in page and "Joint frames" in page and "fig_cop" in page
    assert "fig5_convergence" not in page  # no run, no convergence


# --- a frames file written by `gaitopt zmp -o`: needs placo -----------------------------------------

@pytest.fixture(scope="module")
def zmp_out(tmp_path_factory):
    pytest.importorskip("placo", reason="placo (the `zmp` extra) not installed")
    import contextlib
    import io

    out = tmp_path_factory.mktemp("zmp")
    buffer = io.StringIO()
    with contextlib.redirect_stdout(buffer):
        assert main(["zmp", "--json", "-o", str(out)]) == 0
    return out, json.loads(buffer.getvalue().strip().splitlines()[-1])


def test_zmp_frames_walk_as_the_plan_walks(zmp_out, capsys):
    out, result = zmp_out
    assert main(["walk", "--frames", str(out / "zmp_walk.json"), "--json"]) == 0
    walked = json.loads(capsys.readouterr().out)
    planned = result["walk"]
    for key in ("samples", "steps", "forward_mm", "lateral_mm", "yaw_deg", "com_height_mm", "slip_mm",
                "cost_of_transport"):
        assert walked[key] == pytest.approx(planned[key], abs=1e-9), key
    gait = load_frames(out / "zmp_walk.json")
    assert isinstance(gait, FrameGait) and gait.cycle == pytest.approx(1.2) and gait.foot == "toed"


def test_design_noise_reaches_frames_as_the_command_error_it_makes_on_an_eq1_gait(toed_sim):
    """+-0.5 deg on Eq. 1's coefficients changes an Eq. 1 gait's commands by design_error (the commands are
    affine in the coefficients), and a frames gait takes exactly that error on its leg commands, nothing else."""
    from gaitopt.gait.frames import FrameGait
    from gaitopt.gait.functions import design_error
    from gaitopt.problem.defaults import DEFAULT_GAIT

    noise = np.random.default_rng(3).uniform(-0.5, 0.5, 16)
    t = toed_sim.step_times()
    eq1 = toed_sim.controls(DEFAULT_GAIT + noise) - toed_sim.controls(DEFAULT_GAIT)
    legs = [toed_sim._actuator_names.index(n) for n in LEG_COMMAND_NAMES]
    error = np.radians(design_error(noise, t))
    assert np.abs(eq1[:, legs] - error).max() < 1e-12 and np.abs(error).max() > np.radians(0.5)
    rows = _crouch_frames()
    gait = FrameGait(LEG_COMMAND_NAMES, FRAME_S, rows, start_s=START_S)
    moved = toed_sim.controls(np.zeros(0), space=gait, design_noise_deg=noise) - toed_sim.controls(np.zeros(0), space=gait)
    assert np.abs(moved[:, legs] - error).max() < 1e-12
    others = [k for k in range(moved.shape[1]) if k not in legs]
    assert not moved[:, others].any()
