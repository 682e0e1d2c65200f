"""The start gate: the launcher starts capture together with the stages downstream of it, and capture
waits for the launcher's go before its first frame.

So the source's start-up (its imports, opening the camera or the video, joining the bus) runs while
the others start, not after them, and still no frame is sent before every consumer listens. The go
is a line on capture's stdin; end of file (the launcher gone) means stop.
"""

from __future__ import annotations

import os
import select
import sys

from lanepilot.base.lifecycle import StopFlag

START_GATE_ENV = "LANEPILOT_START_GATE"
POLL_S = 0.1


def wait_for_go(stop: StopFlag) -> bool:
    """True once the launcher says go (at once when started without a gate); False to stop instead."""
    if os.environ.get(START_GATE_ENV) != "1":
        return True
    while not stop.is_set():
        readable, _, _ = select.select([sys.stdin], [], [], POLL_S)
        if readable:
            return bool(sys.stdin.readline())
    return False
