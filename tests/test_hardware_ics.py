"""ICS 3.5 protocol, the ServoBus client and the player, against simulated servos (no hardware).

No assertion depends on timing: reads have generous timeouts, the player runs on a fake clock
(or in real time with nothing timed), and a silent servo stays silent whatever the timeout.
"""

import io

import numpy as np
import pytest
import serial

from gaitopt.cli.main import main
from gaitopt.errors import InputError
from gaitopt.hardware import ics, krs, player
from simbus import LoopbackPort, PtyBus, SimulatedBus, SimulatedServo
from gaitopt.problem import DEFAULT_GAIT

TIMEOUT_S = 2.0  # generous: the answering cases never wait for it


class FakeClock:
    """time.monotonic / time.sleep stand-ins: time passes only when the player sleeps."""

    def __init__(self, interrupt_at_sleep: int | None = None):
        self.now = 100.0
        self.sleeps = 0
        self.interrupt_at_sleep = interrupt_at_sleep

    def clock(self) -> float:
        return self.now

    def sleep(self, seconds: float) -> None:
        self.sleeps += 1
        if self.sleeps == self.interrupt_at_sleep:
            raise KeyboardInterrupt
        self.now += seconds


def buses_for(frames, start_units=None, silent=(), echo=True):
    """One simulated line per bus of the frames, each servo at `start_units` (default: at frame 0,
    so that no ramp is needed); (simulated buses, ServoBuses)."""
    sims, buses = {}, {}
    for j, (joint, bus, sid) in enumerate(frames.servos):
        position = int(frames.units[0, j]) if start_units is None else start_units
        sims.setdefault(bus, SimulatedBus([]))
        sims[bus].servos.append(SimulatedServo(sid, position=position, answers=(bus, sid) not in silent))
    for bus, sim in sims.items():
        sim.echo = echo
        buses[bus] = ics.ServoBus(LoopbackPort(sim, timeout_s=TIMEOUT_S), name=bus)
    return sims, buses


# ---------------------------------------------------------------- protocol


def test_position_command_is_0x80_or_id_then_two_7_bit_bytes():
    assert ics.encode_position(5, 7500) == bytes([0x85, 0x3A, 0x4C])  # 7500 = 58 * 128 + 76
    assert ics.encode_position(0, 3500) == bytes([0x80, 3500 >> 7, 3500 & 0x7F])
    assert ics.encode_position(31, 11500) == bytes([0x9F, 0x59, 0x6C])
    assert ics.encode_position(7, ics.FREE_POSITION) == bytes([0x87, 0, 0])
    for bad_id in (-1, 32, True, 1.0):
        with pytest.raises(ValueError, match="0..31"):
            ics.encode_position(bad_id, 7500)
    with pytest.raises(ValueError, match="0..16383"):
        ics.encode_position(1, 16384)


def test_every_id_and_position_round_trips_through_command_and_reply():
    for sid in range(32):
        for pos in (0, 1, 127, 128, 3500, 7500, 8191, 11500, 16383):
            command = ics.encode_position(sid, pos)
            assert all(b < 0x80 for b in command[1:]) and command[0] & 0x80
            assert ics.decode_position_command(command) == (sid, pos)
            reply = ics.encode_position_reply(sid, pos)
            assert reply[0] == command[0] & 0x7F
            assert ics.decode_position_reply(sid, reply) == pos


@pytest.mark.parametrize("reply, words", [
    (bytes([0x06, 0x3A, 0x4C]), ["expected 05", "another servo answered"]),
    (bytes([0x05, 0x8A, 0x4C]), ["position byte above 0x7f"]),
    (bytes([0x05, 0x3A]), ["2 bytes"]),
])
def test_a_wrong_reply_is_refused(reply, words):
    with pytest.raises(ics.ReplyError) as err:
        ics.decode_position_reply(5, reply)
    for word in words:
        assert word in str(err.value)


# ---------------------------------------------------------------- ServoBus


def test_servo_bus_over_loopback_reads_echo_then_reply_with_the_position_before_the_move():
    sim = SimulatedBus([SimulatedServo(6, position=8000)])
    bus = ics.ServoBus(LoopbackPort(sim, timeout_s=TIMEOUT_S), name="left")
    assert bus.free(6) == 8000  # reads without moving
    assert bus.set_position(6, 7600) == 8000  # reports where it was, then moves
    assert bus.set_position(6, 7700) == 7600
    assert sim.received == [(6, 0), (6, 7600), (6, 7700)]
    assert sim.servo(6).position == 7600 and sim.servo(6).target == 7700
    assert bus.transactions == 3


def test_a_silent_servo_and_a_missing_id_raise_no_reply_naming_bus_and_id():
    sim = SimulatedBus([SimulatedServo(6), SimulatedServo(7, answers=False)])
    bus = ics.ServoBus(LoopbackPort(sim, timeout_s=0.2), name="left")
    for sid in (7, 9):
        with pytest.raises(ics.NoReplyError) as err:
            bus.set_position(sid, 7500)
        assert f"bus left: servo ID {sid}: no reply" in str(err.value)
        assert "\n" not in str(err.value)
    assert bus.set_position(6, 7500) == 7500  # the line still works afterwards


class _CorruptEcho(LoopbackPort):
    def write(self, data):
        n = self.serial.write(bytes([data[0] ^ 0x01]) + data[1:])
        self.serial.write(self.bus.respond(bytes(data), echo=False))
        return n


def test_an_echo_that_is_not_the_command_is_an_error():
    bus = ics.ServoBus(_CorruptEcho(SimulatedBus([SimulatedServo(4)]), timeout_s=TIMEOUT_S), name="right")
    with pytest.raises(ics.EchoError, match="echoed 85 3a 4c, sent 84 3a 4c"):
        bus.set_position(4, 7500)


def test_servo_bus_over_a_real_serial_device_with_the_ics_line_settings():
    with PtyBus(SimulatedBus([SimulatedServo(1, position=9000)])) as pty:
        bus = ics.ServoBus.open(pty.port_name, name="right", timeout_s=TIMEOUT_S)
        try:
            assert isinstance(bus.port, serial.Serial)
            assert (bus.port.baudrate, bus.port.bytesize, bus.port.parity, bus.port.stopbits) == (115200, 8, "E", 1)
            assert bus.free(1) == 9000
            assert bus.set_position(1, 7000) == 9000
            assert bus.set_position(1, 7100) == 7000
        finally:
            bus.close()
        assert pty.received() == [(1, 0), (1, 7000), (1, 7100)]


def test_an_adapter_without_echo_needs_echo_false():
    with PtyBus(SimulatedBus([SimulatedServo(2, position=7000)], echo=False)) as pty:
        with ics.ServoBus.open(pty.port_name, echo=False, timeout_s=TIMEOUT_S) as bus:
            assert bus.set_position(2, 7500) == 7000
            bus.echo = True  # the same adapter, taken for one that echoes
            with pytest.raises(ics.ICSError):  # the reply is taken for the echo, then nothing follows
                bus.set_position(2, 7600)


# ---------------------------------------------------------------- player


@pytest.fixture(scope="module")
def walk():
    return krs.walk_frames(DEFAULT_GAIT)


def test_play_reads_the_pose_ramps_to_frame_0_and_streams_every_frame(walk):
    sims, buses = buses_for(walk, start_units=8000)
    clock = FakeClock()
    log = io.StringIO()
    report = player.play(walk, buses, speed=0.5, log=log, clock=clock.clock, sleep=clock.sleep)
    assert report.frames_sent == walk.n_frames
    assert report.start_units == [8000] * 17
    # Ramp: 500 units from 8000 to frame 0's leg positions (~7500) at 30 deg/s, 0.04 s per frame.
    step_deg = 30.0 * 0.04
    largest = np.abs(walk.units[0] - 8000).max() / krs.UNITS_PER_DEG
    assert report.ramp_frames == int(np.ceil(largest / step_deg)) - 1
    for j, (joint, bus, sid) in enumerate(walk.servos):
        targets = [pos for i, pos in sims[bus].received if i == sid]
        assert targets[:2] == [0, 8000]  # read (free), then hold where it was
        ramp = np.array(targets[2 : 2 + report.ramp_frames])
        assert (np.diff(np.concatenate([[8000], ramp, [walk.units[0, j]]])) * np.sign(walk.units[0, j] - 8000)
                >= 0).all()
        assert np.abs(np.diff(np.concatenate([[8000], ramp]))).max(initial=0) <= step_deg * krs.UNITS_PER_DEG + 1
        assert targets[2 + report.ramp_frames:] == list(walk.units[:, j])
        assert sims[bus].servo(sid).target == walk.units[-1, j]
    # Paced at period / speed on the fake clock: the last frame is due (ramp + frames - 1) periods in.
    assert clock.now - 100.0 == pytest.approx((report.ramp_frames + walk.n_frames - 1) * 0.04)
    assert report.late_frames == 0
    rows = log.getvalue().splitlines()
    assert rows[0] == ",".join(player.LOG_COLUMNS)
    assert len(rows) - 1 == 17 * (1 + report.ramp_frames + walk.n_frames)
    last = rows[-1].split(",")
    assert last[1:6] == ["walk", str(walk.n_frames - 1), "head_yaw", "left", "0"]


def test_a_servo_that_stops_answering_stops_the_walk_and_nothing_more_is_sent(walk):
    sims, buses = buses_for(walk)
    knee = sims["right"].servo(8)
    original = knee.command
    calls = {"n": 0}

    def failing(target):  # answers 40 commands (pose read, hold, frames), then goes silent
        calls["n"] += 1
        knee.answers = calls["n"] <= 40
        return original(target)

    knee.command = failing
    for bus in buses.values():
        bus.port.serial.timeout = 0.2
    clock = FakeClock()
    with pytest.raises(player.PlaybackStopped) as err:
        player.play(walk, buses, clock=clock.clock, sleep=clock.sleep)
    message = str(err.value)
    assert "\n" not in message and not err.value.interrupted
    assert message.startswith("right_knee_pitch: bus right: servo ID 8: no reply")
    assert "stopped at frame 38" in message and "holds the last position" in message
    stop = err.value.report
    assert stop.frames_sent == 38
    order = [(bus, sid) for _, bus, sid in walk.servos]
    k = order.index(("right", 8))
    for j, (bus, sid) in enumerate(order):  # servos before the knee got frame 38, those after did not
        expected = walk.units[38, j] if j <= k else walk.units[37, j]
        assert [t for i, t in sims[bus].received if i == sid][-1] == expected


def test_ctrl_c_between_frames_stops_with_the_last_frame_held(walk):
    sims, buses = buses_for(walk)
    clock = FakeClock(interrupt_at_sleep=50)
    with pytest.raises(player.PlaybackStopped) as err:
        player.play(walk, buses, clock=clock.clock, sleep=clock.sleep)
    assert err.value.interrupted
    sent = err.value.report.frames_sent
    assert f"the servos hold frame {sent - 1} " in str(err.value)
    for j, (_, bus, sid) in enumerate(walk.servos):
        assert sims[bus].servo(sid).target == walk.units[sent - 1, j]


class _InterruptOnce(LoopbackPort):
    """A line where Ctrl-C arrives during the n-th write."""

    def __init__(self, bus, n):
        super().__init__(bus, timeout_s=TIMEOUT_S)
        self.writes, self.n = 0, n

    def write(self, data):
        self.writes += 1
        if self.writes == self.n:
            raise KeyboardInterrupt
        return super().write(data)


def test_ctrl_c_in_the_middle_of_a_frame_finishes_that_frame_first(walk):
    sims, buses = buses_for(walk)
    left = [s for _, b, s in walk.servos if b == "left"]
    # Pose read: 2 commands per servo; no ramp (all at frame 0); Ctrl-C at the 4th left command of frame 10.
    n_write = 2 * len(left) + 10 * len(left) + 4
    buses["left"] = ics.ServoBus(_InterruptOnce(sims["left"], n_write), name="left")
    clock = FakeClock()
    with pytest.raises(player.PlaybackStopped) as err:
        player.play(walk, buses, clock=clock.clock, sleep=clock.sleep)
    assert "interrupted at frame 10" in str(err.value) and "hold frame 10" in str(err.value)
    for j, (_, bus, sid) in enumerate(walk.servos):
        assert sims[bus].servo(sid).target == walk.units[10, j]
        assert len([t for i, t in sims[bus].received if i == sid]) == 2 + 11


def test_a_servo_silent_from_the_start_stops_before_anything_moves(walk):
    sims, buses = buses_for(walk, silent={("left", 0)})
    for bus in buses.values():
        bus.port.serial.timeout = 0.2
    with pytest.raises(player.PlaybackStopped, match="head_yaw: .*no reply.*stopped at reading the pose"):
        clock = FakeClock()
        player.play(walk, buses, clock=clock.clock, sleep=clock.sleep)
    for j, (_, bus, sid) in enumerate(walk.servos):  # read and held where they were; no frame sent
        assert [t for i, t in sims[bus].received if i == sid] == ([0] if sid == 0 and bus == "left"
                                                                   else [0, walk.units[0, j]])


def test_dry_run_prints_every_frame_and_opens_nothing(walk):
    out = io.StringIO()
    lines = player.dry_run(walk, out=out)
    text = out.getvalue().splitlines()
    assert lines == len(text) == 4 + walk.n_frames
    assert "86 3a 4c" in text[1]  # left hip roll, ID 6, to 7500
    assert text[3].split()[2:] == [f"{b}:{i}" for _, b, i in walk.servos]
    assert text[4 + 100].split()[2:] == [str(u) for u in walk.units[100]]


def test_ports_one_per_bus_or_one_for_all_when_ids_are_unique(walk):
    assert player.parse_ports(["left=/dev/a", "right=/dev/b"], walk) == {"left": "/dev/a", "right": "/dev/b"}
    with pytest.raises(InputError, match="both have ID 6"):
        player.parse_ports(["/dev/a"], walk)
    with pytest.raises(InputError, match="no device for bus right"):
        player.parse_ports(["left=/dev/a"], walk)
    with pytest.raises(InputError, match="'middle' is not one of"):
        player.parse_ports(["middle=/dev/a"], walk)
    one_bus = krs.Frames(period_s=0.02, time_s=np.zeros(1), servos=(("a", "left", 1), ("b", "right", 2)),
                         units=np.full((1, 2), 7500), deg=np.zeros((1, 2)))
    assert player.parse_ports(["loop://"], one_bus) == {"left": "loop://", "right": "loop://"}


# ---------------------------------------------------------------- CLI over pseudo-terminals


def _short_frames(tmp_path):
    frames = krs.walk_frames(DEFAULT_GAIT)
    short = krs.Frames(period_s=0.02, time_s=frames.time_s[:6], servos=frames.servos, units=frames.units[:6],
                       deg=frames.deg[:6])
    return krs.write_frames(tmp_path / "short.csv", short), short


def test_cli_play_streams_to_two_lines_and_logs_every_reply(tmp_path, capsys):
    path, short = _short_frames(tmp_path)
    sims = {bus: SimulatedBus([SimulatedServo(sid, position=int(short.units[0, j]))
                               for j, (_, b, sid) in enumerate(short.servos) if b == bus]) for bus in ("left", "right")}
    with PtyBus(sims["left"]) as left, PtyBus(sims["right"]) as right:
        code = main(["play", str(path), "--port", f"left={left.port_name}", "--port", f"right={right.port_name}",
                     "--timeout-ms", "2000", "--log", str(tmp_path / "log.csv")])
        received = {"left": left.received(), "right": right.received()}
    assert code == 0, capsys.readouterr().err
    assert "played 6 frames" in capsys.readouterr().out
    for j, (_, bus, sid) in enumerate(short.servos):
        assert [t for i, t in received[bus] if i == sid] == [0, short.units[0, j]] + list(short.units[:, j])
    log = (tmp_path / "log.csv").read_text().splitlines()
    assert len(log) == 1 + 17 * 7


def test_cli_play_stops_with_one_line_when_a_servo_does_not_answer(tmp_path, capsys):
    path, short = _short_frames(tmp_path)
    left = SimulatedBus([SimulatedServo(sid, answers=sid != 9) for _, b, sid in short.servos if b == "left"])
    right = SimulatedBus([SimulatedServo(sid) for _, b, sid in short.servos if b == "right"])
    with PtyBus(left) as lp, PtyBus(right) as rp:
        code = main(["play", str(path), "--port", f"left={lp.port_name}", "--port", f"right={rp.port_name}",
                     "--timeout-ms", "300"])
    err = capsys.readouterr().err.strip()
    assert code == 1
    assert err.count("\n") == 0
    assert err.startswith("gaitopt: stopped: left_ankle_pitch: bus left: servo ID 9: no reply within 300 ms")


@pytest.mark.parametrize("extra, words", [
    (["--speed", "2"], ["speed = 2", "0.05..1"]),
    (["--baud", "9600"], ["baud: 9600", "115200"]),
    (["--timeout-ms", "0"], ["timeout-ms = 0", "1..5000"]),
    (["--port", "/dev/x"], ["both have ID"]),
    ([], ["port: give --port"]),
])
def test_cli_play_bad_input_is_one_line_exit_2(tmp_path, capsys, extra, words):
    path, _ = _short_frames(tmp_path)
    assert main(["play", str(path)] + extra) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and err.startswith("gaitopt: error: ")
    for word in words:
        assert word in err


def test_cli_play_dry_run_needs_no_port(tmp_path, capsys):
    path, short = _short_frames(tmp_path)
    assert main(["play", str(path), "--dry-run", "--speed", "0.5"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert len(out) == 4 + short.n_frames and "one every 40 ms" in out[0]
