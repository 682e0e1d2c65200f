"""The firmware's ELF under simavr (``firmware/sim/lp_sim.c``), its UART on a pty, for tests of the real
image: ``SimProcess`` starts and reads it, ``MotorSample`` is one line of its motor output.
"""

from __future__ import annotations

import logging
import os
import subprocess
import tempfile
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from lanepilot.firmware.toolchain import FirmwareError

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class MotorSample:
    """One ``MOT`` line of the harness: motor pin state at a simulated time."""

    t_us: int
    left: int
    right: int
    left_dir: str  # INA, INB as "10" (forward), "01" (reverse), "00" (brake/stop)
    right_dir: str
    left_en: str
    right_en: str

    @classmethod
    def parse(cls, line: str) -> MotorSample:
        f = dict(kv.split("=", 1) for kv in line.split()[1:])
        return cls(int(f["t_us"]), int(f["l"]), int(f["r"]), f["la"] + f["lb"], f["ra"] + f["rb"], f["le"], f["re"])


class SimProcess:
    """The firmware ELF running under ``lp_sim``, its UART on a pty.

    Simulated time (``t_us`` in the harness output) is the clock for anything the firmware times; the wall
    clock is only used for timeouts. With ``speed=1`` the simulator is throttled to real time, so a sender
    pacing itself by the wall clock (the serial stage's keepalive) looks the same to the firmware as on a
    board.
    """

    def __init__(self, sim: Path, elf: Path, *, speed: float = 1.0, paper_jumper: bool = False,
                 link: Path | None = None, extra: Sequence[str] = ()) -> None:
        cmd = [str(sim), "--speed", str(speed), *extra]
        if paper_jumper:
            cmd.append("--paper-jumper")
        if link is not None:
            cmd += ["--link", str(link)]
        cmd.append(str(elf))
        # stderr goes to a file, never a pipe nobody drains (a full pipe would stall the simulation).
        self._stderr = tempfile.TemporaryFile(mode="w+")
        self._proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=self._stderr, text=True)
        self._lines: list[str] = []
        self._stderr_text = ""
        self._cond = threading.Condition()
        self._reader = threading.Thread(target=self._read, name="lp_sim-stdout", daemon=True)
        self._reader.start()
        self._fd: int | None = None
        try:
            first = self.wait_for(lambda line: line.startswith("PTY "), timeout=10.0)
        except TimeoutError:
            self.close()
            err = (self._stderr_text or "no output").strip().splitlines()[-1:]
            raise FirmwareError(f"lp_sim did not start: {err[0] if err else 'no output'}") from None
        self.pty = first.split(" ", 1)[1]
        self._fd = os.open(self.pty, os.O_RDWR | os.O_NOCTTY)

    def _read(self) -> None:
        assert self._proc.stdout is not None
        for raw in self._proc.stdout:
            with self._cond:
                self._lines.append(raw.rstrip("\n"))
                self._cond.notify_all()
        with self._cond:
            self._cond.notify_all()

    @property
    def lines(self) -> list[str]:
        """Every line the harness has printed so far."""
        with self._cond:
            return list(self._lines)

    def mark(self) -> int:
        """A position in the output; ``since(mark)`` and ``wait_for(..., start=mark)`` look after it."""
        with self._cond:
            return len(self._lines)

    def since(self, mark: int) -> list[str]:
        """Lines printed after ``mark``."""
        with self._cond:
            return self._lines[mark:]

    def wait_for(self, pred: Callable[[str], bool], timeout: float = 5.0, start: int = 0) -> str:
        """The first line from ``start`` on matching ``pred``; raises TimeoutError (wall clock)."""
        deadline = time.monotonic() + timeout
        i = start
        with self._cond:
            while True:
                while i < len(self._lines):
                    if pred(self._lines[i]):
                        return self._lines[i]
                    i += 1
                left = deadline - time.monotonic()
                if left <= 0 or (self._proc.poll() is not None and not self._reader.is_alive()):
                    raise TimeoutError(f"no matching line from lp_sim within {timeout:.1f} s")
                self._cond.wait(min(left, 0.1))

    def motors(self, start: int = 0) -> list[MotorSample]:
        """All ``MOT`` samples after ``start``."""
        return [MotorSample.parse(x) for x in self.since(start) if x.startswith("MOT ")]

    def write(self, data: bytes) -> None:
        """Send bytes to the firmware's UART, as the Pi would."""
        assert self._fd is not None
        view = memoryview(data)
        while view:
            n = os.write(self._fd, view)
            view = view[n:]

    def close(self) -> None:
        """Stop the simulator and release the pty."""
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None
        if self._proc.poll() is None:
            self._proc.terminate()
            try:
                self._proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self._proc.kill()
                self._proc.wait()
        self._reader.join(timeout=2)
        if not self._stderr.closed:
            self._stderr.seek(0)
            self._stderr_text = self._stderr.read()
            self._stderr.close()
        if self._proc.stdout is not None:
            self._proc.stdout.close()

    def __enter__(self) -> SimProcess:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


