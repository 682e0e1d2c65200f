"""One ``lanepilot run`` under measurement: the command line, the process, and its log read as it comes.

The launcher's log carries two facts the suite needs: the moment all stages are live (the line
``all N stages up``, stamped here when it arrives, to the millisecond the log's own clock lacks) and
the ``run summary`` line with the bytes per message on each topic and the frames captured. A third,
the ``start-up`` line, says when each process came up: the start-up's critical path.
"""

from __future__ import annotations

import collections
import os
import re
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from lanepilot.launch.startup import STARTUP_MARK, parse_startup

LIVE_LINE = re.compile(r"all \d+ stages up")
SUMMARY_MARK = "run summary:"
BYTES = re.compile(r"(\w+) (\d+) B/msg")
CAPTURED = re.compile(r"frames captured (\d+)")
TAIL_LINES = 40


@dataclass(frozen=True)
class Pacing:
    """How the source is paced: a rate in frames/s, or None for unpaced (as fast as the pipeline goes)."""

    fps: float | None

    @property
    def name(self) -> str:
        return "max" if self.fps is None else f"{self.fps:g}fps"

    def flags(self) -> list[str]:
        return ["--max-rate"] if self.fps is None else ["--fps", f"{self.fps:g}"]


@dataclass
class Summary:
    frames_captured: int | None = None
    bytes_per_msg: dict[str, int] = field(default_factory=dict)


def parse_summary(line: str) -> Summary:
    summary = Summary()
    if (match := CAPTURED.search(line)) is not None:
        summary.frames_captured = int(match.group(1))
    summary.bytes_per_msg = {topic: int(n) for topic, n in BYTES.findall(line)}
    return summary


def run_command(*args: str) -> list[str]:
    return [sys.executable, "-m", "lanepilot.cli", "run", "--quiet", *args]


class Launch:
    """A started process whose stderr a thread reads line by line."""

    def __init__(self, argv: list[str], run_dir: Path) -> None:
        env = {**os.environ, "XDG_RUNTIME_DIR": str(run_dir), "PYTHONUNBUFFERED": "1"}
        self.started_ns = time.monotonic_ns()
        self.proc = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                     stderr=subprocess.PIPE, env=env)
        self.live_ns: int | None = None
        self.startup_s: dict[str, float] = {}
        """The launcher's start-up line: process -> seconds after the launch it came up."""
        self.summary = Summary()
        self.tail: collections.deque[str] = collections.deque(maxlen=TAIL_LINES)
        self._live = threading.Event()
        self._reader = threading.Thread(target=self._read, name="stderr", daemon=True)
        self._reader.start()

    @property
    def pid(self) -> int:
        return self.proc.pid

    def _read(self) -> None:
        if self.proc.stderr is None:
            return
        for raw in self.proc.stderr:
            now = time.monotonic_ns()
            line = raw.decode(errors="replace").rstrip()
            self.tail.append(line)
            if self.live_ns is None and LIVE_LINE.search(line):
                self.live_ns = now
                self._live.set()
            if SUMMARY_MARK in line:
                self.summary = parse_summary(line)
            if STARTUP_MARK in line:
                self.startup_s = parse_startup(line)

    def wait_live(self, timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self._live.wait(0.1):
                return True
            if self.proc.poll() is not None:
                return False
        return False

    def wait(self, timeout_s: float) -> int:
        code = self.proc.wait(timeout_s)
        self._reader.join(5.0)
        return code

    def stop(self, timeout_s: float = 20.0) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
        return self.wait(timeout_s)

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(10)

    def log_tail(self) -> str:
        return "\n".join(self.tail)
