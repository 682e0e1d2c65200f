"""What the kernel knows about a run's processes: who they are, CPU time used, memory held.

CPU time is the sum of every thread's ``schedstat`` run time (nanoseconds), not ``stat``'s utime and
stime: those tick at 100 Hz, and a stage at 30 fps uses a few tens of ticks a second, too coarse for a
per-frame figure. Memory is ``smaps_rollup``: PSS splits shared pages (libraries, Zenoh's shared-memory
pool) between the processes mapping them, so the PSS of all processes adds up to what they really
cost; RSS counts shared pages in every process.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

PROC = Path("/proc")
LAUNCHER = "launcher"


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
        if text == "lanepilot.bus.hub":
            return "hub"
        if text.startswith("lanepilot.stages.") and text.endswith(".node"):
            return text.split(".")[2]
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
