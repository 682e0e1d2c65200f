"""Unpaced capture across processes: keep a few frames in flight, never flood the pipeline.

In one process, an unpaced source reads the next frame when the previous one has been decided. Across
stage processes the same rule, applied literally, would waste the second core; applied not at all
(publish as fast as the source reads) it floods the bus: on two cores the capture process spins on a
core of its own, every stage decodes frames it then overwrites, and fewer frames come out than in one
process (measured: 2000 frames/s in, 200 out). So an unpaced capture stage keeps at most
``MAX_IN_FLIGHT`` frames ahead of the newest frame the serial stage has decided: the source stays
always ready, the stages overlap on both cores, and the frames/s out is the pipeline's own.

A decision that never comes (a stage restarting, board B not up yet) only delays the next frame by
``STALL_S``: an unpaced run slows down, it never stops.
"""

from __future__ import annotations

import time
from typing import Protocol

from lanepilot.base.messages import SerialDecision

MAX_IN_FLIGHT = 2
"""Frames captured but not yet decided. Two let the stages overlap; more only queue in front of the
slowest stage, get overwritten there and waste the CPU spent on them (measured on two cores, peer
topology, frames/s out: 403 with 2, 369 with 3, 341 with 4; see perf/README.md)."""
STALL_S = 0.1


class DecisionInbox(Protocol):
    def take(self, timeout: float | None) -> tuple[SerialDecision, int] | None: ...


class InFlightWindow:
    """Blocks an unpaced capture until frame ``next_id`` is at most ``depth`` frames ahead of serial."""

    def __init__(self, decisions: DecisionInbox, depth: int = MAX_IN_FLIGHT, stall_s: float = STALL_S) -> None:
        self._decisions = decisions
        self.depth = depth
        self.stall_s = stall_s
        self.decided = 0
        self.stalls = 0

    def wait_turn(self, next_id: int) -> None:
        deadline = time.monotonic() + self.stall_s
        while next_id - self.decided > self.depth:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                self.stalls += 1
                return
            item = self._decisions.take(timeout=remaining)
            if item is not None:
                self.decided = max(self.decided, item[0].header.frame_id)
