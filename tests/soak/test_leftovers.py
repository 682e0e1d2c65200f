"""A soak counts only its own abandoned segments, never another program's on a shared machine."""

from __future__ import annotations

import mmap
import subprocess
import sys
import time
import uuid
from collections.abc import Iterator
from pathlib import Path

import pytest

from lanepilot.launch.shmjanitor import SHM, mapped_segments
from lanepilot.perf.soak.leftovers import leaked_segments, zenoh_segments

MAPPER = """
import mmap, sys, time
with open(sys.argv[1], "r+b") as f, mmap.mmap(f.fileno(), 4096):
    print("mapped", flush=True)
    time.sleep(60)
"""


@pytest.fixture
def made() -> Iterator[list[Path]]:
    if not SHM.is_dir():
        pytest.skip("no /dev/shm")
    paths: list[Path] = []
    yield paths
    for path in paths:
        path.unlink(missing_ok=True)


def _segment(made: list[Path]) -> Path:
    path = SHM / f"test{uuid.uuid4().hex[:10]}.zenoh"
    path.write_bytes(b"\0" * 4096)
    made.append(path)
    return path


def test_only_the_runs_unmapped_segments_are_left_behind(made: list[Path]) -> None:
    before = zenoh_segments()
    ours_abandoned, foreign_abandoned, ours_in_use = _segment(made), _segment(made), _segment(made)
    ours = {ours_abandoned.name, ours_in_use.name}
    with ours_in_use.open("r+b") as handle, mmap.mmap(handle.fileno(), 4096):
        leaked = leaked_segments(before, ours)
    assert foreign_abandoned.name in zenoh_segments() - before and foreign_abandoned.name not in leaked
    assert leaked == [ours_abandoned.name]
    assert leaked_segments(before | {ours_abandoned.name}, ours) == [ours_in_use.name]


def test_the_segments_of_given_processes_are_those_they_map(made: list[Path]) -> None:
    theirs, other = _segment(made), _segment(made)
    child = subprocess.Popen([sys.executable, "-c", MAPPER, str(theirs)], stdout=subprocess.PIPE, text=True)
    try:
        assert child.stdout is not None and child.stdout.readline().strip() == "mapped"
        with other.open("r+b") as handle, mmap.mmap(handle.fileno(), 4096):
            seen = mapped_segments([child.pid])
            assert theirs.name in seen and other.name not in seen
            assert {theirs.name, other.name} <= mapped_segments()
    finally:
        child.kill()
        child.wait(10)
    deadline = time.monotonic() + 10.0
    while theirs.name in mapped_segments([child.pid]) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert theirs.name not in mapped_segments([child.pid])
