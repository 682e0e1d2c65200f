"""The soak's Arduino: a pty the serial stage opens as its port, with the firmware's own core behind it.

Every byte the serial stage writes is read here, stamped, parsed strictly (every line must be a
whole valid frame; this is the wire log the invariants are checked on) and fed to the firmware's
host build (``liblpcore.so``) on the wall clock, which is ticked every few milliseconds like the
sketch's loop. So what the soak judges is what a real board would do with those bytes: whether its
motors are on, and whether any byte was one it had to reject.

Like an Uno on USB, the board greets (``LP READY``) only once the port is opened and after a boot
delay, so the serial stage's wait for the firmware is exercised on every reopen. ``unplug`` takes the
port away (the device node goes, the stage's writes fail); ``plug`` brings a fresh board back at the
same path.
"""

from __future__ import annotations

import errno
import logging
import os
import select
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from lanepilot.base.protocol import CONFIG_START, START, TERMINATOR, crc16, encode_framed, encode_paper
from lanepilot.base.pty import Pty
from lanepilot.firmware.hostlib import HostCore

log = logging.getLogger("soak")

TICK_S = 0.005
BOOT_S = 0.3
"""An Uno's bootloader waits about this long after a reset before the sketch runs (optiboot)."""
PWM_MAX = 200
"""LP_PWM_MAX in firmware/src/lp_config.h: no motor may ever be driven past it."""


@dataclass(frozen=True)
class MotorChange:
    t_s: float
    on: bool
    left: int
    right: int


@dataclass
class WireLog:
    """What reached the board: decoded values, motor changes and anything rejected, all stamped."""

    values: list[tuple[float, int]] = field(default_factory=list)
    motors: list[MotorChange] = field(default_factory=list)
    unsafe: list[tuple[float, str]] = field(default_factory=list)
    """Bytes the decoder or the firmware rejected, or motors out of bounds: none may ever appear."""
    bytes_seen: int = 0
    early_bytes: int = 0
    """Bytes that arrived while the board was booting (before its greeting): the bootloader's."""
    plugs: list[float] = field(default_factory=list)
    greetings: list[float] = field(default_factory=list)


class VirtualArduino:
    def __init__(self, link: Path, lib: Path, protocol: str = "framed", boot_s: float = BOOT_S) -> None:
        self.link = link
        self.lib = lib
        self.protocol = protocol
        self.boot_s = boot_s
        self.log = WireLog()
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._board: _Board | None = None
        self._thread: threading.Thread | None = None
        self.plug()

    @property
    def path(self) -> str:
        return str(self.link)

    def plug(self) -> None:
        """A fresh board at the port's path: reset, motors off, greeting once the port is opened."""
        with self._lock:
            # Non-blocking, as a UART: when the stage does not read, the board's lines are lost, and the
            # board never stops reading what the stage writes.
            self._board = _Board(Pty(self.link, hold_slave=False, nonblocking=True), self.lib, self.protocol)
            self.log.plugs.append(time.monotonic())
        if self._thread is None:
            self._thread = threading.Thread(target=self._run, name="arduino", daemon=True)
            self._thread.start()

    def unplug(self) -> None:
        """The board goes away: its device node and everything it had not sent."""
        with self._lock:
            board, self._board = self._board, None
        if board is not None:
            board.pty.close()
            self._note_motors(time.monotonic(), False, 0, 0)

    def snapshot(self) -> tuple[list[tuple[float, int]], list[MotorChange]]:
        with self._lock:
            return list(self.log.values), list(self.log.motors)

    def motors_on(self) -> bool:
        with self._lock:
            return bool(self.log.motors) and self.log.motors[-1].on

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(2.0)
        self.unplug()

    def _run(self) -> None:
        while not self._stop.is_set():
            with self._lock:
                board = self._board
            if board is None:
                time.sleep(TICK_S)
                continue
            self._step(board)

    def _step(self, board: _Board) -> None:
        try:
            ready, _, _ = select.select([board.pty.master], [], [], TICK_S)
        except (OSError, ValueError):
            time.sleep(TICK_S)
            return
        now = time.monotonic()
        if ready:
            try:
                data = os.read(board.pty.master, 65536)
            except OSError as error:
                if error.errno == errno.EIO:  # nobody has the port open
                    board.opened = False
                time.sleep(TICK_S)
                data = b""
            if data:
                self._opened(board, now)
                self._received(board, data, now)
        else:
            self._opened(board, now)
        self._tick(board, now)

    def _opened(self, board: _Board, now: float) -> None:
        """Opening the port raises DTR, which resets an Uno: a fresh firmware, motors off, then boot."""
        if board.opened:
            return
        board.opened = True
        with self._lock:
            if board is self._board:
                board.reset(self.lib, now + self.boot_s)

    def _received(self, board: _Board, data: bytes, now: float) -> None:
        with self._lock:
            if board is not self._board:
                return
            self.log.bytes_seen += len(data)
            if not board.greeted:
                self.log.early_bytes += len(data)  # the bootloader's, lost
                return
            before = _rejections(board)
            values, stray = board.framer.feed(data)
            self.log.values.extend((now, value) for value in values)
            board.core.feed(data, _ms(now))
            if stray:
                self.log.unsafe.append((now, f"bytes that are no frame: {stray[:40]!r}"))
            if (after := _rejections(board)) != before:
                self.log.unsafe.append((now, f"the firmware rejected bytes: {before} -> {after}"))

    def _tick(self, board: _Board, now: float) -> None:
        with self._lock:
            if board is not self._board:
                return
            board.core.tick(_ms(now))
            if not board.greeted and board.boots_at is not None and now >= board.boots_at:
                board.greeted = True
                self.log.greetings.append(now)
            output = board.core.read_output() if board.greeted else ""
            left, right, on = board.core.motors()
        if output:
            board.pty.write(output.encode("ascii", "replace"))
        if not (0 <= left <= PWM_MAX and 0 <= right <= PWM_MAX):
            with self._lock:
                self.log.unsafe.append((now, f"motors out of bounds: {left}, {right}"))
        self._note_motors(now, on, left, right)

    def _note_motors(self, now: float, on: bool, left: int, right: int) -> None:
        with self._lock:
            last = self.log.motors[-1] if self.log.motors else None
            if last is None or last.on != on:
                self.log.motors.append(MotorChange(now, on, left, right))


class _Board:
    """One plug-in of the board: its pty, its firmware core (new at every reset), its decoder."""

    def __init__(self, pty: Pty, lib: Path, protocol: str) -> None:
        self.pty = pty
        self.protocol = protocol
        self.opened = False
        self.core = HostCore(lib, protocol=protocol, now_ms=_ms(time.monotonic()))
        self.framer = StrictFramer(protocol)
        self.boots_at: float | None = None
        self.greeted = False

    def reset(self, lib: Path, boots_at: float) -> None:
        self.core.close()
        self.core = HostCore(lib, protocol=self.protocol, now_ms=_ms(time.monotonic()))
        self.framer = StrictFramer(self.protocol)
        self.boots_at = boots_at
        self.greeted = False


def _rejections(board: _Board) -> tuple[int, int]:
    counters = board.core.counters()
    return counters["crc_errors"], counters["discards"]


class StrictFramer:
    """Splits the stream into lines, each of which must be exactly a frame lanepilot's encoder writes.

    The firmware (and lanepilot's decoder) skip stray bytes between frames without a count; the soak
    must see every one of them, so here a line that is not a whole valid frame is returned as stray.
    """

    def __init__(self, protocol: str) -> None:
        self.protocol = protocol
        self._buf = bytearray()

    def feed(self, data: bytes) -> tuple[list[int], bytes]:
        self._buf += data
        values: list[int] = []
        stray = bytearray()
        while (end := self._buf.find(TERMINATOR)) >= 0:
            line = bytes(self._buf[:end + 1])
            del self._buf[:end + 1]
            value = self._value(line)
            if value is None and not self._config(line):
                stray += line
            elif value is not None:
                values.append(value)
        return values, bytes(stray)

    def _value(self, line: bytes) -> int | None:
        try:
            if self.protocol == "paper":
                value = int(line[:-1])
                return value if encode_paper(value) == line else None
            value, seq = int(line[3:5]), int(line[1:3], 16)
            return value if line[:1] == START and encode_framed(value, seq) == line else None
        except ValueError:
            return None

    def _config(self, line: bytes) -> bool:
        if self.protocol != "framed" or line[:1] != CONFIG_START or len(line) < 10:
            return False
        body, crc = line[1:-5], line[-5:-1]
        try:
            return int(crc, 16) == crc16(body)
        except ValueError:
            return False


def _ms(t_s: float) -> int:
    return int(t_s * 1000)
