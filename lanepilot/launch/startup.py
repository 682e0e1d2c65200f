"""The start-up's critical path in one log line (written here and read back here, for the perf
suite): when each process came up, counted from the launch.

The launch is the launcher process's own start (from ``/proc/self/stat``), so the line includes the
interpreter and the imports before the first spawn. The stages start together, so the slowest one
sets the time at which the source may begin.
"""

from __future__ import annotations

import os
import re
import time
from pathlib import Path

STARTUP_MARK = "start-up:"
_UP = re.compile(r"([\w-]+) (\d+\.\d+)")


def process_started_monotonic() -> float:
    """This process's start on the monotonic clock (now, where /proc cannot tell)."""
    try:
        fields = Path("/proc/self/stat").read_text().rsplit(")", 1)[1].split()
        started_boot_s = int(fields[19]) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return time.monotonic()
    age_s = time.clock_gettime(time.CLOCK_BOOTTIME) - started_boot_s
    return time.monotonic() - max(0.0, age_s)


def startup_line(launched: float, first_spawn: float, up_at: dict[str, float], go: float) -> str:
    """``start-up: first spawn 0.31 s; up: hub 0.55, serial 0.98, ..., tracking 1.93 (slowest); go 1.94 s``."""
    order = sorted(up_at.items(), key=lambda item: item[1])
    ups = ", ".join(f"{name} {at - launched:.2f}" for name, at in order)
    slowest = f" ({order[-1][0]} slowest)" if order else ""
    return (f"{STARTUP_MARK} first spawn {first_spawn - launched:.2f} s; up: {ups}{slowest}; "
            f"source go {go - launched:.2f} s after the launch")


def parse_startup(line: str) -> dict[str, float]:
    """``start-up: first spawn 0.31 s; up: hub 0.55, ..., tracking 1.93 (...); source go ...``."""
    _, _, after = line.partition("; up: ")
    ups, _, _ = after.partition(" (")
    return {name: float(at) for name, at in _UP.findall(ups)}
