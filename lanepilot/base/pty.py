"""A raw pty whose master this process holds, and a thread that drains it: the one way lanepilot fakes a UART.

The launcher's virtual port, the simulator's world, the perf suite and the tests each need a tty the
serial stage can open like ``/dev/ttyACM0`` and write real bytes to. ``Pty`` makes it (raw mode, the
slave optionally published under a stable link); ``PtyDrain`` reads the master on a thread and hands
each chunk, with its arrival time, to a callback. Holding the slave open keeps the master readable
while the serial stage closes and reopens its end; not holding it lets the master see the close.
"""

from __future__ import annotations

import contextlib
import logging
import os
import select
import threading
import time
import tty
from collections.abc import Callable
from pathlib import Path

log = logging.getLogger(__name__)

READ_CHUNK = 65536
POLL_S = 0.05


class Pty:
    def __init__(self, link: Path | None = None, *, hold_slave: bool = True, nonblocking: bool = False) -> None:
        self.link = link
        self.master, slave = os.openpty()
        tty.setraw(slave)
        self.device = os.ttyname(slave)
        self._slave: int | None = slave
        if not hold_slave:
            os.close(slave)
            self._slave = None
        if nonblocking:
            os.set_blocking(self.master, False)
        if link is not None:
            link.parent.mkdir(parents=True, exist_ok=True)
            if link.is_symlink() or link.exists():
                link.unlink()
            link.symlink_to(self.device)

    @property
    def path(self) -> str:
        """What the serial stage opens: the link when there is one, else the device."""
        return str(self.link) if self.link is not None else self.device

    def wait_readable(self, timeout_s: float) -> bool:
        try:
            ready, _, _ = select.select([self.master], [], [], max(0.0, timeout_s))
        except (OSError, ValueError):
            return False
        return bool(ready)

    def read_available(self) -> bytes:
        """Everything waiting on the master now (b"" if nothing), without blocking."""
        chunks = []
        while self.wait_readable(0.0):
            try:
                data = os.read(self.master, READ_CHUNK)
            except (BlockingIOError, InterruptedError, OSError):
                break
            if not data:
                break
            chunks.append(data)
        return b"".join(chunks)

    def write(self, data: bytes) -> int:
        """Bytes towards the serial stage; returns how many fitted (a full buffer overruns, as a UART)."""
        if not data:
            return 0
        try:
            return os.write(self.master, data)
        except (BlockingIOError, InterruptedError, OSError):
            return 0

    def close(self) -> None:
        for fd in (self._slave, self.master):
            if fd is not None:
                with contextlib.suppress(OSError):
                    os.close(fd)
        self._slave = None
        if self.link is not None:
            try:
                if self.link.is_symlink():
                    self.link.unlink()
            except OSError as error:
                log.debug("cannot remove %s: %s", self.link, error)


class PtyDrain:
    """Reads a pty's master on a thread; ``on_data(chunk, arrival_monotonic_ns)`` for every chunk."""

    def __init__(self, pty: Pty, on_data: Callable[[bytes, int], None], name: str = "pty") -> None:
        self.pty = pty
        self._on_data = on_data
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            if not self.pty.wait_readable(POLL_S):
                continue
            try:
                data = os.read(self.pty.master, READ_CHUNK)
            except OSError:
                # The slave's last holder closed it (the serial stage reopening): wait, then read on.
                if self._stop.wait(POLL_S):
                    return
                continue
            if data:
                self._on_data(data, time.monotonic_ns())

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(1.0)
