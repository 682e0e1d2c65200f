"""The footprint: distinct resident pages of a set of processes, read from /proc/PID/pagemap (root only)."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from lanepilot.perf.procfs import footprint_kb, memory, resident_frames

pytestmark = pytest.mark.skipif(os.geteuid() != 0, reason="page frame numbers in /proc/PID/pagemap need root")

CHILD = "import numpy, sys; a = numpy.ones(40 * 2**20 // 8); sys.stdout.write('ready\\n'); sys.stdout.flush(); input()"


@pytest.fixture
def child() -> subprocess.Popen:
    proc = subprocess.Popen([sys.executable, "-c", CHILD], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    assert proc.stdout is not None and proc.stdout.readline() == "ready\n"
    yield proc
    proc.communicate("\n", timeout=10)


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
