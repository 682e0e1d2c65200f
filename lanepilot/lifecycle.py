"""Process lifecycle shared by every stage: logging, signals, and dying with the launcher.

A stage is started by the launcher as a fresh interpreter (never forked after Zenoh is open). It asks
the kernel for SIGTERM when its parent dies (PR_SET_PDEATHSIG), so a killed launcher leaves no orphans,
and turns SIGINT/SIGTERM into a stop flag so every stage leaves through its own clean-up path.
"""

from __future__ import annotations

import ctypes
import logging
import os
import signal
import sys
import threading
from types import FrameType

PARENT_ENV = "LANEPILOT_PARENT_PID"
_PR_SET_PDEATHSIG = 1

log = logging.getLogger(__name__)


class StartupError(RuntimeError):
    """A stage cannot start (bad source, port, config); its message is the one line the user sees."""


def setup_logging(name: str, level: str | None = None) -> None:
    level_name = (level or os.environ.get("LANEPILOT_LOG", "INFO")).upper()
    logging.basicConfig(
        level=getattr(logging, level_name, logging.INFO),
        format=f"%(asctime)s {name:>10} %(levelname).1s %(message)s",
        datefmt="%H:%M:%S",
        stream=sys.stderr,
    )


def die_with_parent() -> None:
    """SIGTERM this process when the launcher goes away; exit now if it already has."""
    parent = os.environ.get(PARENT_ENV)
    if parent is None or not sys.platform.startswith("linux"):
        return
    libc = ctypes.CDLL(None, use_errno=True)
    libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
    if os.getppid() != int(parent):
        raise SystemExit(0)


class StopFlag:
    """Set by SIGINT/SIGTERM; stage loops poll or wait on it."""

    def __init__(self) -> None:
        self.event = threading.Event()
        self.signal: int | None = None
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._handle)

    def _handle(self, signum: int, _frame: FrameType | None) -> None:
        self.signal = signum
        self.event.set()

    def is_set(self) -> bool:
        return self.event.is_set()

    def wait(self, timeout: float | None) -> bool:
        return self.event.wait(timeout)

    def set(self) -> None:
        self.event.set()
