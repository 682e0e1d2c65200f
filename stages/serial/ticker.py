"""The serial stage's clock for callers that hand it steering directly (in-process mode).

The stage process ticks between messages in its own loop. A caller whose thread also captures and
processes frames cannot: a camera read that hangs would then hang the keepalive and the stale stop
with it, which is exactly when the stop is needed. So a thread of its own ticks the stage, under a
lock that the caller's thread takes for each steering message.
"""

from __future__ import annotations

import threading
from collections.abc import Iterator
from contextlib import contextmanager

from lanepilot.stages.serial.stage import SerialStage

MAX_WAIT_S = 0.05


class SerialTicker:
    def __init__(self, stage: SerialStage) -> None:
        self.stage = stage
        self.ticks = 0
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="serial-tick", daemon=True)

    def __enter__(self) -> SerialTicker:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()

    @contextmanager
    def held(self) -> Iterator[SerialStage]:
        """The stage, with no tick running meanwhile."""
        with self._lock:
            yield self.stage

    def _run(self) -> None:
        while True:
            with self._lock:
                wait = min(self.stage.wait_s(), MAX_WAIT_S)
            if self._stop.wait(wait):
                return
            with self._lock:
                self.stage.poll()
                self.stage.tick()
                self.ticks += 1
