"""The chaos invariants, judged on what reached the board, never on the stages' own logs.

For every fault:

- **stop**: a fault that takes fresh steering away (a stage killed or frozen, an emergency stop, a
  disarm, a cut link) must have the motors off within ``STOP_BOUND_S``: by a stop on the wire, the
  firmware's watchdog, or the board's reset when its port is reopened. The first stop value on the
  wire is reported beside it.
- **held**: while disarmed or emergency-stopped, nothing but stops reach the board.
- **resume**: commands come back within ``RESUME_BOUND_S`` of the recovery (the killed process back,
  the frozen one continued, the port back, ``arm`` sent).
- **unsafe**: no byte the firmware or lanepilot's decoder rejects, and no motor beyond its bound.

Pure functions of the wire log and the fault records, so they are tested on made-up logs too.
"""

from __future__ import annotations

import bisect
from dataclasses import asdict, dataclass
from typing import Any

from lanepilot.perf.soak.arduino import MotorChange
from lanepilot.perf.soak.chaos import FaultRecord
from lanepilot.perf.soak.faults import DISARM, ESTOP

STOP_BOUND_S = 0.25
RESUME_BOUND_S = 2.0
HELD = (ESTOP, DISARM)


@dataclass
class FaultResult:
    index: int
    name: str
    companion: str | None
    at_s: float
    """Seconds since the run started."""
    duration_s: float
    stop_ms: float | None
    """Fault to motors off; None when they stayed on (or the fault needs no stop)."""
    wire_stop_ms: float | None
    """Fault to the first stop value on the wire."""
    resume_ms: float | None
    """Recovery to the first driving command; None when none came."""
    held_violations: int
    unsafe: int
    needs_stop: bool
    failures: list[str]
    notes: list[str]

    @property
    def ok(self) -> bool:
        return not self.failures

    def to_json(self) -> dict[str, Any]:
        return {**asdict(self), "ok": self.ok}


def motors_off_at(motors: list[MotorChange], t_s: float, until_s: float) -> float | None:
    """The first moment in [t_s, until_s] the motors are off (t_s itself if they already are)."""
    before = [m for m in motors if m.t_s <= t_s]
    if before and not before[-1].on:
        return t_s
    return next((m.t_s for m in motors if t_s < m.t_s <= until_s and not m.on), None)


def first_value(values: list[tuple[float, int]], after_s: float, driving: bool,
                until_s: float = float("inf")) -> float | None:
    times = [t for t, _ in values]
    for t, v in values[bisect.bisect_right(times, after_s):]:
        if t > until_s:
            return None
        if (v != 0) == driving:
            return t
    return None


def judge(record: FaultRecord, values: list[tuple[float, int]], motors: list[MotorChange],
          unsafe: list[tuple[float, str]], run_start_s: float, window_end_s: float) -> FaultResult:
    """One fault's figures and failures; ``window_end_s`` is where the next fault (or the run's end) starts."""
    fault = record.fault
    failures: list[str] = []
    start = record.started_s
    recovered = record.recovered_s
    horizon = recovered if recovered is not None else window_end_s
    off = motors_off_at(motors, start, max(horizon, start + STOP_BOUND_S))
    wire_stop = first_value(values, start, driving=False, until_s=min(window_end_s, horizon + RESUME_BOUND_S))
    stop_ms = None if off is None else (off - start) * 1000
    if fault.removes_steering:
        if stop_ms is None:
            failures.append("the motors never stopped")
        elif stop_ms > STOP_BOUND_S * 1000:
            failures.append(f"stop after {stop_ms:.0f} ms")
    held = 0
    if fault.kind in HELD and recovered is not None and off is not None:
        times = [t for t, _ in values]
        held = sum(1 for t, v in values[bisect.bisect_right(times, off):bisect.bisect_right(times, recovered)]
                   if v != 0)
        if held:
            failures.append(f"{held} driving commands while {fault.kind}")
    resume_ms = None
    if recovered is None:
        failures.append("never recovered")
    else:
        resumed = first_value(values, recovered, driving=True, until_s=window_end_s)
        resume_ms = None if resumed is None else (resumed - recovered) * 1000
        if resume_ms is None:
            failures.append("commands never resumed")
        elif resume_ms > RESUME_BOUND_S * 1000:
            failures.append(f"resumed after {resume_ms:.0f} ms")
    bad = [why for t, why in unsafe if start <= t < window_end_s]
    if bad:
        failures.append(f"{len(bad)} unsafe: {bad[0]}")
    return FaultResult(
        index=fault.index, name=fault.name, companion=fault.companion.name if fault.companion else None,
        at_s=round(start - run_start_s, 3), duration_s=fault.duration_s,
        stop_ms=None if stop_ms is None else round(stop_ms, 1),
        wire_stop_ms=None if wire_stop is None else round((wire_stop - start) * 1000, 1),
        resume_ms=None if resume_ms is None else round(resume_ms, 1), held_violations=held, unsafe=len(bad),
        needs_stop=fault.removes_steering, failures=failures, notes=list(record.notes))


def judge_all(records: list[FaultRecord], values: list[tuple[float, int]], motors: list[MotorChange],
              unsafe: list[tuple[float, str]], run_start_s: float, run_end_s: float) -> list[FaultResult]:
    ends = [r.started_s for r in records[1:]] + [run_end_s] if records else []
    return [judge(r, values, motors, unsafe, run_start_s, end) for r, end in zip(records, ends, strict=True)]


def unsafe_outside(records: list[FaultRecord], unsafe: list[tuple[float, str]], run_end_s: float) -> list[str]:
    """Unsafe events before the first fault (or in a run without faults)."""
    first = records[0].started_s if records else run_end_s
    return [why for t, why in unsafe if t < first]
