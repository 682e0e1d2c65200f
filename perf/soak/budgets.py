"""The soak's budgets: each a named check with its target and what was measured.

Without faults the run must stay flat. After a warm-up, the first window is set against the last
(five minutes each, or a third of what is left in a shorter run):

- footprint (distinct resident pages of the pipeline's processes; RSS without root) grows < 5%;
- p99 latency of the last window is within 20% of the first;
- no process's open files or threads only grow (the last window's least above the first's most);
- drops are at most 0.1% of the frames.

Every run, faults or not: no process of the run outlives it, no Zenoh shared-memory segment is left
behind, the last command on the wire is a stop, and nothing unsafe reached the board.
"""

from __future__ import annotations

import statistics
from dataclasses import asdict, dataclass
from typing import Any

from lanepilot.perf.soak.resources import Reading

WARMUP_S = 60.0
WINDOW_S = 300.0
FOOTPRINT_GROWTH = 0.05
P99_GROWTH = 0.20
DROP_FRACTION = 0.001


@dataclass(frozen=True)
class Check:
    name: str
    target: str
    measured: str
    ok: bool

    def to_json(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True)
class Windows:
    first: tuple[float, float]
    last: tuple[float, float]


def windows(start_s: float, end_s: float, warmup_s: float = WARMUP_S, window_s: float = WINDOW_S) -> Windows:
    """The first and last windows after the warm-up; a short run scales both down to keep them apart."""
    warmup = min(warmup_s, (end_s - start_s) / 6)
    width = min(window_s, (end_s - start_s - warmup) / 3)
    begin = start_s + warmup
    return Windows((begin, begin + width), (end_s - width, end_s))


def _inside(readings: list[Reading], span: tuple[float, float]) -> list[Reading]:
    return [r for r in readings if span[0] <= r.t_s <= span[1]]


def _memory_kb(reading: Reading) -> int:
    if reading.footprint_kb is not None:
        return reading.footprint_kb
    return sum(p.rss_kb for p in reading.processes.values())


def memory_check(readings: list[Reading], spans: Windows) -> Check:
    """The footprint where it was read (root); a reading without one (a process gone mid-read) is left out
    rather than mixed in as RSS, which counts shared pages many times over."""
    if any(r.footprint_kb is not None for r in readings):
        readings = [r for r in readings if r.footprint_kb is not None]
    first, last = _inside(readings, spans.first), _inside(readings, spans.last)
    what = "footprint" if readings and readings[-1].footprint_kb is not None else "RSS"
    if not first or not last:
        return Check(f"{what} growth", f"< {FOOTPRINT_GROWTH:.0%}", "too few readings", False)
    a = statistics.median(_memory_kb(r) for r in first)
    b = statistics.median(_memory_kb(r) for r in last)
    growth = (b - a) / a
    return Check(f"{what} growth", f"< {FOOTPRINT_GROWTH:.0%}",
                 f"{a / 1024:.1f} -> {b / 1024:.1f} MB ({growth:+.1%})", growth < FOOTPRINT_GROWTH)


def latency_check(first: tuple[float, float] | None, last: tuple[float, float] | None) -> Check:
    if first is None or last is None:
        return Check("p99 latency trend", f"last within {P99_GROWTH:.0%} of first", "no frames", False)
    ratio = last[1] / first[1]
    return Check("p99 latency trend", f"last within {P99_GROWTH:.0%} of first",
                 f"{first[1]:.2f} -> {last[1]:.2f} ms ({ratio - 1:+.1%})", ratio <= 1 + P99_GROWTH)


def growth_checks(readings: list[Reading], spans: Windows) -> list[Check]:
    """Open files and threads per process: none may only grow."""
    first, last = _inside(readings, spans.first), _inside(readings, spans.last)
    checks = []
    for field in ("fds", "threads"):
        grown = []
        for role in sorted({role for r in first for role in r.processes}):
            before = [getattr(r.processes[role], field) for r in first if role in r.processes]
            after = [getattr(r.processes[role], field) for r in last if role in r.processes]
            if before and after and min(after) > max(before):
                grown.append(f"{role} {max(before)} -> {min(after)}")
        checks.append(Check(f"{field} that only grow", "none", ", ".join(grown) or "none", not grown))
    return checks


def drop_check(frames: int, dropped: int) -> Check:
    fraction = dropped / (frames + dropped) if frames + dropped else 1.0
    return Check("drops", f"<= {DROP_FRACTION:.1%}", f"{dropped} of {frames + dropped} ({fraction:.3%})",
                 frames > 0 and fraction <= DROP_FRACTION)


def exit_checks(orphans: list[str], leaked: list[str], last_value: int | None, unsafe: list[str]) -> list[Check]:
    return [
        Check("orphans after exit", "0", ", ".join(orphans) or "0", not orphans),
        Check("shared-memory segments left", "0", ", ".join(leaked) or "0", not leaked),
        Check("last command on the wire", "a stop", "none" if last_value is None else str(last_value),
              last_value == 0),
        Check("unsafe bytes outside faults", "0", "; ".join(unsafe[:3]) or "0", not unsafe),
    ]
