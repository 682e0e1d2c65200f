"""The launcher's virtual serial port: a pty whose master it owns and drains.

Without hardware the serial stage still writes real bytes through a real tty. The launcher keeps the
master, decodes what arrives exactly as the firmware would (for the status line), and publishes the
slave under a stable path, so a user can also watch it with any terminal program.
"""

from __future__ import annotations

import logging
import os
import select
import threading
import tty
from pathlib import Path

from lanepilot.base.protocol import Decoder

log = logging.getLogger(__name__)


class VirtualSerialPort:
    def __init__(self, link_path: Path, protocol: str) -> None:
        self.link_path = link_path
        self.decoder = Decoder(protocol)
        self.last_value: int | None = None
        self.values_seen = 0
        self.bytes_seen = 0
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)
        self.device = os.ttyname(self._slave)
        link_path.parent.mkdir(parents=True, exist_ok=True)
        if link_path.is_symlink() or link_path.exists():
            link_path.unlink()
        link_path.symlink_to(self.device)
        self._closed = threading.Event()
        self._thread = threading.Thread(target=self._drain, name="vserial", daemon=True)
        self._thread.start()

    @property
    def path(self) -> str:
        return str(self.link_path)

    def _drain(self) -> None:
        while not self._closed.is_set():
            try:
                ready, _, _ = select.select([self._master], [], [], 0.2)
                if not ready:
                    continue
                data = os.read(self._master, 4096)
            except (OSError, ValueError):
                if self._closed.wait(0.05):
                    return
                continue
            if not data:
                continue
            self.bytes_seen += len(data)
            for value in self.decoder.feed(data):
                self.last_value = value
                self.values_seen += 1

    def close(self) -> None:
        self._closed.set()
        for fd in (self._slave, self._master):
            try:
                os.close(fd)
            except OSError:
                pass
        try:
            if self.link_path.is_symlink():
                self.link_path.unlink()
        except OSError as error:
            log.debug("cannot remove %s: %s", self.link_path, error)
