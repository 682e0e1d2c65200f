"""The footprint: distinct resident pages of a set of processes, read from /proc/PID/pagemap (root only)."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from collections.abc import Iterator

import pytest

from lanepilot.perf.procfs import PAGE, distinct_kb, footprint_kb, memory, resident_frames, snapshot
from lanepilot.perf.sampler import Sampler

pytestmark = pytest.mark.skipif(os.geteuid() != 0, reason="page frame numbers in /proc/PID/pagemap need root")

CHILD = "import numpy, sys; a = numpy.ones(40 * 2**20 // 8); sys.stdout.write('ready\\n'); sys.stdout.flush(); input()"

GROWER = """
import sys
held = []
sys.stdout.write('ready\\n'); sys.stdout.flush()
for line in sys.stdin:
    held.append(b'\\1' * (int(line) * 2**20))  # written, so every page is resident
    sys.stdout.write('grown\\n'); sys.stdout.flush()
"""
"""Grows by the MB asked on each line of its stdin, then says so."""

BURSTS = """
import sys, time
held = []
sys.stdout.write('ready\\n'); sys.stdout.flush()
for _ in range(60):
    held.append(b'\\1' * (8 * 2**20))
    time.sleep(0.1)
time.sleep(60)
"""
"""Grows by 8 MB every 0.1 s for 6 s, a few ms of work each time: quiet most of the time, never for long."""

ZERO_PAGE_KB = PAGE // 1024
"""pagemap shows the shared zero page present where a process read memory it never wrote; smaps
does not count it."""


def _start(code: str) -> subprocess.Popen:
    proc = subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    assert proc.stdout is not None and proc.stdout.readline() == "ready\n"
    return proc


@pytest.fixture
def child() -> Iterator[subprocess.Popen]:
    proc = _start(CHILD)
    yield proc
    proc.communicate("\n", timeout=10)


@pytest.fixture
def grower() -> Iterator[subprocess.Popen]:
    proc = _start(GROWER)
    yield proc
    proc.communicate("", timeout=10)


def _grow(proc: subprocess.Popen, mb: int) -> None:
    assert proc.stdin is not None and proc.stdout is not None
    proc.stdin.write(f"{mb}\n")
    proc.stdin.flush()
    assert proc.stdout.readline() == "grown\n"


def test_a_process_footprint_is_its_resident_set(child: subprocess.Popen) -> None:
    reading = memory(child.pid)
    footprint = footprint_kb([child.pid])
    assert reading is not None and footprint is not None
    assert footprint >= 40 * 1024  # the touched array
    assert abs(footprint - reading.rss_kb) <= 0.05 * reading.rss_kb


def test_shared_pages_count_once(child: subprocess.Popen) -> None:
    # This interpreter and the child map the same libraries: the pair costs less than the two apart.
    me, other = os.getpid(), child.pid
    both = footprint_kb([me, other])
    apart = footprint_kb([me]) + footprint_kb([other])
    assert both is not None and both < apart
    assert footprint_kb([other, other]) == footprint_kb([other])


def test_a_gone_process_has_no_footprint() -> None:
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    assert resident_frames(proc.pid) is None and footprint_kb([proc.pid]) is None
    assert snapshot(proc.pid) is None


def test_a_footprint_exceeds_an_rss_read_before_it_but_not_its_own(grower: subprocess.Popen) -> None:
    # The old pairing: memory at one moment, page frames at a later one, the process grown in between.
    before = memory(grower.pid)
    _grow(grower, 64)
    later = footprint_kb([grower.pid])
    assert before is not None and later is not None
    assert later > before.rss_kb + 32 * 1024
    # A snapshot reads them together: the same process, grown again, keeps PSS <= footprint <= RSS.
    _grow(grower, 64)
    snap = snapshot(grower.pid)
    assert snap is not None
    footprint = distinct_kb([snap.frames])
    assert footprint >= 128 * 1024
    assert snap.memory.pss_kb <= footprint <= snap.memory.rss_kb + ZERO_PAGE_KB


def test_every_footprint_reading_brackets_its_own_pss_and_rss() -> None:
    """A growing process sampled as the perf suite samples a run: every footprint reading satisfies
    PSS <= footprint <= RSS with the memory it carries, while the twice-a-second memory readings, a
    tick away from it, fall short of it (the smoke run once found a 193 MB footprint against 147 MB)."""
    proc = _start(BURSTS)
    sampler = Sampler(footprint_s=0.5)  # the ordinary memory readings come every 0.5 s too, in another thread
    try:
        sampler.watch("single", proc.pid)
        time.sleep(3.0)
    finally:
        samples = sampler.close()
        proc.kill()
        proc.wait()
    assert len(samples.footprint) >= 2, "a process quiet most of the time gives a steady reading every 0.5 s"
    apart = []
    for reading in samples.footprint:
        footprint, same_moment = reading.total(in_process=True)
        assert set(reading.memory) == {"launcher"}
        assert same_moment.pss_kb <= footprint <= same_moment.rss_kb + ZERO_PAGE_KB, reading
        earlier = samples.memory_at(reading.t_ns)["launcher"]
        apart.append(footprint - earlier.rss_kb)
    assert max(apart) > 8 * 1024, f"the process grew between a memory reading and the next footprint: {apart}"
