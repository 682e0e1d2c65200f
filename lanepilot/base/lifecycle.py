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
from typing import ClassVar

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
    """Set by SIGINT/SIGTERM (or ``set``); stage loops poll ``is_set`` or block in ``wait``.

    The Python-level signal handler only records the signal: taking the Event's lock there would
    deadlock when the signal lands while the main thread is inside ``Event.wait`` holding that very
    lock. Instead the C-level handler writes to a wakeup pipe, and a small thread turns that into
    ``event.set()``, so waits in any thread wake at once.
    """

    _instances: ClassVar[list[StopFlag]] = []
    _installed: ClassVar[bool] = False

    def __init__(self) -> None:
        self.event = threading.Event()
        self.signal: int | None = None
        StopFlag._instances.append(self)
        if not StopFlag._installed:
            StopFlag._install()

    @classmethod
    def _install(cls) -> None:
        """Once per process: the handlers, the wakeup pipe and its watcher thread."""
        read_fd, write_fd = os.pipe()
        os.set_blocking(write_fd, False)
        signal.set_wakeup_fd(write_fd, warn_on_full_buffer=False)
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, cls._handle)
        threading.Thread(target=cls._watch, args=(read_fd,), name="signals", daemon=True).start()
        cls._installed = True

    @classmethod
    def _handle(cls, signum: int, _frame: FrameType | None) -> None:
        for flag in cls._instances:
            flag.signal = signum

    @classmethod
    def _watch(cls, read_fd: int) -> None:
        while True:
            try:
                data = os.read(read_fd, 64)
            except OSError:
                return
            if not data:
                return
            if any(b in (signal.SIGINT, signal.SIGTERM) for b in data):
                for flag in cls._instances:
                    flag.signal = flag.signal or data[-1]
                    flag.event.set()

    def is_set(self) -> bool:
        return self.event.is_set() or self.signal is not None

    def wait(self, timeout: float | None) -> bool:
        if self.is_set():
            return True
        return self.event.wait(timeout)

    def set(self) -> None:
        self.event.set()
