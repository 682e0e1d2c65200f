"""What the kernel knows about a run's processes: who they are, CPU time used, memory held.

CPU time is the sum of every thread's ``schedstat`` run time (nanoseconds), not ``stat``'s utime and
stime: those tick at 100 Hz, and a stage at 30 fps uses a few tens of ticks a second, too coarse for a
per-frame figure. Memory is ``smaps_rollup``: PSS splits shared pages (libraries, Zenoh's shared-memory
pool) between the processes mapping them, so the PSS of all processes adds up to what they really
cost; RSS counts shared pages in every process.

PSS also shares pages out to processes that are not the pipeline's: any other Python with numpy and
OpenCV loaded from the same files (a test run, a second pipeline) takes its part of them, so the same
pipeline measures 25-30 MB less PSS on a busy machine than on an idle one. The footprint is the figure
that does not move: the number of distinct physical pages resident in the pipeline's processes, from
``/proc/PID/pagemap``, so a page shared by two stages counts once and one shared with an outsider
counts in full. Page frame numbers need root; without it there is no footprint.

A footprint is compared with the PSS and RSS of the same processes, and those must be read with it:
a process's memory changes between two readings a fraction of a second apart (a stage growing by tens
of MB while it starts, a buffer freed), and the footprint of one moment set against the RSS of another
can exceed it. ``snapshot`` reads a process's PSS, RSS and page frames together: smaps, then pagemap
of the mappings smaps found resident, then the RSS once more, read again until it did not change in
between. For the same processes, then, PSS <= footprint <= RSS + one page: a page mapped by k of them
and m processes in all gives k/m of itself to their PSS, all of itself to the footprint and k times
itself to their RSS; the page is the shared zero page, which pagemap shows present and smaps does not
count.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lanepilot.bus.wiring import process_of_module

PROC = Path("/proc")
LAUNCHER = "launcher"
PAGE = os.sysconf("SC_PAGE_SIZE")
_PRESENT = np.uint64(1 << 63)
_PFN_MASK = np.uint64((1 << 55) - 1)


@dataclass(frozen=True)
class Memory:
    pss_kb: int
    rss_kb: int


def children(pid: int) -> list[int]:
    """Direct children of ``pid`` (all its threads' children)."""
    found: list[int] = []
    try:
        tasks = list((PROC / str(pid) / "task").iterdir())
    except OSError:
        return found
    for task in tasks:
        try:
            found.extend(int(c) for c in (task / "children").read_text().split())
        except OSError:
            continue
    return found


def role_of(pid: int) -> str | None:
    """The lanepilot process a pid runs: ``hub``, a stage name, or None for anything else."""
    try:
        argv = (PROC / str(pid) / "cmdline").read_bytes().split(b"\0")
    except OSError:
        return None
    for arg in argv:
        text = arg.decode(errors="replace")
        if (role := process_of_module(text)) is not None:
            return role
    return None


def pipeline_processes(launcher: int) -> dict[str, int]:
    """Role -> pid for a launcher and the hub and stages it started (its direct children)."""
    found = {LAUNCHER: launcher}
    for child in children(launcher):
        role = role_of(child)
        if role is not None:
            found[role] = child
    return found


def cpu_seconds(pid: int) -> float | None:
    """CPU time used so far by all live threads of ``pid``; None once the process is gone."""
    total = 0
    try:
        tasks = list((PROC / str(pid) / "task").iterdir())
    except OSError:
        return None
    for task in tasks:
        try:
            total += int((task / "schedstat").read_text().split()[0])
        except (OSError, IndexError, ValueError):
            continue
    return total / 1e9


def memory(pid: int) -> Memory | None:
    try:
        text = (PROC / str(pid) / "smaps_rollup").read_text()
    except OSError:
        return None
    values: dict[str, int] = {}
    for line in text.splitlines():
        key, _, rest = line.partition(":")
        if key in ("Pss", "Rss"):
            values[key] = int(rest.split()[0])
    if "Pss" not in values or "Rss" not in values:
        return None
    return Memory(pss_kb=values["Pss"], rss_kb=values["Rss"])


@dataclass(frozen=True)
class Snapshot:
    """A process's memory and its resident page frames, read together (see ``snapshot``)."""

    memory: Memory
    frames: np.ndarray


def _smaps(pid: int) -> tuple[list[tuple[int, int]], Memory]:
    """The mappings of ``pid`` with pages resident (Rss > 0), and its PSS and RSS summed over the same
    reading of ``/proc/PID/smaps``."""
    ranges: list[tuple[int, int]] = []
    current: tuple[int, int] | None = None
    pss = rss = 0
    with (PROC / str(pid) / "smaps").open() as smaps:
        for line in smaps:
            head = line.split(" ", 1)[0]
            if "-" in head and not head.endswith(":"):
                start, end = head.split("-")
                current = (int(start, 16), int(end, 16))
            elif head == "Rss:":
                kb = int(line.split()[1])
                rss += kb
                if kb > 0 and current is not None:
                    ranges.append(current)
            elif head == "Pss:":
                pss += int(line.split()[1])
    return ranges, Memory(pss_kb=pss, rss_kb=rss)


def _frames(pid: int, ranges: list[tuple[int, int]]) -> np.ndarray:
    """Physical page frame numbers of the pages present in ``ranges`` of ``pid``; OSError if gone."""
    chunks = []
    fd = os.open(PROC / str(pid) / "pagemap", os.O_RDONLY)
    try:
        for start, end in ranges:
            entries = np.frombuffer(os.pread(fd, (end - start) // PAGE * 8, start // PAGE * 8), np.uint64)
            chunks.append(entries[(entries & _PRESENT) != 0] & _PFN_MASK)
    finally:
        os.close(fd)
    return np.concatenate(chunks) if chunks else np.zeros(0, np.uint64)


SNAPSHOT_TRIES = 5


def snapshot(pid: int, tries: int = SNAPSHOT_TRIES) -> Snapshot | None:
    """PSS, RSS and resident page frames of ``pid`` from one moment: smaps (PSS, RSS, the resident
    mappings), then pagemap of those mappings, then the RSS again; a reading whose RSS changed in between
    is read again, up to ``tries`` times. None if gone, not readable (needs root), or never still."""
    for _ in range(tries):
        try:
            ranges, before = _smaps(pid)
            frames = _frames(pid, ranges)
        except OSError:
            return None
        if frames.size and not frames.any():
            return None  # not root: the kernel hides the frame numbers as zeros
        after = memory(pid)
        if after is None:
            return None
        if after.rss_kb == before.rss_kb:
            return Snapshot(before, frames)
    return None


def resident_frames(pid: int) -> np.ndarray | None:
    """Physical page frame numbers resident in ``pid``; None if gone or not readable (needs root)."""
    try:
        frames = _frames(pid, _smaps(pid)[0])
    except OSError:
        return None
    if frames.size and not frames.any():
        return None  # not root: the kernel hides the frame numbers as zeros
    return frames


def distinct_kb(frames: Iterable[np.ndarray]) -> int:
    """kB of the distinct page frames among several processes' ``resident_frames``."""
    arrays = list(frames)
    return int(np.unique(np.concatenate(arrays)).size) * PAGE // 1024 if arrays else 0


def footprint_kb(pids: Iterable[int]) -> int | None:
    """Distinct resident pages of all ``pids`` together, in kB; None when any cannot be read."""
    frames = [resident_frames(pid) for pid in pids]
    if not frames or any(f is None for f in frames):
        return None
    return distinct_kb(f for f in frames if f is not None)
