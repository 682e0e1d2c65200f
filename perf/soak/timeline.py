"""The run's trace as a timeline: latency p50 / p99, frames decided and dropped, per minute (or bin).

A frame is decided when the serial stage wrote or kept its command (the run's trace, one line
per decision). A keepalive that falls due as a frame arrives is that frame's decision and counts; one
that repeats the last frame while no new one comes (as do the stale stops of a frozen pipeline) is
the same frame again and is left out. Drops are the frame ids
the capture stage numbered that never reached a decision; a restarted capture stage numbers afresh,
so ids are counted per run of increasing ids.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

from lanepilot.perf.metrics import percentile
from lanepilot.perf.soak.resources import Reading

RESTART_GAP = 30


@dataclass(frozen=True)
class Decided:
    t_s: float
    frame: int
    latency_ms: float


@dataclass(frozen=True)
class Bin:
    start_s: float
    """Seconds since the run started."""
    frames: int
    dropped: int
    p50_ms: float | None
    p99_ms: float | None
    cpu_ms_per_frame: float | None = None
    """CPU of every process of the run in the bin, over the frames decided in it."""
    other_cpu_pct: float | None = None
    """CPU the rest of the machine used in the bin, in % of one core: other work beside the run."""

    def to_json(self) -> dict[str, Any]:
        return asdict(self)


def read_trace(path: Path) -> list[Decided]:
    decided: list[Decided] = []
    if not path.exists():
        return decided
    with path.open() as lines:
        for line in lines:
            try:
                record = json.loads(line)
            except ValueError:
                continue  # the last line of a trace cut by a kill
            if not record.get("capture_ns"):
                continue
            decided.append(Decided((record["capture_ns"] + record["latency_ms"] * 1e6) / 1e9,
                                   int(record["frame"]), float(record["latency_ms"])))
    decided.sort(key=lambda d: d.t_s)
    return [d for i, d in enumerate(decided) if i == 0 or d.frame != decided[i - 1].frame]


def dropped_ids(frames: list[int]) -> int:
    """Ids missing inside each run of frame ids, in decision order. A drop of more than ``RESTART_GAP``
    ids below the highest seen is a restarted capture stage numbering afresh: a new run."""
    missing = 0
    low = high = None
    seen: set[int] = set()
    for frame in frames:
        if high is not None and low is not None and frame < high - RESTART_GAP:
            missing += high - low + 1 - len(seen)
            low = high = None
            seen = set()
        low = frame if low is None else min(low, frame)
        high = frame if high is None else max(high, frame)
        seen.add(frame)
    if high is not None and low is not None:
        missing += high - low + 1 - len(seen)
    return missing


def bins(decided: list[Decided], start_s: float, end_s: float, width_s: float) -> list[Bin]:
    out: list[Bin] = []
    t = start_s
    index = 0
    while t < end_s:
        inside: list[Decided] = []
        while index < len(decided) and decided[index].t_s < t + width_s:
            if decided[index].t_s >= t:
                inside.append(decided[index])
            index += 1
        latencies = sorted(d.latency_ms for d in inside)
        out.append(Bin(round(t - start_s, 3), len(inside), dropped_ids([d.frame for d in inside]),
                       percentile(latencies, 0.5) if latencies else None,
                       percentile(latencies, 0.99) if latencies else None))
        t += width_s
    return out


def latency_in(decided: list[Decided], start_s: float, end_s: float) -> tuple[float, float] | None:
    """(p50, p99) of the frames decided in [start_s, end_s)."""
    values = sorted(d.latency_ms for d in decided if start_s <= d.t_s < end_s)
    return (percentile(values, 0.5), percentile(values, 0.99)) if values else None


def with_cpu(timeline: list[Bin], readings: list[Reading], start_s: float) -> list[Bin]:
    """Each bin with its CPU per frame: per process (by pid, so a restarted one is a new process), the
    CPU used between the readings nearest the bin's edges, summed, over the bin's frames; and what the
    rest of the machine used meanwhile."""
    out = []
    for b in timeline:
        lo, hi = start_s + b.start_s, start_s + b.start_s + _width(timeline)
        inside = [r for r in readings if lo <= r.t_s <= hi]
        if len(inside) < 2 or not b.frames:
            out.append(b)
            continue
        first, last = inside[0], inside[-1]
        before = {p.pid: p.cpu_s for p in first.processes.values()}
        used = sum(p.cpu_s - before[p.pid] for p in last.processes.values() if p.pid in before)
        frames = b.frames * (last.t_s - first.t_s) / (hi - lo)
        other = None
        if first.machine_busy_s is not None and last.machine_busy_s is not None and last.t_s > first.t_s:
            other = round(100 * max(0.0, last.machine_busy_s - first.machine_busy_s - used) / (last.t_s - first.t_s), 1)
        out.append(replace(b, cpu_ms_per_frame=round(1000 * used / frames, 3) if frames else None,
                           other_cpu_pct=other))
    return out


def _width(timeline: list[Bin]) -> float:
    return timeline[1].start_s - timeline[0].start_s if len(timeline) > 1 else 60.0
