"""What a run may leave behind, and must not: processes and Zenoh shared-memory segments.

A segment is left behind when it appeared during the run, a process of the run was seen to map it, and
once the run is over no live process maps it. Other Zenoh programs on a shared machine create and
abandon segments of their own while a soak runs; those were never mapped by the run, so they never count.
"""

from __future__ import annotations

from lanepilot.launch.shmjanitor import SHM, SUFFIX, mapped_segments
from lanepilot.perf.procfs import role_of
from lanepilot.perf.soak.resources import alive


def zenoh_segments() -> set[str]:
    try:
        return {p.name for p in SHM.iterdir() if p.name.endswith(SUFFIX)}
    except OSError:
        return set()


def leaked_segments(before: set[str], ours: set[str]) -> list[str]:
    """Segments of the run (``ours``: seen mapped by its processes) that are new, still there and unmapped."""
    new = (zenoh_segments() - before) & ours
    return sorted(new - mapped_segments()) if new else []


def orphans(pids_seen: dict[int, str]) -> list[str]:
    """Processes of the run still alive: the pid lives and still runs the same lanepilot process."""
    left = []
    for pid, role in pids_seen.items():
        if alive(pid) and (role_of(pid) or f"other-{pid}") == role:
            left.append(f"{role} (pid {pid})")
    return sorted(left)
