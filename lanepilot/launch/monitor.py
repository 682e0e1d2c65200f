"""What the launcher watches on the bus: stage liveliness, stats, decisions, and the per-frame trace.

The trace joins tracking's steering with serial's decision by frame id, so each line holds the whole
story of one frame: the stage stamps, the lanes, the three positions and the byte sent.
"""

from __future__ import annotations

import collections
import json
import logging
import threading
import time
from pathlib import Path
from typing import IO, Any

import zenoh

from lanepilot.base.codec import STAGES, DecodeError
from lanepilot.base.messages import DECISION_REASONS, SIDE_STATUSES, SMOOTHINGS, SerialDecision, Stats, Steering
from lanepilot.bus.node import watch_alive, watch_stats
from lanepilot.bus.topics import DECISIONS, STEERING

log = logging.getLogger(__name__)

PENDING_FRAMES = 256


def trace_record(steering: Steering | None, decision: SerialDecision) -> dict[str, Any]:
    header = decision.header
    stamps = {s: (t - header.capture_ns) / 1e6 if t else None for s, t in zip(STAGES, header.stamps, strict=True)}
    record: dict[str, Any] = {
        "frame": header.frame_id,
        "capture_ns": header.capture_ns,
        "stage_ms": stamps,
        "latency_ms": (decision.write_ns - header.capture_ns) / 1e6,
        "value": decision.value,
        "sent": decision.sent,
        "reason": DECISION_REASONS[decision.reason],
        "armed": decision.armed,
        "truth_center": decision.truth_center,
    }
    if steering is not None:
        record.update({
            "left": [steering.left_slope, steering.left_intercept] if steering.left_slope is not None else None,
            "right": [steering.right_slope, steering.right_intercept] if steering.right_slope is not None else None,
            "left_status": SIDE_STATUSES[steering.left_status],
            "right_status": SIDE_STATUSES[steering.right_status],
            "width": steering.width,
            "position_raw": steering.position_raw,
            "position_paa": steering.position_paa,
            "position_kalman": steering.position_kalman,
            "smoothing": SMOOTHINGS[steering.smoothing],
            "position": steering.position,
            "stop": steering.stop,
        })
    return record


class RunMonitor:
    def __init__(self, session: zenoh.Session, vehicle: str, trace_path: Path | None) -> None:
        self.vehicle = vehicle
        self.alive: set[str] = set()
        self.stats: dict[str, dict[str, Any]] = {}
        self.decisions = 0
        self.last_decision: SerialDecision | None = None
        self.latencies_ms: collections.deque[float] = collections.deque(maxlen=300)
        self.all_latencies_ms: collections.deque[float] = collections.deque(maxlen=200_000)
        self._lock = threading.Lock()
        self._alive_changed = threading.Condition(self._lock)
        self._pending: collections.OrderedDict[int, Steering] = collections.OrderedDict()
        self._pending_decisions: collections.OrderedDict[int, SerialDecision] = collections.OrderedDict()
        self._trace: IO[str] | None = trace_path.open("w") if trace_path else None
        self._subs = [
            watch_alive(session, vehicle, self._on_alive),
            watch_stats(session, vehicle, self._on_stats),
            session.declare_subscriber(DECISIONS.key(vehicle), self._on_decision),
        ]
        if self._trace is not None:
            self._subs.append(session.declare_subscriber(STEERING.key(vehicle), self._on_steering))

    def _on_alive(self, sample: zenoh.Sample) -> None:
        name = str(sample.key_expr).rsplit("/", 1)[-1]
        with self._alive_changed:
            if sample.kind == zenoh.SampleKind.PUT:
                self.alive.add(name)
            else:
                self.alive.discard(name)
            self._alive_changed.notify_all()

    def wait_alive(self, names: set[str], timeout_s: float) -> set[str]:
        """Wait until all ``names`` hold liveliness tokens; returns those still missing."""
        deadline = time.monotonic() + timeout_s
        with self._alive_changed:
            while not names <= self.alive:
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    break
                self._alive_changed.wait(min(remaining, 0.1))
            return names - self.alive

    def _on_stats(self, sample: zenoh.Sample) -> None:
        try:
            stats = json.loads(Stats.decode(sample.payload.to_bytes()).json)
        except (DecodeError, ValueError):
            return
        stats["_at"] = time.monotonic()
        with self._lock:
            self.stats[str(stats.get("stage", "?"))] = stats

    def _on_steering(self, sample: zenoh.Sample) -> None:
        try:
            msg = Steering.decode(sample.payload.to_bytes())
        except DecodeError:
            return
        with self._lock:
            decision = self._pending_decisions.pop(msg.header.frame_id, None)
            if decision is not None:
                self._write_trace(msg, decision)
                return
            self._pending[msg.header.frame_id] = msg
            while len(self._pending) > PENDING_FRAMES:
                self._pending.popitem(last=False)

    def _write_trace(self, steering: Steering | None, decision: SerialDecision) -> None:
        if self._trace is not None:
            self._trace.write(json.dumps(trace_record(steering, decision)) + "\n")

    def _on_decision(self, sample: zenoh.Sample) -> None:
        try:
            msg = SerialDecision.decode(sample.payload.to_bytes())
        except DecodeError:
            return
        with self._lock:
            self.decisions += 1
            self.last_decision = msg
            latency = (msg.write_ns - msg.header.capture_ns) / 1e6
            self.latencies_ms.append(latency)
            self.all_latencies_ms.append(latency)
            if self._trace is not None:
                steering = self._pending.pop(msg.header.frame_id, None)
                if steering is not None:
                    self._write_trace(steering, msg)
                    return
                self._pending_decisions[msg.header.frame_id] = msg
                while len(self._pending_decisions) > PENDING_FRAMES:
                    self._write_trace(None, self._pending_decisions.popitem(last=False)[1])

    def snapshot(self) -> dict[str, Any]:
        with self._lock:
            return {
                "stats": {k: dict(v) for k, v in self.stats.items()},
                "decisions": self.decisions,
                "last": self.last_decision,
                "latency_ms": sorted(self.latencies_ms),
            }

    def summary(self) -> str:
        """The run in one line: frames in and out, bytes a frame on each topic, end-to-end latency."""
        snap = self.snapshot()
        with self._lock:
            lat = sorted(self.all_latencies_ms)
        parts = []
        captured = snap["stats"].get("capture", {}).get("published", {}).get("frames")
        if captured is not None:
            parts.append(f"frames captured {captured}")
        parts.append(f"decisions {snap['decisions']}")
        for stats in snap["stats"].values():
            for topic, count in stats.get("published", {}).items():
                if count:
                    parts.append(f"{topic} {stats.get('bytes', {}).get(topic, 0) / count:.0f} B/msg")
        if lat:
            parts.append(f"latency p50 {lat[len(lat) // 2]:.2f} p99 {lat[min(len(lat) - 1, int(len(lat) * 0.99))]:.2f} "
                         f"max {lat[-1]:.2f} ms")
        return "run summary: " + ", ".join(parts)

    def close(self) -> None:
        for sub in self._subs:
            sub.undeclare()
        with self._lock:
            for decision in self._pending_decisions.values():
                self._write_trace(None, decision)
            self._pending_decisions.clear()
            if self._trace is not None:
                self._trace.close()
                self._trace = None


class StatusLine:
    """Builds the once-a-second line: fps per stage, position and command, frames dropped."""

    def __init__(self, stages: list[str]) -> None:
        self.stages = stages
        self._last: dict[str, tuple[float, int]] = {}

    def render(self, snapshot: dict[str, Any], port_value: int | None) -> str:
        parts = []
        for stage in self.stages:
            stats = snapshot["stats"].get(stage)
            if stats is None:
                parts.append(f"{stage} -")
                continue
            count = sum(stats.get("published", {}).values())
            at = stats["_at"]
            prev = self._last.get(stage)
            fps = (count - prev[1]) / (at - prev[0]) if prev and at > prev[0] else 0.0
            if not prev or at > prev[0]:
                self._last[stage] = (at, count)
            parts.append(f"{stage} {fps:4.1f}")
        line = "fps " + " ".join(parts)
        last: SerialDecision | None = snapshot["last"]
        if last is not None:
            line += f" | cmd {last.value:02d} ({DECISION_REASONS[last.reason]})"
        if port_value is not None:
            line += f" wire {port_value:02d}"
        captured = snapshot["stats"].get("capture", {}).get("published", {}).get("frames")
        if captured is not None:
            line += f" | dropped {max(0, captured - snapshot['decisions'])}"
        lat = snapshot["latency_ms"]
        if lat:
            line += f" | latency p50 {lat[len(lat) // 2]:.1f} ms"
        return line
