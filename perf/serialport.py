"""The suite's own serial port: a pty whose master a thread drains, noting when the first byte came.

Each run writes its commands to a pty the suite owns rather than to the launcher's virtual port, so
the in-process and multi-process runs do the same serial I/O and no process under measurement spends
CPU decoding its own output.
"""

from __future__ import annotations

import os
import select
import threading
import time
import tty


class DrainedPty:
    def __init__(self) -> None:
        self.master, slave = os.openpty()
        tty.setraw(slave)
        self.path = os.ttyname(slave)
        os.close(slave)
        self.first_byte_ns: int | None = None
        self.bytes = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._drain, name="pty", daemon=True)
        self._thread.start()

    def _drain(self) -> None:
        while not self._stop.is_set():
            try:
                ready, _, _ = select.select([self.master], [], [], 0.05)
                data = os.read(self.master, 4096) if ready else b""
            except OSError:
                time.sleep(0.02)
                continue
            if data and self.first_byte_ns is None:
                self.first_byte_ns = time.monotonic_ns()
            self.bytes += len(data)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(1.0)
        try:
            os.close(self.master)
        except OSError:
            pass
