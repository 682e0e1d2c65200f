"""The launcher's janitor removes Zenoh segments nobody maps any more (at the end: but itself), and only those."""

from __future__ import annotations

import mmap
import os
import time
import uuid
from collections.abc import Iterator
from pathlib import Path

import pytest

from lanepilot.launch.shmjanitor import SHM, ShmJanitor


@pytest.fixture
def segments() -> Iterator[list[Path]]:
    if not SHM.is_dir():
        pytest.skip("no /dev/shm")
    made: list[Path] = []
    yield made
    for path in made:
        path.unlink(missing_ok=True)


def _segment(made: list[Path], age_s: float) -> Path:
    path = SHM / f"test{uuid.uuid4().hex[:10]}.zenoh"
    path.write_bytes(b"\0" * 4096)
    then = time.time() - age_s
    os.utime(path, (then, then))
    made.append(path)
    return path


def test_an_unmapped_segment_of_the_run_goes_and_the_others_stay(segments: list[Path]) -> None:
    janitor = ShmJanitor()
    janitor.started_wall_s -= 10.0
    orphan = _segment(segments, age_s=3.0)
    older_than_the_run = _segment(segments, age_s=60.0)
    just_made = _segment(segments, age_s=0.0)
    in_use = _segment(segments, age_s=3.0)
    with in_use.open("r+b") as handle, mmap.mmap(handle.fileno(), 4096):
        os.utime(in_use, (time.time() - 3.0,) * 2)
        removed = janitor.sweep()
    assert orphan.name in removed and not orphan.exists()
    assert older_than_the_run.exists() and just_made.exists() and in_use.exists()
    assert set(removed).isdisjoint({older_than_the_run.name, just_made.name, in_use.name})


def test_the_last_sweep_also_takes_young_segments(segments: list[Path]) -> None:
    janitor = ShmJanitor()
    janitor.started_wall_s -= 10.0
    young = _segment(segments, age_s=0.0)
    janitor.close()
    assert not young.exists()


@pytest.mark.parametrize("exits_after", [True, False], ids=["lanepilot run", "the simulator"])
def test_the_last_sweep_counts_the_launchers_own_mappings_unless_it_exits_next(segments: list[Path],
                                                                              exits_after: bool) -> None:
    janitor = ShmJanitor(ignore_own_mappings=exits_after)
    janitor.started_wall_s -= 10.0
    held_by_us = _segment(segments, age_s=3.0)
    with held_by_us.open("r+b") as handle, mmap.mmap(handle.fileno(), 4096):
        assert held_by_us.name not in janitor.sweep(min_age_s=0.0)
        janitor.close()
        assert held_by_us.exists() is not exits_after
