"""A simulated ICS servo bus: servos that answer position commands as ICS 3.5 servos do.

Three layers, so a test picks how real the line is:

- `SimulatedBus`: the servos on one wire, as a pure byte function. `respond(data)` takes the
  bytes a host wrote and returns what comes back on the wire: the half-duplex echo of the
  command (when `echo=True`, as a Kondo USB adapter gives it), then the addressed servo's reply
  (its ID, then its current position as two 7-bit bytes). A servo with `answers=False`, or an
  ID with no servo, stays silent (the host then times out). Every command received is recorded
  in `received` as (id, target).
- `LoopbackPort`: a real pyserial `loop://` port with the servos on it. pyserial's loop returns
  what is written, which plays the adapter's echo; after each write the servos' replies are
  written into the loop too. Single-threaded and deterministic: a `ServoBus` over it works as
  over a real adapter, `read` timeouts included.
- `PtyBus`: the servos behind a pseudo-terminal, answered by a background thread that also
  gives the adapter's echo. `port_name` is a device path (/dev/pts/N) that pyserial, and
  `gaitopt play --port`, open like a USB adapter's /dev/ttyUSB0. POSIX only.

Servo model (`SimulatedServo`): it replies with its current position, then takes the new
target; by the next command it has reached its target (or moved `max_step_units` towards it,
when that is set). Target 0 frees it: it replies with its position and stays where it is.
"""

from __future__ import annotations

import os
import select
import threading
import tty
from dataclasses import dataclass, field

import serial

from gaitopt.hardware.ics import (
    FREE_POSITION,
    ICS_BAUDRATE,
    ICS_BYTESIZE,
    ICS_PARITY,
    ICS_STOPBITS,
    POSITION_COMMAND,
    encode_position_reply,
)


@dataclass
class SimulatedServo:
    """One ICS servo: ID, current position and target (KRS units), whether it answers."""

    id: int
    position: int = 7500
    answers: bool = True
    #: Largest move between two commands, units (None: reaches any target by the next command).
    max_step_units: int | None = None
    target: int | None = None
    free: bool = True

    def command(self, target: int) -> int:
        """Take a position command; return the position it reports (its position before moving)."""
        self._advance()
        reported = self.position
        if target == FREE_POSITION:
            self.free, self.target = True, None
        else:
            self.free, self.target = False, target
        return reported

    def _advance(self) -> None:
        if self.free or self.target is None:
            return
        step = self.target - self.position
        if self.max_step_units is not None:
            step = max(-self.max_step_units, min(self.max_step_units, step))
        self.position += step


@dataclass
class SimulatedBus:
    """Servos on one ICS wire (see the module docstring)."""

    servos: list[SimulatedServo]
    echo: bool = True
    #: Every command received: (id, target).
    received: list[tuple[int, int]] = field(default_factory=list)
    _pending: bytearray = field(default_factory=bytearray, repr=False)

    def servo(self, servo_id: int) -> SimulatedServo:
        for s in self.servos:
            if s.id == servo_id:
                return s
        raise KeyError(servo_id)

    def respond(self, data: bytes, echo: bool | None = None) -> bytes:
        """What comes back on the wire after the host writes `data`: echo, then replies."""
        echo = self.echo if echo is None else echo
        self._pending.extend(data)
        out = bytearray()
        while self._pending:
            if not self._pending[0] & POSITION_COMMAND:  # not a command byte: drop it (resynchronise)
                if echo:
                    out.append(self._pending[0])
                del self._pending[0]
                continue
            if len(self._pending) < 3:
                break
            command = bytes(self._pending[:3])
            del self._pending[:3]
            if echo:
                out.extend(command)
            if command[0] & 0xE0 != POSITION_COMMAND:  # another ICS command: no servo here answers it
                continue
            servo_id = command[0] & 0x1F
            target = (command[1] << 7) | command[2]
            self.received.append((servo_id, target))
            try:
                servo = self.servo(servo_id)
            except KeyError:
                continue
            reported = servo.command(target)
            if servo.answers:
                out.extend(encode_position_reply(servo_id, reported))
        return bytes(out)


class LoopbackPort:
    """A pyserial `loop://` port with simulated servos on the line (see the module docstring)."""

    def __init__(self, bus: SimulatedBus, timeout_s: float = 2.0):
        self.bus = bus
        self.serial = serial.serial_for_url("loop://", baudrate=ICS_BAUDRATE, bytesize=ICS_BYTESIZE,
                                            parity=ICS_PARITY, stopbits=ICS_STOPBITS, timeout=timeout_s)

    @property
    def timeout(self):
        return self.serial.timeout

    def write(self, data: bytes) -> int:
        n = self.serial.write(data)  # the loop hands these back: the adapter's echo
        replies = self.bus.respond(bytes(data), echo=False)
        if replies:
            self.serial.write(replies)
        return n

    def read(self, n: int = 1) -> bytes:
        return self.serial.read(n)

    def reset_input_buffer(self) -> None:
        self.serial.reset_input_buffer()

    def flush(self) -> None:
        self.serial.flush()

    def close(self) -> None:
        self.serial.close()


class PtyBus:
    """Simulated servos behind a pseudo-terminal, served by a thread (see the module docstring).

    Use as a context manager: `with PtyBus(SimulatedBus([...])) as pty: ServoBus.open(pty.port_name)`.
    """

    def __init__(self, bus: SimulatedBus):
        self.bus = bus
        self._master, self._slave = os.openpty()
        tty.setraw(self._master)
        tty.setraw(self._slave)
        self.port_name = os.ttyname(self._slave)
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._thread = threading.Thread(target=self._serve, name=f"ics-sim {self.port_name}", daemon=True)

    def _serve(self) -> None:
        while not self._stop.is_set():
            ready, _, _ = select.select([self._master], [], [], 0.05)
            if not ready:
                continue
            try:
                data = os.read(self._master, 1024)
            except OSError:  # the other end closed
                return
            with self._lock:
                out = self.bus.respond(data)
            if out:
                os.write(self._master, out)

    def received(self) -> list[tuple[int, int]]:
        """A copy of the commands the servos received so far: (id, target)."""
        with self._lock:
            return list(self.bus.received)

    def start(self) -> "PtyBus":
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=5.0)
        for fd in (self._master, self._slave):
            try:
                os.close(fd)
            except OSError:
                pass

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()
