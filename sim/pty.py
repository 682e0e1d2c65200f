"""The world's end of the UART: a pty whose master the world holds, published under a stable link.

The serial stage opens the link as it would ``/dev/ttyACM0`` and writes real bytes; the world reads
them here and feeds them to the firmware, and writes the firmware's lines (ready, STAT) back. Both
directions are non-blocking, so a frozen serial stage (the watchdog test) never stalls the world:
lines it does not read are dropped when the pty's buffer is full, as a UART would overrun.
"""

from __future__ import annotations

from pathlib import Path

from lanepilot.base.pty import Pty


class WorldPty:
    def __init__(self, link: Path) -> None:
        self.link = link
        self._pty = Pty(link, hold_slave=True, nonblocking=True)
        self.device = self._pty.device
        self.bytes_in = 0
        self.bytes_dropped = 0

    def read(self) -> bytes:
        """Everything the serial stage has written so far (b"" if nothing)."""
        out = self._pty.read_available()
        self.bytes_in += len(out)
        return out

    def wait_readable(self, timeout_s: float) -> bool:
        return self._pty.wait_readable(timeout_s)

    def write(self, data: bytes) -> None:
        """Lines for the serial stage; what does not fit is dropped."""
        self.bytes_dropped += len(data) - self._pty.write(data)

    def close(self) -> None:
        self._pty.close()
