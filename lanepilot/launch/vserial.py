"""The launcher's virtual serial port: a pty whose master it owns and drains.

Without hardware the serial stage still writes real bytes through a real tty. The launcher keeps the
master, decodes what arrives exactly as the firmware would (for the status line), and publishes the
slave under a stable path, so a user can also watch it with any terminal program.
"""

from __future__ import annotations

from pathlib import Path

from lanepilot.base.protocol import Decoder
from lanepilot.base.pty import Pty, PtyDrain


class VirtualSerialPort:
    def __init__(self, link_path: Path, protocol: str) -> None:
        self.link_path = link_path
        self.decoder = Decoder(protocol)
        self.last_value: int | None = None
        self.values_seen = 0
        self.bytes_seen = 0
        self._pty = Pty(link_path, hold_slave=True)
        self.device = self._pty.device
        self._drain = PtyDrain(self._pty, self._on_data, name="vserial")

    @property
    def path(self) -> str:
        return str(self.link_path)

    def _on_data(self, data: bytes, _arrived_ns: int) -> None:
        self.bytes_seen += len(data)
        for value in self.decoder.feed(data):
            self.last_value = value
            self.values_seen += 1

    def close(self) -> None:
        self._drain.stop()
        self._pty.close()
