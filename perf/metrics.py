"""One run's figures, from its trace and its /proc samples.

A frame is *decided* when the serial stage wrote (or kept) its command: capture time plus end-to-end
latency. Figures are taken over the steady part of a run, after a warm-up (first-call costs, caches
filling); start-up has its own figures, taken from the launch.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

from lanepilot.base.codec import STAGES
from lanepilot.perf.procfs import LAUNCHER
from lanepilot.perf.runner import RunResult
from lanepilot.perf.sampler import CpuSample

WARMUP_S = 0.5
WARMUP_FRACTION = 0.1
MB = 1024.0


def percentile(sorted_values: list[float], q: float) -> float:
    """Nearest-rank percentile of an ascending list (so p50 <= p99 <= max always holds)."""
    return sorted_values[min(len(sorted_values) - 1, int(len(sorted_values) * q))]


def decided_ns(record: dict[str, Any]) -> int:
    return int(record["capture_ns"] + record["latency_ms"] * 1e6)


@dataclass
class Latency:
    p50_ms: float
    p99_ms: float
    max_ms: float

    @classmethod
    def of(cls, values: list[float]) -> Latency:
        ordered = sorted(values)
        return cls(percentile(ordered, 0.5), percentile(ordered, 0.99), ordered[-1])


@dataclass
class RunMetrics:
    frames_in: int
    frames_out: int
    drops: int
    drop_fraction: float
    fps_out: float
    latency: Latency
    cpu_ms_per_frame: float
    cpu_ms_per_frame_by_process: dict[str, float]
    pss_mb: dict[str, float]
    rss_mb: dict[str, float]
    pss_total_mb: float
    rss_total_mb: float
    stage_gap_ms: dict[str, float]
    """Median time from one stage's publish to the next one's, per hop (``capture>preprocess``...)."""
    bytes_per_msg: dict[str, int]
    first_command_s: float
    first_wire_s: float | None
    live_s: float | None
    steady_frames: int = 0
    notes: list[str] = field(default_factory=list)
    footprint_mb: float | None = None
    """Distinct resident pages of the pipeline's processes (root only; see ``procfs``)."""
    footprint_pss_mb: float | None = None
    footprint_rss_mb: float | None = None
    """PSS and RSS totals of the same processes read with the footprint's page frames (``pss_total_mb``
    and ``rss_total_mb`` are the last readings of the steady part, a tick or more away from it)."""
    startup_s: dict[str, float] = field(default_factory=dict)
    """Process -> seconds from the launch to its being up: the start-up's critical path."""
    footprint_readings: list[list[float]] = field(default_factory=list)
    """Every footprint of the run, steady or not, as [PSS, footprint, RSS] in MB of the same processes
    (none before a stage process is up)."""

    def to_json(self) -> dict[str, Any]:
        return asdict(self)


def _steady(records: list[dict[str, Any]]) -> list[dict[str, Any]]:
    ordered = sorted(records, key=decided_ns)
    start, end = decided_ns(ordered[0]), decided_ns(ordered[-1])
    cut = start + max(WARMUP_S * 1e9, WARMUP_FRACTION * (end - start))
    steady = [r for r in ordered if decided_ns(r) >= cut]
    return steady if len(steady) >= 2 else ordered


def counted(process: str, in_process: bool) -> bool:
    """The pipeline's own processes: stages and hubs; the launcher only when it is the pipeline."""
    return in_process or not process.startswith(LAUNCHER)


def _cpu_window(samples: list[CpuSample], start_ns: int, end_ns: int) -> tuple[CpuSample, CpuSample] | None:
    inside = [s for s in samples if start_ns <= s.t_ns <= end_ns]
    if len(inside) < 2:
        return None
    first = inside[0]
    same = [s for s in inside[1:] if set(s.cpu) >= set(first.cpu)]
    return (first, same[-1]) if same else None


def _gaps(records: list[dict[str, Any]]) -> dict[str, float]:
    gaps: dict[str, float] = {}
    for upstream, downstream in zip(STAGES, STAGES[1:], strict=False):
        values = sorted(r["stage_ms"][downstream] - r["stage_ms"][upstream] for r in records
                        if r["stage_ms"].get(upstream) is not None and r["stage_ms"].get(downstream) is not None)
        if values:
            gaps[f"{upstream}>{downstream}"] = percentile(values, 0.5)
    return gaps


def measure(result: RunResult) -> RunMetrics:
    in_process = result.spec.configuration.in_process
    steady = _steady(result.records)
    notes: list[str] = []
    first, last = decided_ns(steady[0]), decided_ns(steady[-1])
    fps = (len(steady) - 1) / ((last - first) / 1e9) if last > first else 0.0

    cpu_by_process: dict[str, float] = {}
    window = _cpu_window(result.samples.cpu, first, last)
    if window is None:
        notes.append("run too short for a CPU window")
    else:
        a, b = window
        frames = sum(1 for r in steady if a.t_ns < decided_ns(r) <= b.t_ns)
        if frames:
            cpu_by_process = {k: (b.cpu[k] - a.cpu[k]) * 1e3 / frames for k in a.cpu if k in b.cpu}
    cpu_total = sum(v for k, v in cpu_by_process.items() if counted(k, in_process))

    mem = result.samples.memory_at(last)
    pss = {k: m.pss_kb / MB for k, m in mem.items()}
    rss = {k: m.rss_kb / MB for k, m in mem.items()}

    footprint = result.samples.footprint_in(first, last)
    fp_kb, fp_memory = footprint.total(in_process) if footprint is not None else (None, None)

    frames_out = len(result.records)
    drops = result.frames_in - frames_out
    start = result.started_ns
    return RunMetrics(
        frames_in=result.frames_in, frames_out=frames_out, drops=drops,
        drop_fraction=drops / result.frames_in if result.frames_in else 0.0,
        fps_out=fps, latency=Latency.of([r["latency_ms"] for r in steady]),
        cpu_ms_per_frame=cpu_total, cpu_ms_per_frame_by_process=cpu_by_process,
        pss_mb=pss, rss_mb=rss,
        pss_total_mb=sum(v for k, v in pss.items() if counted(k, in_process)),
        rss_total_mb=sum(v for k, v in rss.items() if counted(k, in_process)),
        stage_gap_ms=_gaps(steady), bytes_per_msg=result.bytes_per_msg,
        first_command_s=(min(decided_ns(r) for r in result.records) - start) / 1e9,
        first_wire_s=(result.first_wire_ns - start) / 1e9 if result.first_wire_ns else None,
        live_s=(result.live_ns - start) / 1e9 if result.live_ns else None,
        steady_frames=len(steady), notes=notes, startup_s=dict(result.startup_s),
        footprint_mb=None if fp_kb is None else fp_kb / MB,
        footprint_pss_mb=None if fp_memory is None else fp_memory.pss_kb / MB,
        footprint_rss_mb=None if fp_memory is None else fp_memory.rss_kb / MB,
        footprint_readings=[[m.pss_kb / MB, kb / MB, m.rss_kb / MB]
                            for kb, m in (f.total(in_process) for f in result.samples.footprint) if m.rss_kb],
    )
