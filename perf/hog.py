"""Busy processes beside a measurement: one spinning interpreter per core, at the normal priority.

Someone else's work on the board (a compile, an apt upgrade, a second program) competes with the
pipeline for the same cores; ``[scheduling]`` (the real-time class, or nice values) is what keeps the
pipeline ahead.
The soak's chaos and the perf suite's ``+hog`` configurations both use these.
"""

from __future__ import annotations

import contextlib
import subprocess
import sys
from collections.abc import Iterator

HOG_CODE = "while True:\n    pass\n"


def cpu_list(cpus: str) -> list[str]:
    """A taskset list (``0,1`` or ``0-3``) as single cores."""
    cores: list[str] = []
    for part in cpus.split(","):
        first, _, last = part.partition("-")
        cores += [str(c) for c in range(int(first), int(last or first) + 1)]
    return cores


@contextlib.contextmanager
def hogs(count: int, cpus: str | None = None) -> Iterator[list[subprocess.Popen[bytes]]]:
    """``count`` busy processes (each pinned to one of ``cpus`` in turn when given), killed on exit."""
    cores = cpu_list(cpus) if cpus else []
    procs = []
    try:
        for i in range(count):
            argv = [sys.executable, "-c", HOG_CODE]
            if cores:
                argv = ["taskset", "-c", cores[i % len(cores)], *argv]
            procs.append(subprocess.Popen(argv))
        yield procs
    finally:
        for proc in procs:
            with contextlib.suppress(ProcessLookupError):
                proc.kill()
        for proc in procs:
            proc.wait()
