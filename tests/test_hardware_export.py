"""Export to KRS servo units: robot file, conversions, frames, files, CLI, and the 20 ms replay."""

import json

import numpy as np
import pytest

from gaitopt.cli.main import main
from gaitopt.errors import InputError
from gaitopt.gait.functions import LEG_COMMAND_NAMES, WALK_S, leg_commands
from gaitopt.hardware import krs
from gaitopt.params_io import save_params
from gaitopt.problem import DEFAULT_GAIT
from gaitopt.robot import robot_params, servo_joint_names
from gaitopt.robot.mjcf import fixed_pose_deg
from gaitopt.verify import DT_TOLERANCE


def simulate_reference_and_replay(x, hold_deg):
    """Every simulator call of this file. The metrics (a dict: forward_mm, lateral_mm, yaw_deg, ...)
    of the walk of design x as the simulator commands it, and of the same walk with the actuator
    targets replaced by `hold_deg(t)` (deg, (len(t), 17) in servo_joint_names() order = actuator
    order) at the start time t (s) of every physics step."""
    from gaitopt.simulation import SimSettings, WalkSimulator, walk_metrics

    sim = WalkSimulator("toed", SimSettings(command_period_s=0.02))
    ctrl = sim.controls(x)
    t = np.arange(len(ctrl)) * (WALK_S / len(ctrl))
    replay_ctrl = np.radians(hold_deg(t))
    assert replay_ctrl.shape == ctrl.shape
    return walk_metrics(sim.simulate(ctrl)), walk_metrics(sim.simulate(replay_ctrl))


# ---------------------------------------------------------------- units


def test_krs_units_span_plus_minus_135_deg_over_3500_11500():
    assert krs.deg_to_units(0.0) == 7500
    assert krs.deg_to_units(135.0) == 11500
    assert krs.deg_to_units(-135.0) == 3500
    assert krs.UNITS_PER_DEG == pytest.approx(29.6296, abs=1e-4)
    assert krs.deg_to_units(10.0) == 7500 + 296
    assert krs.units_to_deg(krs.deg_to_units(37.25)) == pytest.approx(37.25, abs=0.5 / krs.UNITS_PER_DEG)


def test_direction_and_trim_map_joint_to_servo_and_back():
    servo = krs.ServoMap("right_knee_pitch", "right", 8, direction=-1, trim_deg=2.0)
    joint = np.array([-5.0, 0.0, 30.0, 90.0])
    units = servo.units(joint)
    np.testing.assert_array_equal(units, krs.deg_to_units(-joint + 2.0))
    assert units[2] < 7500  # a flexed knee turns this servo the negative way
    np.testing.assert_allclose(servo.joint_deg(units), joint, atol=0.5 / krs.UNITS_PER_DEG)


# ---------------------------------------------------------------- robot file


def test_packaged_robot_file_maps_every_joint_to_one_servo():
    robot = krs.load_robot()
    assert robot.joints == servo_joint_names()
    assert robot.buses == ("left", "right")
    keys = [(s.bus, s.id) for s in robot.servos]
    assert len(set(keys)) == len(keys) == 17
    # The KHR-3HV ID table the file cites: legs 6..10 and arms 1, 2, 4 on each side, head 0 on the left line.
    ids = {s.joint: (s.bus, s.id) for s in robot.servos}
    assert ids["head_yaw"] == ("left", 0)
    assert [ids[f"left_{j}"] for j in ("hip_roll", "hip_pitch", "knee_pitch", "ankle_pitch", "ankle_roll")] == \
        [("left", i) for i in (6, 7, 8, 9, 10)]
    assert [ids[f"right_{j}"] for j in ("shoulder_pitch", "shoulder_roll", "elbow_pitch")] == \
        [("right", i) for i in (1, 2, 4)]
    ranges = robot_params("toed").joint_range_deg
    for s in robot.servos:
        kind = s.joint.removeprefix("left_").removeprefix("right_")
        lo, hi = ranges[kind]
        assert (s.min_deg, s.max_deg) == (max(lo, -135.0), min(hi, 135.0)), s.joint


def test_a_user_file_with_only_trims_overrides_the_default(tmp_path):
    path = tmp_path / "trims.toml"
    path.write_text('[servo.left_knee_pitch]\ntrim_deg = 1.5\n\n[servo.head_yaw]\ndirection = -1\n')
    robot = krs.load_robot(path)
    default = krs.load_robot()
    assert robot.servo("left_knee_pitch").trim_deg == 1.5
    assert robot.servo("head_yaw").direction == -1
    assert robot.servo("left_knee_pitch").id == default.servo("left_knee_pitch").id
    assert robot.servo("right_hip_pitch") == default.servo("right_hip_pitch")


@pytest.mark.parametrize("text, words", [
    ('[servo.left_big_toe]\nid = 3\n', ["servo.left_big_toe", "not a joint"]),
    ('[servo.left_knee_pitch]\nid = 40\n', ["servo.left_knee_pitch.id", "0..31"]),
    ('[servo.left_knee_pitch]\nid = 7\n', ["already used by left_hip_pitch"]),
    ('[servo.left_knee_pitch]\ndirection = 2\n', ["direction", "1 or -1"]),
    ('[servo.left_knee_pitch]\ntrim_deg = 45\n', ["trim_deg", "-30..30"]),
    ('[servo.left_knee_pitch]\nmax_deg = 150\n', ["max_deg", "-135..135"]),
    ('[servo.left_knee_pitch]\nbus = "middle"\n', ["bus", "left, right"]),
    ('[servo.left_knee_pitch]\nspeed = 3\n', ["unknown key servo.left_knee_pitch.speed"]),
    ('[robot\n', ["not valid TOML"]),
])
def test_bad_robot_files_give_one_line_naming_the_field(tmp_path, text, words):
    path = tmp_path / "robot.toml"
    path.write_text(text)
    with pytest.raises(InputError) as err:
        krs.load_robot(path)
    message = str(err.value)
    assert "\n" not in message
    for word in words:
        assert word in message


# ---------------------------------------------------------------- frames


def test_walk_frames_hold_the_gait_at_the_middle_of_each_period():
    robot = krs.load_robot()
    frames = krs.walk_frames(DEFAULT_GAIT, robot)
    assert frames.n_frames == 241 and frames.period_s == 0.02
    np.testing.assert_allclose(frames.time_s, np.arange(241) * 0.02)
    assert frames.joints == servo_joint_names()
    legs = leg_commands(DEFAULT_GAIT, frames.time_s + 0.01)
    for i, name in enumerate(LEG_COMMAND_NAMES):
        np.testing.assert_allclose(frames.deg[:, frames.joints.index(name)], legs[:, i], atol=1e-12)
    for name, angle in fixed_pose_deg(robot_params("toed")).items():
        assert (frames.deg[:, frames.joints.index(name)] == angle).all()
    for j, joint in enumerate(frames.joints):
        np.testing.assert_array_equal(frames.units[:, j], robot.servo(joint).units(frames.deg[:, j]))
    start = krs.walk_frames(DEFAULT_GAIT, robot, period_s=0.01, sample="start")
    assert start.n_frames == 481
    np.testing.assert_allclose(start.deg[:, :10], leg_commands(DEFAULT_GAIT, start.time_s), atol=1e-12)


def test_a_position_outside_the_limits_names_the_servo_and_the_frame(tmp_path):
    path = tmp_path / "narrow.toml"
    path.write_text("[servo.right_knee_pitch]\nmax_deg = 25.0\n")
    robot = krs.load_robot(path)
    legs = leg_commands(DEFAULT_GAIT, np.arange(241) * 0.02 + 0.01)
    first = int(np.argmax(legs[:, LEG_COMMAND_NAMES.index("right_knee_pitch")] > 25.0))
    with pytest.raises(InputError) as err:
        krs.walk_frames(DEFAULT_GAIT, robot)
    message = str(err.value)
    assert message.startswith(f"frame {first} (t = {first * 0.02:.3f} s): right_knee_pitch (bus right, ID 8)")
    assert "outside its limits -5..25 deg" in message


def test_a_trim_that_pushes_a_servo_past_its_range_is_an_error_not_a_clip(tmp_path):
    path = tmp_path / "trim.toml"
    path.write_text("[servo.left_elbow_pitch]\ntrim_deg = 30.0\nmax_deg = 135.0\n")
    robot = krs.load_robot(path)
    deg = np.full((3, 1), 110.0)
    with pytest.raises(InputError, match=r"frame 0 .*left_elbow_pitch .* outside the servo's range 3500..11500"):
        krs.frames_from_deg(deg, np.arange(3) * 0.02, robot, ["left_elbow_pitch"], 0.02)


def test_speed_warnings_name_the_servos_asked_to_outrun_the_no_load_speed():
    robot = krs.load_robot()
    t = np.arange(6) * 0.02
    deg = np.zeros((6, 2))
    deg[3:, 0] = 10.0  # 10 deg in one 20 ms frame: 500 deg/s, above the servo's 429 deg/s
    deg[:, 1] = np.arange(6) * 8.0  # 8 deg per frame: 400 deg/s, below it
    frames = krs.frames_from_deg(deg, t, robot, ["left_knee_pitch", "right_knee_pitch"], 0.02)
    warnings = krs.speed_warnings(frames)
    assert len(warnings) == 1
    assert warnings[0].startswith("left_knee_pitch (bus left, ID 8) is asked for up to 500 deg/s")
    assert "frame 3 (t = 0.060 s)" in warnings[0]
    walk = krs.walk_frames(DEFAULT_GAIT, robot)
    speed = np.abs(np.diff(walk.deg, axis=0)).max(axis=0) / 0.02
    too_fast = {walk.joints[j] for j in np.flatnonzero(speed > krs.MAX_SERVO_SPEED_DEG_S)}
    assert {w.split(" ")[0] for w in krs.speed_warnings(walk)} == too_fast


@pytest.mark.parametrize("fmt", ["csv", "json"])
def test_frames_files_round_trip(tmp_path, fmt):
    frames = krs.walk_frames(DEFAULT_GAIT, period_s=0.03)
    path = krs.write_frames(tmp_path / f"walk.{fmt}", frames)
    back = krs.read_frames(path)
    assert back.servos == frames.servos
    assert back.period_s == pytest.approx(0.03)
    np.testing.assert_array_equal(back.units, frames.units)
    np.testing.assert_allclose(back.deg, frames.deg, atol=1e-4)
    if fmt == "json":
        data = json.loads(path.read_text())
        assert data["format"] == "gaitopt-krs-frames" and data["servos"][0] == {"joint": "left_hip_roll", "bus": "left", "id": 6}


def test_malformed_frames_files_are_refused(tmp_path):
    good = krs.frames_to_csv(krs.walk_frames(DEFAULT_GAIT)).splitlines()
    cases = {
        "header": ["frame,time,joint,bus,id,units,deg"] + good[1:],
        "missing servo": good[:30] + good[31:],
        "range": good[:1] + [good[1].replace(",7500,", ",12000,")] + good[2:],
        "gap in time": good[:18] + [r.replace("0.020", "0.025") for r in good[18:35]] + good[35:],
    }
    for name, lines in cases.items():
        path = tmp_path / f"{name}.csv"
        path.write_text("\n".join(lines) + "\n")
        with pytest.raises(InputError) as err:
            krs.read_frames(path)
        assert "\n" not in str(err.value), name


# ---------------------------------------------------------------- CLI


def test_cli_export_from_a_run_directory_and_from_a_params_file(tmp_path, capsys):
    run = tmp_path / "run"
    run.mkdir()
    save_params(run / "best.json", DEFAULT_GAIT, foot="flat")
    assert main(["export", str(run), "-o", str(tmp_path / "walk.json")]) == 0
    frames = krs.read_frames(tmp_path / "walk.json")
    assert json.loads((tmp_path / "walk.json").read_text())["foot"] == "flat"
    params = tmp_path / "gait.json"
    save_params(params, DEFAULT_GAIT)
    assert main(["export", "--params", str(params), "--period-ms", "20", "-o", str(tmp_path / "walk.csv")]) == 0
    np.testing.assert_array_equal(krs.read_frames(tmp_path / "walk.csv").units, frames.units)
    assert "241 frames every 20 ms" in capsys.readouterr().out


@pytest.mark.parametrize("argv, words", [
    (["export", "-o", "x.csv"], ["params:", "RUN_DIR"]),
    (["export", "RUN", "-o", "x.csv"], ["run_dir:", "no best.json"]),
    (["export", "--params", "GAIT", "--period-ms", "0", "-o", "x.csv"], ["period-ms = 0", "2..100 ms"]),
    (["export", "--params", "GAIT", "--period-ms", "fast", "-o", "x.csv"], ["period-ms: 'fast' is not a number"]),
    (["export", "--params", "GAIT", "--robot", "NOFILE", "-o", "x.csv"], ["robot: file", "does not exist"]),
])
def test_cli_export_bad_input_is_one_line_exit_2(tmp_path, capsys, argv, words):
    (tmp_path / "RUN").mkdir()
    save_params(tmp_path / "GAIT.json", DEFAULT_GAIT)
    fix = {"RUN": str(tmp_path / "RUN"), "GAIT": str(tmp_path / "GAIT.json"), "NOFILE": str(tmp_path / "none.toml"),
           "x.csv": str(tmp_path / "x.csv")}
    assert main([fix.get(a, a) for a in argv]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and err.startswith("gaitopt: error: ")
    for word in words:
        assert word in err
    assert not (tmp_path / "x.csv").exists()


# ---------------------------------------------------------------- replay at the servo rate


def test_exported_frames_replayed_as_a_hold_reproduce_the_walk():
    """What the real servos will do: hold each 20 ms frame (rounded to KRS units, through the robot
    file's directions and trims and back) until the next one. A walk simulated with the same 20 ms
    hold (SimSettings.command_period_s = 0.02) is what the replay reproduces, within the verify
    tolerances. (Against the default continuous command the 20 ms hold walks 7 mm shorter:
    docs/real-robot.md.)"""
    period_s = 0.020
    robot = krs.load_robot()
    frames = krs.walk_frames(DEFAULT_GAIT, robot, period_s=period_s)
    assert frames.joints == servo_joint_names()
    reference, replay = simulate_reference_and_replay(DEFAULT_GAIT, lambda t: frames.hold(t, robot))
    assert reference["completed"] and replay["completed"]
    assert reference["forward_mm"] > 20.0  # a walk, not a stand
    for key, tolerance in DT_TOLERANCE.items():
        assert abs(replay[key] - reference[key]) <= tolerance, (key, replay[key], reference[key])
