"""Every few seconds, what the run's processes hold: footprint, RSS, threads, open files, CPU, /dev/shm.

The processes are the launcher and everything under it (hub and stages), found afresh at each sample,
so a restarted stage is followed under its new pid. Every pid ever seen is kept: at the end none of
them may still be alive (an orphan). The footprint (distinct resident pages of all of them, see
``procfs``) needs root; without it the report has RSS only.
"""

from __future__ import annotations

import os
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from lanepilot.launch.serialguard import process_state
from lanepilot.launch.shmjanitor import mapped_segments
from lanepilot.perf.procfs import LAUNCHER, children, cpu_seconds, footprint_kb, role_of

PROC = Path("/proc")
SHM = Path("/dev/shm")


@dataclass(frozen=True)
class ProcessReading:
    pid: int
    rss_kb: int
    threads: int
    fds: int
    cpu_s: float


@dataclass(frozen=True)
class Reading:
    t_s: float
    processes: dict[str, ProcessReading]
    """Role (launcher, hub, capture, ...) -> its reading."""
    footprint_kb: int | None
    shm_files: int
    shm_kb: int
    machine_busy_s: float | None = None
    """CPU seconds every process on the machine has used since boot (``/proc/stat``), so the report can
    tell the run's own CPU from other work beside it: a p99 that rises with it is the machine's load."""


@dataclass
class ResourceLog:
    readings: list[Reading] = field(default_factory=list)
    pids_seen: dict[int, str] = field(default_factory=dict)
    segments_mapped: set[str] = field(default_factory=set)
    """Every /dev/shm name a process of the run was seen to map: a segment left at
    the end counts against the run only if it is one of these, never another program's on the machine."""


def descendants(pid: int) -> list[int]:
    found, todo = [], [pid]
    while todo:
        for child in children(todo.pop()):
            found.append(child)
            todo.append(child)
    return found


def _status(pid: int) -> tuple[int, int] | None:
    """(VmRSS kB, Threads) from /proc/PID/status."""
    try:
        text = (PROC / str(pid) / "status").read_text()
    except OSError:
        return None
    values: dict[str, int] = {}
    for line in text.splitlines():
        key, _, rest = line.partition(":")
        if key in ("VmRSS", "Threads"):
            values[key] = int(rest.split()[0])
    if "Threads" not in values:
        return None
    return values.get("VmRSS", 0), values["Threads"]


def _fds(pid: int) -> int | None:
    try:
        return len(os.listdir(PROC / str(pid) / "fd"))
    except OSError:
        return None


def read_process(pid: int) -> ProcessReading | None:
    status, fds, cpu = _status(pid), _fds(pid), cpu_seconds(pid)
    if status is None or fds is None or cpu is None:
        return None
    return ProcessReading(pid, status[0], status[1], fds, cpu)


def shm_usage() -> tuple[int, int]:
    """(files, kB) of Zenoh's shared-memory segments in /dev/shm."""
    files = kb = 0
    try:
        entries = list(SHM.iterdir())
    except OSError:
        return 0, 0
    for entry in entries:
        if not entry.name.endswith(".zenoh"):
            continue
        try:
            kb += entry.stat().st_blocks // 2
            files += 1
        except OSError:
            continue
    return files, kb


def machine_busy_s() -> float | None:
    """Busy CPU seconds of all cores since boot: the first ``/proc/stat`` line less idle and iowait."""
    try:
        fields = [int(v) for v in (PROC / "stat").read_text().split("\n", 1)[0].split()[1:]]
    except (OSError, ValueError):
        return None
    busy = sum(fields[:8]) - fields[3] - fields[4]  # user nice system idle iowait irq softirq steal
    return busy / os.sysconf("SC_CLK_TCK")


def alive(pid: int) -> bool:
    """Running, and not a zombie waiting for its parent."""
    return process_state(pid) not in (None, "Z")


def tree(launcher: int) -> dict[str, int]:
    found = {LAUNCHER: launcher}
    for pid in descendants(launcher):
        found[role_of(pid) or f"other-{pid}"] = pid
    return found


def boards_tree(launchers: dict[str, int]) -> dict[str, int]:
    """Every board's tree; roles are ``board/role`` when there is more than one board."""
    if len(launchers) == 1:
        return tree(next(iter(launchers.values())))
    return {f"{board}/{role}": pid for board, launcher in launchers.items() for role, pid in tree(launcher).items()}


class ResourceSampler:
    """Reads the trees under the ``launchers`` (board -> pid) every ``period_s`` on a thread of its own."""

    def __init__(self, launchers: dict[str, int], period_s: float, footprint: bool) -> None:
        self.launchers = launchers
        self.period_s = period_s
        self.footprint = footprint
        self.log = ResourceLog()
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="resources", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            self.sample()
            self._stop.wait(self.period_s)

    def sample(self) -> Reading | None:
        now = time.monotonic()
        pids = self._note(boards_tree(self.launchers))
        processes = {role: r for role, pid in pids.items() if (r := read_process(pid)) is not None}
        if not processes:
            return None
        footprint = footprint_kb(pids.values()) if self.footprint else None
        files, kb = shm_usage()
        reading = Reading(now, processes, footprint, files, kb, machine_busy_s())
        with self._lock:
            self.log.readings.append(reading)
        return reading

    def note_pids(self) -> None:
        """Record the tree now (before a fault kills a process, so its pid and segments are checked at the end)."""
        self._note(boards_tree(self.launchers))

    def _note(self, pids: dict[str, int]) -> dict[str, int]:
        segments = mapped_segments(pids.values())
        with self._lock:
            for role, pid in pids.items():
                self.log.pids_seen.setdefault(pid, role)
            self.log.segments_mapped |= segments
        return pids

    def stop(self) -> ResourceLog:
        self._stop.set()
        self._thread.join(5.0)
        with self._lock:
            return self.log
