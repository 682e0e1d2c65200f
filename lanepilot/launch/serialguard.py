"""The launcher's last line of defence on the wire: a stop, written by the launcher itself, whenever the
serial stage cannot write one.

A serial stage that is killed leaves the motors on their last command until the firmware's watchdog
trips; one that is frozen (SIGSTOP, a debugger) the same. The launcher sees both at once: the exit when
it reaps, the frozen state (``T`` in ``/proc/PID/stat``) on every supervision tick. It then opens the
port itself and writes a stop frame, and writes it again every keepalive period for as long as the
stage stays frozen. The stage's own lock on the port is advisory (``flock``), so this open succeeds
beside it, and a plain ``open`` and ``write`` change none of the port's settings. Opening a port
nobody holds raises DTR, which resets an Uno: that stops the motors too.
"""

from __future__ import annotations

import logging
import os
from pathlib import Path

from lanepilot.base.protocol import STOP_VALUE, Encoder

log = logging.getLogger("launcher")

PROC = Path("/proc")
FROZEN_STATES = ("T", "t")


def process_state(pid: int) -> str | None:
    """The state letter of ``pid`` in ``/proc/PID/stat`` (R, S, T, Z, ...); None once it is gone."""
    try:
        return (PROC / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return None


def frozen(pid: int) -> bool:
    """Whether ``pid`` is stopped by a signal or a tracer (it cannot run, so it cannot write)."""
    return process_state(pid) in FROZEN_STATES


class SerialGuard:
    def __init__(self, port: str, protocol: str, keepalive_s: float) -> None:
        self.port = port
        self.keepalive_s = keepalive_s
        self.stops_written = 0
        self._encoder = Encoder(protocol)
        self._next_write = 0.0
        self._frozen_pid: int | None = None

    def watch(self, pid: int | None, now_s: float) -> None:
        """Every supervision tick: write stops while the serial stage ``pid`` is frozen."""
        if pid is None or not frozen(pid):
            if self._frozen_pid is not None:
                log.info("serial stage runs again; it writes its own commands")
            self._frozen_pid = None
            return
        if self._frozen_pid != pid:
            self._frozen_pid = pid
            self._next_write = 0.0
            log.warning("serial stage (pid %d) is frozen; the launcher writes stops", pid)
        if now_s >= self._next_write:
            self._next_write = now_s + self.keepalive_s
            self.write_stop()

    def write_stop(self) -> bool:
        """One stop frame on the port; False when the port is not there (or not a device path)."""
        if "://" in self.port:
            return False
        try:
            fd = os.open(self.port, os.O_WRONLY | os.O_NOCTTY | os.O_NONBLOCK)
        except OSError as error:
            log.debug("cannot open %s for a stop: %s", self.port, error)
            return False
        try:
            os.write(fd, self._encoder.encode(STOP_VALUE))
        except OSError as error:
            log.debug("stop not written to %s: %s", self.port, error)
            return False
        finally:
            os.close(fd)
        self.stops_written += 1
        return True

    def stage_died(self, code: int) -> None:
        """The serial stage exited without being asked to: stop the motors before it is restarted."""
        if self.write_stop():
            log.warning("serial stage exited (code %d); the launcher wrote a stop", code)
