"""Nothing unsafe reaches a servo: export and play check frames against one table of limits.

Frames files are written by `gaitopt export` and then edited by hand, as a user would: a position
beyond a joint's limit, a jump the servo cannot follow, a column on another servo's ID, a robot
file whose trim or direction makes an exported file unsafe. Each is refused before anything is
sent, in the dry run and with a port (pyserial's loop:// with simulated servos, and a
pseudo-terminal), with one line naming the servo and the frame; an exported walk goes through.
"""

import csv
import io
import json

import numpy as np
import pytest

from gaitopt.cli.main import main
from gaitopt.errors import InputError
from gaitopt.hardware import ics, krs, player
from gaitopt.params_io import save_params
from simbus import LoopbackPort, PtyBus, SimulatedBus, SimulatedServo
from gaitopt.problem import DEFAULT_GAIT

TIMEOUT_S = 2.0
#: A design inside the default bounds whose knee is asked for about 890 deg/s in a joining window,
#: above SPEED_MARGIN x the servo's 429 deg/s.
TOO_FAST_GAIT = [-0.9, 7.0, -4.8, 1.1, 15.5, -4.4, 4.3, 2.9, 41.4, -13.1, -14.4, -3.7, 8.2, -5.6, -7.5, -2.2]


class FakeClock:
    def __init__(self):
        self.now = 0.0

    def clock(self):
        return self.now

    def sleep(self, seconds):
        self.now += seconds


@pytest.fixture(scope="module")
def walk():
    return krs.walk_frames(DEFAULT_GAIT)


def exported(tmp_path, name="walk.csv", robot=None):
    """`gaitopt export` of the default gait into tmp_path/name."""
    params = tmp_path / "gait.json"
    save_params(params, DEFAULT_GAIT)
    argv = ["export", "--params", str(params), "-o", str(tmp_path / name)]
    assert main(argv + (["--robot", str(robot)] if robot else [])) == 0
    return tmp_path / name


def edit_csv(path, out, frame, joint, units=None, add=None, from_frame=None):
    """A hand edit of a CSV frames file: set (or shift by `add`) the units of `joint` in `frame`
    (or in every frame from `from_frame` on); the deg column is left as it was, as a hand edit would."""
    rows = list(csv.DictReader(io.StringIO(path.read_text())))
    for row in rows:
        k = int(row["frame"])
        if row["joint"] == joint and (k == frame or (from_frame is not None and k >= from_frame)):
            row["units"] = str(units if units is not None else int(row["units"]) + add)
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=krs.CSV_COLUMNS, lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    out.write_text(buf.getvalue())
    return out


def loop_buses(frames):
    """Simulated servos at frame 0 behind pyserial loop:// ports, one per bus."""
    sims, buses = {}, {}
    for j, (_, bus, sid) in enumerate(frames.servos):
        sims.setdefault(bus, SimulatedBus([])).servos.append(SimulatedServo(sid, position=int(frames.units[0, j])))
    for bus, sim in sims.items():
        buses[bus] = ics.ServoBus(LoopbackPort(sim, timeout_s=TIMEOUT_S), name=bus)
    return sims, buses


def one_line_error(capsys):
    captured = capsys.readouterr()
    err = captured.err.strip()
    assert err.count("\n") == 0 and err.startswith("gaitopt: error: "), err
    return err, captured.out


# ---------------------------------------------------------------- the table


def test_the_table_maps_joint_limits_through_trim_and_direction_to_units(tmp_path):
    path = tmp_path / "robot.toml"
    path.write_text("[servo.left_knee_pitch]\ntrim_deg = 10.0\n\n[servo.right_knee_pitch]\ndirection = -1\n")
    table = krs.limit_table(krs.load_robot(path))
    left, right = table.limit("left_knee_pitch"), table.limit("right_knee_pitch")
    # Left knee -5..135 deg, trim +10: servo -5+10 = 5 deg .. 145 deg, cut to the servo's 135 deg.
    assert left.min_units == krs.deg_to_units(5.0) and left.max_units == krs.KRS_MAX_UNITS
    # Right knee mirrored: joint -5..135 deg is servo +5..-135 deg.
    assert (right.min_units, right.max_units) == (krs.KRS_MIN_UNITS, krs.deg_to_units(5.0))
    # The speed: KRS-2552RHV 60 deg in 0.14 s, SPEED_MARGIN times that per frame.
    assert left.max_speed_deg_s == pytest.approx(60 / 0.14)
    assert table.step_limit_deg("left_knee_pitch", 0.02) == pytest.approx(krs.SPEED_MARGIN * 60 / 0.14 * 0.02)
    assert krs.limit_table(krs.load_robot(), max_step_deg=40).step_limit_deg("head_yaw", 0.02) == 40
    for bad in (0.0, 50.0, float("nan")):
        with pytest.raises(InputError, match="max-step-deg = .* 0.1..45 deg"):
            krs.limit_table(krs.load_robot(), max_step_deg=bad)


def test_export_checks_its_frames_with_the_same_table(monkeypatch, walk):
    calls = []
    original = krs.LimitTable.check_degrees

    def spy(self, frames):
        calls.append(self)
        return original(self, frames)

    monkeypatch.setattr(krs.LimitTable, "check_degrees", spy)
    frames = krs.walk_frames(DEFAULT_GAIT)
    assert len(calls) == 1
    robot = krs.load_robot()
    assert [s.servo for s in calls[0].servos] == list(robot.servos)
    np.testing.assert_array_equal(frames.units, walk.units)


# ---------------------------------------------------------------- positions


def test_a_hand_edited_knee_at_3600_units_is_refused_in_the_dry_run(tmp_path, capsys):
    bad = edit_csv(exported(tmp_path), tmp_path / "bad.csv", frame=100, joint="left_knee_pitch", units=3600)
    capsys.readouterr()
    # Inside the servo's range 3500..11500, so the file itself reads fine ...
    assert krs.read_frames(bad).units[100, krs.load_robot().joints.index("left_knee_pitch")] == 3600
    # ... but not inside the knee's -5..135 deg.
    assert main(["play", str(bad), "--dry-run"]) == 2
    err, out = one_line_error(capsys)
    assert out == ""  # not one frame printed
    assert err.startswith("gaitopt: error: frame 100 (t = 2.000 s): left_knee_pitch (bus left, ID 8) at 3600 units")
    assert "(-131.6 deg) is outside its limits -5..135 deg" in err
    assert "nothing was sent" in err


def test_a_hand_edited_knee_at_3600_units_is_refused_with_a_port_and_nothing_is_sent(tmp_path, capsys):
    bad = edit_csv(exported(tmp_path), tmp_path / "bad.csv", frame=100, joint="left_knee_pitch", units=3600)
    frames = krs.read_frames(bad)
    # Through the library over loop:// with simulated servos: refused before the pose is read.
    sims, buses = loop_buses(frames)
    clock = FakeClock()
    with pytest.raises(InputError, match=r"^frame 100 .*left_knee_pitch .*outside its limits -5..135 deg"):
        player.play(frames, buses, clock=clock.clock, sleep=clock.sleep)
    assert all(sim.received == [] for sim in sims.values())
    # Through the CLI on two pseudo-terminals: exit 2, one line, not one byte on either line.
    left = SimulatedBus([SimulatedServo(sid) for _, b, sid in frames.servos if b == "left"])
    right = SimulatedBus([SimulatedServo(sid) for _, b, sid in frames.servos if b == "right"])
    capsys.readouterr()
    with PtyBus(left) as lp, PtyBus(right) as rp:
        code = main(["play", str(bad), "--port", f"left={lp.port_name}", "--port", f"right={rp.port_name}",
                     "--timeout-ms", "2000"])
        received = lp.received() + rp.received()
    assert code == 2 and received == []
    err, _ = one_line_error(capsys)
    assert "frame 100" in err and "left_knee_pitch (bus left, ID 8)" in err
    # And with pyserial's loop:// URLs as the ports: the check comes before any port is opened.
    assert main(["play", str(bad), "--port", "left=loop://", "--port", "right=loop://"]) == 2
    err, _ = one_line_error(capsys)
    assert "frame 100" in err and "outside its limits" in err


def test_a_trim_or_direction_in_the_robot_file_is_applied_to_the_units_checked(tmp_path, capsys):
    walk = exported(tmp_path)  # exported with the packaged robot file: trims 0, left knee +1
    trim = tmp_path / "trim.toml"
    trim.write_text("[servo.left_knee_pitch]\ntrim_deg = 10.0\n")
    capsys.readouterr()
    # Frame 0's knee at 7500 units is joint -10 deg on a servo trimmed by 10 deg: beyond -5.
    assert main(["play", str(walk), "--dry-run", "--robot", str(trim)]) == 2
    err, _ = one_line_error(capsys)
    assert "frame 0 (t = 0.000 s): left_knee_pitch (bus left, ID 8) at 7500 units (-10.0 deg)" in err
    assert "with trim 10 deg" in err
    # Exported with the same robot file, the same gait goes through.
    trimmed = exported(tmp_path, "trimmed.csv", robot=trim)
    assert main(["play", str(trimmed), "--dry-run", "--robot", str(trim)]) == 0
    flipped = tmp_path / "flip.toml"
    flipped.write_text("[servo.left_knee_pitch]\ndirection = -1\n")
    capsys.readouterr()
    assert main(["play", str(walk), "--dry-run", "--robot", str(flipped)]) == 2
    err, _ = one_line_error(capsys)
    assert "left_knee_pitch (bus left, ID 8)" in err and "direction -1" in err


def test_a_column_on_another_servo_id_is_refused(tmp_path, capsys):
    walk = exported(tmp_path)
    text = walk.read_text().replace(",left_knee_pitch,left,8,", ",left_knee_pitch,left,20,")
    (tmp_path / "moved.csv").write_text(text)
    capsys.readouterr()
    assert main(["play", str(tmp_path / "moved.csv"), "--dry-run"]) == 2
    err, _ = one_line_error(capsys)
    assert "left_knee_pitch is on bus left, ID 20 in the file but on bus left, ID 8 in the robot file" in err


# ---------------------------------------------------------------- speed


def test_a_jump_faster_than_the_servo_is_refused_naming_servo_and_frame(tmp_path, capsys):
    walk = exported(tmp_path)
    frames = krs.read_frames(walk)
    j = frames.joints.index("right_hip_pitch")
    # 1000 units (33.8 deg) in one 20 ms frame at frame 50, held: every position inside -90..110 deg.
    fast = edit_csv(walk, tmp_path / "fast.csv", frame=None, joint="right_hip_pitch", add=-1000, from_frame=50)
    edited = krs.read_frames(fast)
    servo = krs.load_robot().servo("right_hip_pitch")
    deg = servo.joint_deg(edited.units[:, j])
    assert deg.min() >= servo.min_deg and deg.max() <= servo.max_deg
    capsys.readouterr()
    assert main(["play", str(fast), "--dry-run"]) == 2
    err, out = one_line_error(capsys)
    assert out == ""
    assert err.startswith("gaitopt: error: frame 50 (t = 1.000 s): right_hip_pitch (bus right, ID 7) steps 33.")
    assert "from frame 49 in 20 ms" in err and "x the servo's no-load 429 deg/s" in err
    # With simulated servos on loop://: nothing reaches them, whatever the playback speed.
    sims, buses = loop_buses(edited)
    clock = FakeClock()
    with pytest.raises(InputError, match="frame 50 .*right_hip_pitch"):
        player.play(edited, buses, speed=0.1, clock=clock.clock, sleep=clock.sleep)
    assert all(sim.received == [] for sim in sims.values())
    # A step test is allowed its steps when asked for, up to --max-step-deg; joint limits still hold.
    assert main(["play", str(fast), "--dry-run", "--max-step-deg", "35"]) == 0
    capsys.readouterr()
    assert main(["play", str(fast), "--dry-run", "--max-step-deg", "30"]) == 2
    err, _ = one_line_error(capsys)
    assert "more than the 30.0 deg per frame allowed" in err
    assert main(["play", str(fast), "--dry-run", "--max-step-deg", "90"]) == 2
    err, _ = one_line_error(capsys)
    assert "max-step-deg = 90 is outside the allowed range 0.1..45 deg" in err


def test_a_step_just_inside_the_margin_passes_and_just_outside_is_refused(walk):
    table = krs.limit_table(krs.load_robot())
    j = walk.joints.index("head_yaw")
    limit_units = table.step_limit_deg("head_yaw", walk.period_s) * krs.UNITS_PER_DEG
    for add, ok in ((int(np.floor(limit_units)), True), (int(np.floor(limit_units)) + 2, False)):
        units = walk.units.copy()
        units[120:, j] += add
        frames = krs.Frames(period_s=walk.period_s, time_s=walk.time_s, servos=walk.servos, units=units, deg=walk.deg)
        if ok:
            table.check(frames)
        else:
            with pytest.raises(InputError, match=r"^frame 120 .*head_yaw \(bus left, ID 0\) steps"):
                table.check(frames)


def test_export_refuses_a_gait_faster_than_the_servo_can_follow(tmp_path, capsys):
    frames = krs.walk_frames(TOO_FAST_GAIT)  # positions are inside the limits ...
    speed = np.abs(np.diff(frames.units, axis=0)) / krs.UNITS_PER_DEG / frames.period_s
    assert speed.max() > krs.SPEED_MARGIN * krs.MAX_SERVO_SPEED_DEG_S  # ... the speed is not
    k, j = map(int, np.argwhere(speed > krs.SPEED_MARGIN * krs.MAX_SERVO_SPEED_DEG_S)[0])
    params = tmp_path / "fast.json"
    save_params(params, np.array(TOO_FAST_GAIT))
    assert main(["export", "--params", str(params), "-o", str(tmp_path / "fast.csv")]) == 2
    err, _ = one_line_error(capsys)
    assert err.startswith(f"gaitopt: error: frame {k + 1} ") and frames.label(j) in err
    assert not (tmp_path / "fast.csv").exists()


def test_the_sysid_step_test_needs_max_step_deg_to_play(tmp_path, capsys):
    out = tmp_path / "test.csv"
    assert main(["sysid", "--make-test", "left_knee_pitch", "--centre-deg", "45", "-o", str(out)]) == 0
    said = capsys.readouterr().out
    assert "--max-step-deg 40" in said
    assert main(["play", str(out), "--dry-run"]) == 2
    err, _ = one_line_error(capsys)
    assert "left_knee_pitch (bus left, ID 8) steps 5.0 deg" in err  # 2 deg in 5 ms is within 4.3 deg
    assert main(["play", str(out), "--dry-run", "--max-step-deg", "40"]) == 0


# ---------------------------------------------------------------- an exported walk


def test_an_exported_walk_is_accepted_and_played_whole_over_two_lines(tmp_path, capsys):
    walk = exported(tmp_path, "walk.json")
    frames = krs.read_frames(walk)
    assert json.loads(walk.read_text())["format"] == krs.FRAMES_FORMAT
    capsys.readouterr()
    assert main(["play", str(walk), "--dry-run"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert len(out) == 4 + frames.n_frames
    assert "checked: within the joint limits of khr3hv.toml (packaged)" in out[0]
    assert "2 x the servo's no-load 429 deg/s (17.1 deg per 20 ms frame)" in out[0]
    # Over loop:// with simulated servos: every frame reaches every servo.
    sims, buses = loop_buses(frames)
    clock = FakeClock()
    report = player.play(frames, buses, clock=clock.clock, sleep=clock.sleep)
    assert report.frames_sent == frames.n_frames
    for j, (_, bus, sid) in enumerate(frames.servos):
        assert [t for i, t in sims[bus].received if i == sid][2:] == list(frames.units[:, j])
