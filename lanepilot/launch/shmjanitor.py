"""Removes the Zenoh shared-memory segments a killed stage leaves in /dev/shm.

A stage that exits normally removes its own segments; one that is killed cannot, and its segments
(megabytes each) stay in /dev/shm, which on a Pi is RAM, until the next reboot. After a stage dies and
when the launcher stops, a sweep on a thread of its own removes every Zenoh segment that appeared
while the launcher ran and that no live process has mapped any more (at the last sweep of
``lanepilot run``, none but the launcher itself, which exits next). A segment younger than a
second is left alone, in case its creator has not mapped it yet. Removing the name never disturbs a
process that still has the segment mapped; only the name goes.
"""

from __future__ import annotations

import logging
import os
import threading
import time
from collections.abc import Iterable
from pathlib import Path

log = logging.getLogger("launcher")

PROC = Path("/proc")
SHM = Path("/dev/shm")
SUFFIX = ".zenoh"
MIN_AGE_S = 1.0


def mapped_segments(pids: Iterable[int] | None = None, exclude: frozenset[int] = frozenset()) -> set[str]:
    """Names of the /dev/shm files the live processes ``pids`` (by default every one but ``exclude``)
    have mapped."""
    names: set[str] = set()
    entries = (PROC / str(pid) for pid in pids) if pids is not None else PROC.iterdir()
    for entry in entries:
        if not entry.name.isdigit() or int(entry.name) in exclude:
            continue
        try:
            maps = (entry / "maps").read_text()
        except OSError:
            continue
        for line in maps.splitlines():
            if "/dev/shm/" in line:
                names.add(line.rsplit("/", 1)[-1].split(" ")[0])
    return names


def orphaned_segments(since_wall_s: float, now_wall_s: float, min_age_s: float = MIN_AGE_S,
                      exclude: frozenset[int] = frozenset()) -> list[Path]:
    """Zenoh segments that appeared in the window and that no live process (but ``exclude``) maps."""
    candidates = []
    try:
        entries = list(SHM.iterdir())
    except OSError:
        return []
    for entry in entries:
        if not entry.name.endswith(SUFFIX):
            continue
        try:
            mtime = entry.stat().st_mtime
        except OSError:
            continue
        if since_wall_s <= mtime <= now_wall_s - min_age_s:
            candidates.append(entry)
    if not candidates:
        return []
    mapped = mapped_segments(exclude=exclude)
    return [c for c in candidates if c.name not in mapped]


class ShmJanitor:
    """``ignore_own_mappings``: this process exits when the launcher stops (``lanepilot run``), so
    what it maps itself dies with it and does not count at the last sweep. A process that goes on
    must count them: the simulator runs one pipeline after another in one process, and its own
    session's segments (its frames) are mapped by it alone between runs."""

    def __init__(self, ignore_own_mappings: bool = False) -> None:
        self.ignore_own_mappings = ignore_own_mappings
        self.started_wall_s = time.time()
        self.removed: list[str] = []
        self._thread: threading.Thread | None = None
        self._again = threading.Event()

    def sweep_soon(self) -> None:
        """After a stage died: sweep on a thread (a second later, so its segments are old enough)."""
        if self._thread is not None and self._thread.is_alive():
            self._again.set()
            return
        self._thread = threading.Thread(target=self._later, name="shm-janitor", daemon=True)
        self._thread.start()

    def _later(self) -> None:
        while True:
            time.sleep(MIN_AGE_S)
            self.sweep()
            if not self._again.is_set():
                return
            self._again.clear()

    def sweep(self, min_age_s: float = MIN_AGE_S, exclude: frozenset[int] = frozenset()) -> list[str]:
        removed = []
        for path in orphaned_segments(self.started_wall_s, time.time(), min_age_s, exclude):
            try:
                path.unlink()
            except OSError:
                continue
            removed.append(path.name)
        if removed:
            log.info("removed %d shared-memory segment(s) no process of the run maps any more", len(removed))
            self.removed.extend(removed)
        return removed

    def close(self) -> None:
        """The last sweep, once every process of the run is gone but the launcher.

        With ``ignore_own_mappings`` the launcher's own mappings do not count: Zenoh keeps every
        segment a process has mapped, its peers' too, until the process exits, so a killed stage's
        segment would otherwise be held past this sweep by the launcher alone and be left when it exits.
        """
        if self._thread is not None:
            self._thread.join(5.0)
        self.sweep(min_age_s=0.0, exclude=frozenset({os.getpid()}) if self.ignore_own_mappings else frozenset())
