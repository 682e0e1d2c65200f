"""A stage process (and the hub) raises its own scheduling priority, before its first thread (threads inherit it).

On a Pi the camera pipeline shares four slow cores with whatever else the user runs (a recorder, a
web view, an apt upgrade). A CPU hog at the same priority delays every stage, and the serial stage's
stale stop with them: measured by ``lanepilot soak --chaos``, a hog on both cores pushed the stop
after a frozen capture stage past 250 ms. So each stage puts itself in the real-time round-robin
class, or lowers its nice value (``[scheduling] policy``); a stage that may not (no CAP_SYS_NICE)
says so once and runs as it is.
"""

from __future__ import annotations

import logging
import os

from lanepilot.base.config import SchedulingConfig

log = logging.getLogger(__name__)


def nice_for(stage: str, config: SchedulingConfig) -> int:
    return config.serial_nice if stage == "serial" else config.nice


def rt_priority_for(stage: str, config: SchedulingConfig) -> int:
    return config.rt_priority + 1 if stage == "serial" else config.rt_priority


def raise_priority(stage: str, config: SchedulingConfig) -> bool:
    """Set this process's nice value (or real-time class) for ``stage``; False (and one line) when the
    system refuses. Called before the process starts a thread: its threads inherit it."""
    if config.policy == "rr":
        priority = rt_priority_for(stage, config)
        try:
            os.sched_setscheduler(0, os.SCHED_RR, os.sched_param(priority))
        except OSError:
            log.info("running at normal priority: real-time priority %d needs CAP_SYS_NICE and a system that "
                     "allows it ([scheduling] in the config)", priority)
            return False
        return True
    wanted = nice_for(stage, config)
    try:
        os.setpriority(os.PRIO_PROCESS, 0, wanted)
    except PermissionError:
        log.info("running at normal priority: nice %d needs CAP_SYS_NICE ([scheduling] in the config)", wanted)
        return False
    return True
