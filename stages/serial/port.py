"""The serial port behind a URL, with reconnect-with-backoff and the firmware's ready greeting.

``serial.serial_for_url`` opens ``/dev/ttyACM0`` on a car, a pty or ``loop://`` in tests. The port is
exclusive (a second writer would interleave bytes) and writes time out, so a wedged USB link never
stalls the stage. When the port vanishes the stage keeps deciding (and stopping) and retries opening
with exponential backoff, logging one line per attempt.

Opening an Uno's port toggles DTR and resets it; for about a second its bootloader owns the UART and
drops what arrives. So after every open, the first and each reopen alike, the link is not *ready*
until the firmware's ready line arrives, or ``ready_timeout_s`` passes (a firmware that never greets).
"""

from __future__ import annotations

import logging
import os
import time

import serial

log = logging.getLogger(__name__)

READY_PREFIX = b"LP READY"


class PortLink:
    def __init__(self, url: str, baud: int, write_timeout_s: float, ready_timeout_s: float,
                 backoff_max_s: float) -> None:
        self.url = url
        self.baud = baud
        self.write_timeout_s = write_timeout_s
        self.ready_timeout_s = ready_timeout_s
        self.backoff_max_s = backoff_max_s
        self.port: serial.SerialBase | None = None
        self.opens = 0
        self.write_errors = 0
        self.firmware: str | None = None
        self._backoff_s = 0.05
        self._next_try = 0.0
        self._rx = bytearray()
        self._ready_by: float | None = None
        """While set: opened, waiting for the ready line until this monotonic time."""

    @property
    def next_attempt_s(self) -> float:
        """Monotonic time of the next reopen attempt (backoff)."""
        return self._next_try

    @property
    def is_open(self) -> bool:
        return self.port is not None

    def exists(self) -> bool:
        """Whether the port could be there at all (URLs always could; paths must exist)."""
        return "://" in self.url or os.path.exists(self.url)

    def try_open(self, now_s: float) -> bool:
        if self.port is not None:
            return True
        if now_s < self._next_try:
            return False
        try:
            port = serial.serial_for_url(self.url, baudrate=self.baud, timeout=0,
                                         write_timeout=self.write_timeout_s, exclusive=True,
                                         do_not_open=True)
            port.open()
        except (serial.SerialException, OSError, ValueError) as error:
            self._schedule_retry(now_s, f"cannot open serial port {self.url}: {_short(error)}")
            return False
        self.port = port
        self.opens += 1
        self._backoff_s = 0.05
        self.firmware = None
        self._ready_by = now_s + self.ready_timeout_s if self.ready_timeout_s > 0 else None
        waiting = f"; waiting up to {self.ready_timeout_s:.1f} s for the firmware's ready line" if self._ready_by \
            else ""
        log.info("serial port %s open at %d baud%s%s", self.url, self.baud,
                 "" if self.opens == 1 else f" (reconnect {self.opens - 1})", waiting)
        return True

    def ready(self, now_s: float) -> bool:
        """Open, and the firmware has greeted since (or will not: the ready timeout has passed).

        Reads nothing itself: the ready line is seen by ``poll_lines``, which the caller runs anyway.
        """
        if self.port is None:
            return False
        if self._ready_by is None:
            return True
        if self.firmware is not None:
            self._ready_by = None
            return True
        if now_s >= self._ready_by:
            self._ready_by = None
            log.warning("no ready line from the firmware on %s within %.1f s of opening; sending anyway",
                        self.url, self.ready_timeout_s)
            return True
        return False

    def wait_ready(self, deadline_s: float) -> None:
        """Block until ready (start-up, before the stage has anything to say)."""
        while not self.ready(time.monotonic()) and time.monotonic() < deadline_s:
            self.poll_lines()
            time.sleep(0.01)

    def _schedule_retry(self, now_s: float, message: str) -> None:
        log.warning("%s; retrying in %.2f s", message, self._backoff_s)
        self._next_try = now_s + self._backoff_s
        self._backoff_s = min(self._backoff_s * 2, self.backoff_max_s)

    def write(self, data: bytes) -> bool:
        if self.port is None:
            return False
        try:
            self.port.write(data)
            return True
        except (serial.SerialException, serial.SerialTimeoutException, OSError) as error:
            self.write_errors += 1
            self._lost(f"serial port {self.url} lost on write: {_short(error)}")
            return False

    def poll_lines(self) -> list[bytes]:
        """Lines the firmware sent (ready, config acks, status), without blocking."""
        if self.port is None:
            return []
        try:
            waiting = self.port.in_waiting
            chunk = self.port.read(waiting) if waiting else b""
        except (serial.SerialException, OSError) as error:
            self._lost(f"serial port {self.url} lost on read: {_short(error)}")
            return []
        self._rx.extend(chunk)
        lines = []
        while b"\n" in self._rx:
            line, _, rest = bytes(self._rx).partition(b"\n")
            self._rx = bytearray(rest)
            line = line.strip()
            if line.startswith(READY_PREFIX):
                self.firmware = line.decode(errors="replace")
                log.info("firmware says: %s", self.firmware)
            elif line:
                log.debug("firmware: %s", line.decode(errors="replace"))
            lines.append(line)
        if len(self._rx) > 4096:
            self._rx.clear()
        return lines

    def _lost(self, message: str) -> None:
        self.close()
        self.firmware = None
        self._schedule_retry(time.monotonic(), message)

    def close(self) -> None:
        if self.port is not None:
            try:
                self.port.close()
            except (serial.SerialException, OSError):
                pass
            self.port = None


def _short(error: BaseException) -> str:
    text = str(error).strip() or type(error).__name__
    return text.splitlines()[0]
