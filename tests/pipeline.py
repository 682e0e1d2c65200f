"""Helpers for end-to-end tests: a test-owned pty, a lanepilot run in a subprocess, bus probes."""

from __future__ import annotations

import fcntl
import json
import os
import signal
import socket
import subprocess
import sys
import termios
import threading
import time
import uuid
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import zenoh

from lanepilot.base.messages import Stats
from lanepilot.base.protocol import Decoder
from lanepilot.base.pty import Pty, PtyDrain
from lanepilot.bus.session import BusConfig, open_stage_session

T = TypeVar("T")


def wait_until(predicate: Callable[[], T], timeout: float, interval: float = 0.05) -> T:
    """Polls ``predicate`` until it returns something true or ``timeout`` seconds pass; returns its last
    value, so ``assert wait_until(...)`` fails only once the deadline is gone. A loaded machine makes
    things slower, never wrong: wait for what must happen, not for a fixed time."""
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value or time.monotonic() >= deadline:
            return value
        time.sleep(interval)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class TestPty:
    """A pty whose master the test reads; the slave is reached through a stable symlink."""

    __test__ = False

    def __init__(self, link: Path, protocol: str = "framed") -> None:
        self.link = link
        self.protocol = protocol
        self.values: list[tuple[float, int]] = []
        self.raw = bytearray()
        self._lock = threading.Lock()
        self.open()

    def open(self) -> None:
        """A new pty at the same link (a port that went away and came back, as a reset board's does)."""
        self._pty = Pty(self.link, hold_slave=False)
        self.master = self._pty.master
        self.decoder = Decoder(self.protocol)
        self._drain = PtyDrain(self._pty, self._on_data, name="test-pty")

    def _on_data(self, data: bytes, arrived_ns: int) -> None:
        now = arrived_ns / 1e9
        with self._lock:
            self.raw.extend(data)
            for value in self.decoder.feed(data):
                self.values.append((now, value))

    def close(self) -> None:
        self._drain.stop()
        self._pty.close()

    def snapshot(self) -> list[tuple[float, int]]:
        with self._lock:
            return list(self.values)

    def wait_for(self, predicate: Callable[[list[tuple[float, int]]], bool], timeout: float) -> bool:
        return bool(wait_until(lambda: predicate(self.snapshot()), timeout))

    def pending(self) -> int:
        """Bytes written to the slave that the reader has not read yet."""
        try:
            return int.from_bytes(fcntl.ioctl(self.master, termios.FIONREAD, b"\0\0\0\0"), sys.byteorder)
        except OSError:
            return 0

    def drain(self, quiet: float = 0.3, timeout: float = 10.0) -> bool:
        """Once every writer is gone: wait until nothing is left unread and nothing new has been read for
        ``quiet`` seconds, so the values seen are all the values written."""
        seen, since = -1, time.monotonic()

        def settled() -> bool:
            nonlocal seen, since
            with self._lock:
                size = len(self.raw)
            if self.pending() or size != seen:
                seen, since = size, time.monotonic()
                return False
            return time.monotonic() - since >= quiet

        return bool(wait_until(settled, timeout))


class Run:
    """``lanepilot run`` as a subprocess on its own router port and vehicle name."""

    def __init__(self, tmp: Path, *args: str, serial: TestPty | None = None, vehicle: str | None = None,
                 wrap: Callable[[list[str]], list[str]] | None = None, label: str = "") -> None:
        self.port = free_port()
        self.vehicle = vehicle or f"t{uuid.uuid4().hex[:8]}"
        run_dir = tmp / label if label else tmp
        run_dir.mkdir(parents=True, exist_ok=True)
        self.trace = run_dir / "trace.jsonl"
        self.stderr_path = run_dir / "stderr.log"
        cmd = [sys.executable, "-m", "lanepilot.cli", "run", "--quiet", "--vehicle", self.vehicle,
               "--router", f"tcp/127.0.0.1:{self.port}", "--trace", str(self.trace), *args]
        if serial is not None:
            cmd += ["--serial", str(serial.link), "--armed", "--set", "serial.ready_timeout_s=0.1"]
        env = {**os.environ, "XDG_RUNTIME_DIR": str(run_dir)}
        self._stderr = self.stderr_path.open("wb")
        self.proc = subprocess.Popen(wrap(cmd) if wrap else cmd, stderr=self._stderr, stdout=subprocess.DEVNULL,
                                     env=env)

    @property
    def bus(self) -> BusConfig:
        return BusConfig(router_endpoint=f"tcp/127.0.0.1:{self.port}")

    def wait(self, timeout: float) -> int:
        return self.proc.wait(timeout)

    def stop(self, sig: int = signal.SIGTERM, timeout: float = 20) -> int:
        """Signal the launcher and wait; a launcher that does not stop in time is killed, and that fails."""
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
        try:
            return self.wait(timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(10)
            raise AssertionError(f"lanepilot did not stop within {timeout} s of {signal.Signals(sig).name}") from None

    def stderr(self) -> str:
        if not self._stderr.closed:
            self._stderr.flush()
        return self.stderr_path.read_text(errors="replace")

    def trace_records(self) -> list[dict[str, Any]]:
        if not self.trace.exists():
            return []
        return [json.loads(line) for line in self.trace.read_text().splitlines() if line.strip()]

    def wait_for_log(self, needle: str, timeout: float, after: int = 0) -> bool:
        """Whether ``needle`` occurs in the log more than ``after`` times within ``timeout`` seconds."""
        return bool(wait_until(lambda: self.stderr().count(needle) > after, timeout))

    def wait_up(self, timeout: float = 60) -> None:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if "all " in self.stderr() and "stages up" in self.stderr():
                return
            if self.proc.poll() is not None:
                raise AssertionError(f"lanepilot exited early ({self.proc.returncode}):\n{self.stderr()}")
            time.sleep(0.1)
        raise AssertionError(f"lanepilot did not come up:\n{self.stderr()}")

    def children(self) -> dict[str, int]:
        """Stage name -> pid, from /proc: direct children of the launcher."""
        found: dict[str, int] = {}
        for entry in Path("/proc").iterdir():
            if not entry.name.isdigit():
                continue
            try:
                stat = (entry / "stat").read_text()
                cmdline = (entry / "cmdline").read_bytes().split(b"\0")
            except OSError:
                continue
            ppid = int(stat.rsplit(")", 1)[1].split()[1])
            if ppid != self.proc.pid:
                continue
            for part in cmdline:
                text = part.decode(errors="replace")
                if text.startswith("lanepilot."):
                    found[text.split(".")[-2] if text.endswith(".node") else text.split(".")[-1]] = int(entry.name)
        return found

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(10)
        self._stderr.close()


class StatsProbe:
    """Collects the stages' 1 Hz stats reports over the run's bus."""

    def __init__(self, bus: BusConfig, vehicle: str) -> None:
        self.latest: dict[str, dict[str, Any]] = {}
        self.reports: dict[str, int] = {}
        """Stage -> how many reports came so far."""
        self.session = open_stage_session(bus)
        self._sub = self.session.declare_subscriber(f"lanepilot/{vehicle}/stats/*", self._on)

    def _on(self, sample: zenoh.Sample) -> None:
        stats = json.loads(Stats.decode(sample.payload.to_bytes()).json)
        self.latest[stats["stage"]] = stats
        self.reports[stats["stage"]] = self.reports.get(stats["stage"], 0) + 1

    def close(self) -> None:
        self._sub.undeclare()
        self.session.close()
