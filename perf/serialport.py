"""The suite's own serial port: a pty whose master a thread drains, noting when the first byte came.

Each run writes its commands to a pty the suite owns rather than to the launcher's virtual port, so
the in-process and multi-process runs do the same serial I/O and no process under measurement spends
CPU decoding its own output.
"""

from __future__ import annotations

from lanepilot.base.pty import Pty, PtyDrain


class DrainedPty:
    def __init__(self) -> None:
        self._pty = Pty(hold_slave=False)
        self.path = self._pty.device
        self.first_byte_ns: int | None = None
        self.bytes = 0
        self._drain = PtyDrain(self._pty, self._on_data)

    def _on_data(self, data: bytes, arrived_ns: int) -> None:
        if self.first_byte_ns is None:
            self.first_byte_ns = arrived_ns
        self.bytes += len(data)

    def close(self) -> None:
        self._drain.stop()
        self._pty.close()
