"""Samples a run's processes from /proc while it runs: CPU time four times a second, memory twice.

CPU per frame is then the CPU used between two samples inside the steady part of the run, divided by
the frames decided between them; memory is each process's last reading inside that part (late in the
run, so every buffer and cache is at its working size, and before any process starts to shut down).
A process is also read as soon as it is first seen, so even a short-lived one has a reading. The
footprint (distinct resident pages of all the processes, see ``procfs``) costs about 25 ms a process,
so it is read every two seconds only (every second in a quick run, ``Lengths.footprint_s``), in a
thread of its own so that its cost never spaces out the CPU samples, once for both totals (with and
without the launchers), and only as root; a reading counts only once every process the run has is in
it (board A starts after board B is live). Each footprint reading carries the
PSS and RSS of its processes read with their page frames (``procfs.snapshot``), not the twice-a-second
readings, which are a tick or more away from it: only figures of the same moment can be set against
each other.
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
    snapshot,
)

CPU_PERIOD_S = 0.25
"""Reading every thread's schedstat of a dozen processes costs the suite CPU on the cores it measures;
four times a second is plenty, since frames are counted between the exact sample times."""
MEMORY_EVERY = 2


@dataclass
class CpuSample:
    t_ns: int
    cpu: dict[str, float]


@dataclass(frozen=True)
class FootprintReading:
    t_ns: int
    memory: dict[str, Memory]
    """Process -> its PSS and RSS, read with its page frames."""
    everything_kb: int
    """Distinct resident pages of all the processes, launchers included."""
    stages_kb: int
    """The same without the launchers."""

    def total(self, in_process: bool) -> tuple[int, Memory]:
        """The footprint and the summed PSS and RSS of the same processes: all of them in process,
        without the launchers otherwise."""
        counted = [m for key, m in self.memory.items() if in_process or not key.startswith(LAUNCHER)]
        return (self.everything_kb if in_process else self.stages_kb,
                Memory(pss_kb=sum(m.pss_kb for m in counted), rss_kb=sum(m.rss_kb for m in counted)))


@dataclass
class Samples:
    cpu: list[CpuSample] = field(default_factory=list)
    memory: dict[str, list[tuple[int, Memory]]] = field(default_factory=dict)
    """Process -> (time, reading), oldest first."""
    pids: dict[str, int] = field(default_factory=dict)
    footprint: list[FootprintReading] = field(default_factory=list)
    """Oldest first."""

    def footprint_in(self, start_ns: int, end_ns: int) -> FootprintReading | None:
        """The latest footprint read in the steady part (between the two times) that read every process
        with a memory reading by its end."""
        present = set(self.memory_at(end_ns))
        inside = [f for f in self.footprint if start_ns <= f.t_ns <= end_ns and set(f.memory) >= present]
        return inside[-1] if inside else None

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
    def __init__(self, footprint_s: float = 2.0) -> None:
        self.footprint_s = footprint_s
        self.samples = Samples()
        self._launchers: dict[str, int] = {}
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._threads = [threading.Thread(target=self._loop, name="sampler", daemon=True)]
        if os.geteuid() == 0:  # page frame numbers need root
            self._threads.append(threading.Thread(target=self._footprint_loop, name="footprint", daemon=True))
        self._started = False

    def watch(self, board: str, launcher_pid: int) -> None:
        with self._lock:
            self._launchers[board] = launcher_pid
            start, self._started = not self._started, True
        if start:
            for thread in self._threads:
                thread.start()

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
            tick += 1

    def _footprint_loop(self) -> None:
        wait = self.footprint_s
        while not self._stop.wait(wait):
            start = time.monotonic_ns()
            self._read_footprint(start, self._processes())
            wait = max(0.0, self.footprint_s - (time.monotonic_ns() - start) / 1e9)

    def _read_footprint(self, now: int, processes: dict[str, int]) -> None:
        read = {key: snapshot(pid) for key, pid in processes.items()}
        snaps = {key: s for key, s in read.items() if s is not None}
        if not snaps or len(snaps) < len(read) or self._stop.is_set():
            return
        everything = distinct_kb(s.frames for s in snaps.values())
        stages = distinct_kb(s.frames for key, s in snaps.items() if not key.startswith(LAUNCHER))
        self.samples.footprint.append(
            FootprintReading(now, {key: s.memory for key, s in snaps.items()}, everything, stages))

    def close(self) -> Samples:
        self._stop.set()
        for thread in self._threads:
            if thread.is_alive():
                thread.join(5.0)
        return self.samples
