"""A stage raises its own priority from ``[scheduling]``, or says in one line that it may not."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

PROBE = """
import logging, os, sys
logging.basicConfig(level=logging.INFO, stream=sys.stdout, format="%(message)s")
from lanepilot.base.config import SchedulingConfig
from lanepilot.base.priority import raise_priority
ok = raise_priority(sys.argv[1], SchedulingConfig(policy="nice", nice=-3, serial_nice=-7))
print("result", ok, os.getpriority(os.PRIO_PROCESS, 0))
"""


def _probe(stage: str) -> tuple[bool, int, str]:
    out = subprocess.run([sys.executable, "-c", PROBE, stage], capture_output=True, text=True, timeout=60,
                         check=True).stdout
    line = next(x for x in out.splitlines() if x.startswith("result"))
    _, ok, nice = line.split()
    return ok == "True", int(nice), out


@pytest.mark.parametrize(("stage", "wanted"), [("serial", -7), ("tracking", -3), ("hub", -3)])
def test_a_stage_sets_its_nice_value_or_says_why_not(stage: str, wanted: int) -> None:
    ok, nice, out = _probe(stage)
    if os.geteuid() == 0:
        assert ok and nice == wanted, out
    else:
        assert not ok and nice == os.getpriority(os.PRIO_PROCESS, 0), out
        assert "needs CAP_SYS_NICE" in out


RT_PROBE = """
import logging, os, sys
logging.basicConfig(level=logging.INFO, stream=sys.stdout, format="%(message)s")
from lanepilot.base.config import SchedulingConfig
from lanepilot.base.priority import raise_priority
ok = raise_priority(sys.argv[1], SchedulingConfig(policy="rr", rt_priority=5))
print("result", ok, os.sched_getscheduler(0) == os.SCHED_RR, os.sched_getparam(0).sched_priority)
"""


@pytest.mark.parametrize(("stage", "wanted"), [("serial", 6), ("hough", 5)])
def test_a_stage_takes_the_real_time_class_when_asked(stage: str, wanted: int) -> None:
    out = subprocess.run([sys.executable, "-c", RT_PROBE, stage], capture_output=True, text=True, timeout=60,
                         check=True).stdout
    _, ok, rr, priority = next(x for x in out.splitlines() if x.startswith("result")).split()
    if os.geteuid() == 0:
        assert (ok, rr, int(priority)) == ("True", "True", wanted), out
    else:
        assert (ok, rr) == ("False", "False") and "real-time priority" in out, out
