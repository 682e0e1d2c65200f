"""The soak's verdict, judged from a finished ``SoakRun``: the budgets, each fault's invariants, and
the figures the report and the closing notes quote. The exit status follows it.
"""

from __future__ import annotations

import statistics
from dataclasses import dataclass
from typing import Any

from lanepilot.perf.soak.budgets import (
    Check,
    drop_check,
    exit_checks,
    growth_checks,
    latency_check,
    memory_check,
    windows,
)
from lanepilot.perf.soak.invariants import FaultResult, judge_all, unsafe_outside
from lanepilot.perf.soak.run import SoakRun
from lanepilot.perf.soak.timeline import Bin, bins, dropped_ids, latency_in, read_trace, with_cpu

MIN_FAULTS_PER_MINUTE = 2.0


@dataclass
class Verdict:
    checks: list[Check]
    faults: list[FaultResult]
    bins: list[Bin]
    summary: dict[str, Any]

    @property
    def ok(self) -> bool:
        return all(c.ok for c in self.checks) and all(f.ok for f in self.faults)


def judge(run: SoakRun) -> Verdict:
    decided = read_trace(run.trace)
    spans = windows(run.started_s, run.ended_s)
    width = 60.0 if run.options.minutes > 5 else 15.0
    timeline = with_cpu(bins(decided, run.started_s, run.ended_s, width), run.resources.readings, run.started_s)
    driving = [d for d in decided if run.started_s <= d.t_s <= run.ended_s]
    frames = len(driving)
    dropped = dropped_ids([d.frame for d in driving])  # over the run at once: a frame decided just after a bin's
    # end is not a drop of that bin
    checks: list[Check] = []
    readings = run.resources.readings
    first, last = latency_in(decided, *spans.first), latency_in(decided, *spans.last)
    if not run.options.chaos:
        checks += [memory_check(readings, spans), latency_check(first, last), *growth_checks(readings, spans),
                   drop_check(frames, dropped)]
    faults = judge_all(run.faults, run.wire.values, run.wire.motors, run.wire.unsafe, run.started_s, run.ended_s)
    if run.options.chaos:
        wanted = int(MIN_FAULTS_PER_MINUTE * run.options.minutes)
        checks.append(Check("faults applied", f">= {wanted}", str(len(faults)), len(faults) >= wanted))
    last_value = run.wire.values[-1][1] if run.wire.values else None
    checks += exit_checks(run.orphans, run.leaked, last_value,
                          unsafe_outside(run.faults, run.wire.unsafe, run.ended_s))
    checks.append(Check("launcher exit code", "0", str(run.exit_code), run.exit_code == 0))
    checks.append(Check("ran its full length", f"{run.options.minutes:g} min",
                        f"{(run.ended_s - run.started_s) / 60:.1f} min{' (interrupted)' if run.interrupted else ''}",
                        not run.interrupted))
    summary = {
        "minutes": run.options.minutes, "boards": run.options.boards, "chaos": run.options.chaos,
        "seed": run.options.seed, "fps": run.options.fps,
        "frames_decided": frames, "frames_dropped": dropped,
        "latency_first_window_ms": first, "latency_last_window_ms": last,
        "other_work_pct": [_other_work(timeline, run.started_s, span) for span in (spans.first, spans.last)],
        "windows_s": [[round(a - run.started_s, 1), round(b - run.started_s, 1)] for a, b in (spans.first, spans.last)],
        "wire_values": len(run.wire.values), "wire_bytes": run.wire.bytes_seen,
        "bytes_while_booting": run.wire.early_bytes, "unsafe_events": len(run.wire.unsafe),
        "board_resets": len(run.wire.greetings), "garbage_sent": run.garbage_sent,
        "malformed_dropped": run.malformed_dropped, "faults": len(faults),
        "faults_failed": sum(1 for f in faults if not f.ok),
        **_fault_figures(faults),
    }
    return Verdict(checks, faults, timeline, summary)


def _other_work(timeline: list[Bin], start_s: float, span: tuple[float, float]) -> float | None:
    """The mean CPU (% of a core) other processes used in the bins of one window."""
    values = [b.other_cpu_pct for b in timeline
              if b.other_cpu_pct is not None and span[0] <= start_s + b.start_s < span[1]]
    return round(statistics.fmean(values), 1) if values else None


def _fault_figures(faults: list[FaultResult]) -> dict[str, Any]:
    stops = sorted(f.stop_ms for f in faults if f.needs_stop and f.stop_ms is not None)
    resumes = sorted(f.resume_ms for f in faults if f.resume_ms is not None)
    figures: dict[str, Any] = {}
    if stops:
        figures.update(stop_ms_median=statistics.median(stops), stop_ms_max=stops[-1])
    if resumes:
        figures.update(resume_ms_median=statistics.median(resumes), resume_ms_max=resumes[-1])
    return figures
