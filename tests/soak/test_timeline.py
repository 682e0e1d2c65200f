"""The soak's timeline and budgets on made-up traces and readings."""

from __future__ import annotations

import json
import time
from pathlib import Path

from lanepilot.perf.soak.budgets import drop_check, growth_checks, latency_check, memory_check, windows
from lanepilot.perf.soak.resources import ProcessReading, Reading
from lanepilot.perf.soak.timeline import bins, dropped_ids, read_trace


def test_dropped_ids_count_gaps_and_a_restarted_capture_is_not_a_gap() -> None:
    assert dropped_ids([1, 2, 3, 4]) == 0
    assert dropped_ids([1, 2, 5, 6]) == 2
    assert dropped_ids([3, 2, 4]) == 0  # decided out of order
    assert dropped_ids([900, 901, 903, 1, 2, 4]) == 2  # capture restarted and numbers afresh


def test_the_trace_becomes_bins_and_a_repeated_frame_counts_once(tmp_path: Path) -> None:
    trace = tmp_path / "trace.jsonl"
    lines = []
    for frame in range(1, 121):
        if frame == 50:
            continue  # dropped
        capture_ns = int(frame / 30 * 1e9)
        reason = "keepalive" if frame % 25 == 0 else "change"  # a keepalive due as the frame came: its decision
        lines.append({"frame": frame, "capture_ns": capture_ns, "latency_ms": 10.0 + frame % 10, "reason": reason})
    lines.append({"frame": 120, "capture_ns": int(4.05e9), "latency_ms": 900.0, "reason": "keepalive"})
    trace.write_text("\n".join(json.dumps(x) for x in lines) + "\n{\"frame\": 1")
    decided = read_trace(trace)
    assert len(decided) == 119
    timeline = bins(decided, 0.0, 4.0, 2.0)
    assert [b.frames for b in timeline] == [58, 60]
    assert timeline[0].dropped == 1 and timeline[1].dropped == 0
    assert timeline[0].p50_ms is not None and 10 <= timeline[0].p50_ms <= 19
    assert timeline[1].p99_ms == 19.0


def _reading(t: float, kb: int, fds: int, threads: int = 10) -> Reading:
    return Reading(t, {"tracking": ProcessReading(1, kb, threads, fds, 0.0)}, kb, 3, 100)


def test_short_runs_scale_their_windows_and_keep_them_apart() -> None:
    spans = windows(0.0, 180.0)
    assert spans.first[0] == 30.0 and spans.first[1] <= spans.last[0]
    long = windows(0.0, 1800.0)
    assert long.first == (60.0, 360.0) and long.last == (1500.0, 1800.0)


def test_memory_growth_and_growing_files_are_caught() -> None:
    spans = windows(0.0, 600.0)
    flat = [_reading(t, 100_000, 20) for t in range(0, 600, 5)]
    assert memory_check(flat, spans).ok
    assert all(c.ok for c in growth_checks(flat, spans))
    growing = [_reading(t, 100_000 + 40 * t, 20 + t // 30) for t in range(0, 600, 5)]
    assert not memory_check(growing, spans).ok
    fds, threads = growth_checks(growing, spans)
    assert not fds.ok and "tracking" in fds.measured
    assert threads.ok


def test_latency_and_drop_budgets() -> None:
    assert latency_check((10.0, 20.0), (10.5, 23.9)).ok
    assert not latency_check((10.0, 20.0), (10.5, 24.5)).ok
    assert not latency_check(None, (1.0, 2.0)).ok
    assert drop_check(100_000, 100).ok
    assert not drop_check(100_000, 101).ok
    assert not drop_check(0, 0).ok


def test_cpu_per_frame_follows_each_process_by_pid() -> None:
    from lanepilot.perf.soak.timeline import Bin, with_cpu

    timeline = [Bin(0.0, 300, 0, 10.0, 20.0), Bin(10.0, 300, 0, 10.0, 20.0)]
    readings = []
    for t in range(0, 21):
        pid = 1 if t < 12 else 2  # restarted at 12 s: its CPU starts again from 0
        cpu = 0.1 * t if pid == 1 else 0.1 * (t - 12)
        readings.append(Reading(float(t), {"tracking": ProcessReading(pid, 1, 1, 1, cpu)}, None, 0, 0))
    first, second = with_cpu(timeline, readings, 0.0)
    assert first.cpu_ms_per_frame == 3.333
    assert second.cpu_ms_per_frame is not None and second.cpu_ms_per_frame < 3.333


def test_other_work_on_the_machine_is_the_busy_cpu_less_the_runs_own() -> None:
    from lanepilot.perf.soak.timeline import Bin, with_cpu

    timeline = [Bin(0.0, 300, 0, 10.0, 20.0), Bin(10.0, 300, 0, 10.0, 20.0)]
    # The run uses 0.2 core all along; the machine 0.5 core in the first bin and 1.4 in the second.
    readings = [Reading(float(t), {"tracking": ProcessReading(1, 1, 1, 1, 0.2 * t)}, None, 0, 0,
                        0.5 * t if t <= 10 else 5.0 + 1.4 * (t - 10)) for t in range(0, 21)]
    first, second = with_cpu(timeline, readings, 0.0)
    assert first.other_cpu_pct == 30.0
    assert second.other_cpu_pct == 120.0


def test_the_machine_busy_time_is_read_and_grows() -> None:
    from lanepilot.perf.soak.resources import machine_busy_s

    before = machine_busy_s()
    deadline = time.monotonic() + 10.0
    after = before
    while after == before and time.monotonic() < deadline:
        sum(i * i for i in range(200_000))
        after = machine_busy_s()
    assert before is not None and after is not None and after > before
