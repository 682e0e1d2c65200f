"""The world's end of the UART: a pty whose master the world holds, published under a stable link.

The serial stage opens the link as it would ``/dev/ttyACM0`` and writes real bytes; the world reads
them here and feeds them to the firmware, and writes the firmware's lines (ready, STAT) back. Both
directions are non-blocking, so a frozen serial stage (the watchdog test) never stalls the world:
lines it does not read are dropped when the pty's buffer is full, as a UART would overrun.
"""

from __future__ import annotations

import contextlib
import os
import select
import tty
from pathlib import Path


class WorldPty:
    def __init__(self, link: Path) -> None:
        self.link = link
        self.master, self._slave = os.openpty()
        tty.setraw(self._slave)
        os.set_blocking(self.master, False)
        self.device = os.ttyname(self._slave)
        link.parent.mkdir(parents=True, exist_ok=True)
        if link.is_symlink() or link.exists():
            link.unlink()
        link.symlink_to(self.device)
        self.bytes_in = 0
        self.bytes_dropped = 0

    def read(self) -> bytes:
        """Everything the serial stage has written so far (b"" if nothing)."""
        chunks = []
        while True:
            try:
                data = os.read(self.master, 65536)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:
                break
            if not data:
                break
            chunks.append(data)
        out = b"".join(chunks)
        self.bytes_in += len(out)
        return out

    def wait_readable(self, timeout_s: float) -> bool:
        ready, _, _ = select.select([self.master], [], [], max(0.0, timeout_s))
        return bool(ready)

    def write(self, data: bytes) -> None:
        """Lines for the serial stage; what does not fit is dropped."""
        if not data:
            return
        try:
            sent = os.write(self.master, data)
        except (BlockingIOError, InterruptedError):
            sent = 0
        except OSError:
            sent = 0
        self.bytes_dropped += len(data) - sent

    def close(self) -> None:
        for fd in (self._slave, self.master):
            with contextlib.suppress(OSError):
                os.close(fd)
        with contextlib.suppress(OSError):
            if self.link.is_symlink():
                self.link.unlink()
