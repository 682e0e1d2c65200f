"""Samples a run's processes from /proc while it runs: CPU time four times a second, memory twice.

CPU per frame is then the CPU used between two samples inside the steady part of the run, divided by
the frames decided between them; memory is each process's last reading inside that part (late in the
run, so every buffer and cache is at its working size, and before any process starts to shut down).
A process is also read as soon as it is first seen, so even a short-lived one has a reading. The
footprint (distinct resident pages of all the processes, see ``procfs``) costs about 25 ms a process,
so it is read every two seconds only, once for both totals (with and without the launchers), and
only as root; a reading counts only once every process the run has is in it (board A starts after
board B is live).
"""

from __future__ import annotations

import os
import threading
import time
from dataclasses import dataclass, field

from lanepilot.perf.procfs import (
    LAUNCHER,
    Memory,
    cpu_seconds,
    distinct_kb,
    memory,
    pipeline_processes,
    resident_frames,
)

CPU_PERIOD_S = 0.25
"""Reading every thread's schedstat of a dozen processes costs the suite CPU on the cores it measures;
four times a second is plenty, since frames are counted between the exact sample times."""
MEMORY_EVERY = 2
FOOTPRINT_EVERY = 8


@dataclass
class CpuSample:
    t_ns: int
    cpu: dict[str, float]


@dataclass
class Samples:
    cpu: list[CpuSample] = field(default_factory=list)
    memory: dict[str, list[tuple[int, Memory]]] = field(default_factory=dict)
    """Process -> (time, reading), oldest first."""
    pids: dict[str, int] = field(default_factory=dict)
    footprint: list[tuple[int, frozenset[str], int, int | None]] = field(default_factory=list)
    """(time, processes read, kB of all of them, kB without the launchers), oldest first."""

    def footprint_in(self, start_ns: int, end_ns: int, in_process: bool) -> int | None:
        """The latest footprint read in the steady part (between the two times) that read every process
        with a memory reading by its end; the launchers count only when they are the pipeline."""
        present = set(self.memory_at(end_ns))
        before = [(everything, stages) for t, keys, everything, stages in self.footprint
                  if start_ns <= t <= end_ns and keys >= present]
        if not before:
            return None
        return before[-1][0] if in_process else before[-1][1]

    def memory_at(self, t_ns: int) -> dict[str, Memory]:
        """Each process's latest reading taken no later than ``t_ns``."""
        found = {}
        for key, readings in self.memory.items():
            before = [m for t, m in readings if t <= t_ns]
            if before:
                found[key] = before[-1]
        return found


def process_key(role: str, board: str) -> str:
    """Stage names are unique across boards; the hub and launcher are not, so they carry the board."""
    if board == "single" or role not in ("hub", LAUNCHER):
        return role
    return f"{role}-{board}"


class Sampler:
    def __init__(self) -> None:
        self.samples = Samples()
        self._launchers: dict[str, int] = {}
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._thread = threading.Thread(target=self._loop, name="sampler", daemon=True)
        self._root = os.geteuid() == 0

    def watch(self, board: str, launcher_pid: int) -> None:
        with self._lock:
            self._launchers[board] = launcher_pid
        if not self._thread.is_alive():
            self._thread.start()

    def _processes(self) -> dict[str, int]:
        with self._lock:
            launchers = dict(self._launchers)
        found: dict[str, int] = {}
        for board, pid in launchers.items():
            for role, child in pipeline_processes(pid).items():
                found[process_key(role, board)] = child
        return found

    def _loop(self) -> None:
        tick = 0
        while not self._stop.wait(CPU_PERIOD_S):
            processes = self._processes()
            now = time.monotonic_ns()
            cpu = {key: s for key, pid in processes.items() if (s := cpu_seconds(pid)) is not None}
            self.samples.cpu.append(CpuSample(now, cpu))
            self.samples.pids.update(processes)
            for key, pid in processes.items():
                if (tick % MEMORY_EVERY == 0 or key not in self.samples.memory) and (m := memory(pid)) is not None:
                    self.samples.memory.setdefault(key, []).append((now, m))
            if tick % FOOTPRINT_EVERY == FOOTPRINT_EVERY - 1 and self._root:
                self._read_footprint(now, processes)
            tick += 1

    def _read_footprint(self, now: int, processes: dict[str, int]) -> None:
        frames = {key: resident_frames(pid) for key, pid in processes.items()}
        if not frames or any(f is None for f in frames.values()):
            return
        everything = distinct_kb(f for f in frames.values() if f is not None)
        stages = distinct_kb(f for key, f in frames.items() if f is not None and not key.startswith(LAUNCHER))
        self.samples.footprint.append((now, frozenset(processes), everything, stages))

    def close(self) -> Samples:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(2.0)
        return self.samples
