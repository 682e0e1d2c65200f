"""What the launcher watches on the bus: stage liveliness and the stages' 1 Hz stats.

It receives nothing per frame. The serial stage's stats carry the decisions since its last report
(their count, latencies and the last command), and the serial stage writes the per-frame trace
itself (``stages/serial/report.py``): a launcher only supervises.
"""

from __future__ import annotations

import collections
import json
import logging
import threading
import time
from typing import Any

import zenoh

from lanepilot.base.codec import DecodeError
from lanepilot.base.messages import Stats
from lanepilot.bus.node import watch_alive, watch_stats

log = logging.getLogger(__name__)


class RunMonitor:
    def __init__(self, session: zenoh.Session, vehicle: str) -> None:
        self.vehicle = vehicle
        self.alive: set[str] = set()
        self.up_at: dict[str, float] = {}
        """Name -> monotonic time its liveliness token first appeared."""
        self.stats: dict[str, dict[str, Any]] = {}
        self.decisions = 0
        self.last_command: tuple[int, str] | None = None
        self.latencies_ms: collections.deque[float] = collections.deque(maxlen=300)
        self.all_latencies_ms: collections.deque[float] = collections.deque(maxlen=200_000)
        self._lock = threading.Lock()
        self._alive_changed = threading.Condition(self._lock)
        self._subs = [watch_alive(session, vehicle, self._on_alive), watch_stats(session, vehicle, self._on_stats)]

    def _on_alive(self, sample: zenoh.Sample) -> None:
        name = str(sample.key_expr).rsplit("/", 1)[-1]
        with self._alive_changed:
            if sample.kind == zenoh.SampleKind.PUT:
                self.alive.add(name)
                self.up_at.setdefault(name, time.monotonic())
            else:
                self.alive.discard(name)
            self._alive_changed.notify_all()

    def up_times(self) -> dict[str, float]:
        with self._lock:
            return dict(self.up_at)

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
            if stats.get("stage") == "serial":
                self._on_decisions(stats)

    def _on_decisions(self, stats: dict[str, Any]) -> None:
        latencies = [float(x) for x in stats.get("latency_ms") or [] if isinstance(x, int | float)]
        self.decisions += len(latencies)
        self.latencies_ms.extend(latencies)
        self.all_latencies_ms.extend(latencies)
        last = stats.get("last_command")
        if isinstance(last, list) and len(last) == 2:
            self.last_command = (int(last[0]), str(last[1]))

    def snapshot(self) -> dict[str, Any]:
        with self._lock:
            return {
                "stats": {k: dict(v) for k, v in self.stats.items()},
                "decisions": self.decisions,
                "last": self.last_command,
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


def dropped_frames(stats: dict[str, dict[str, Any]]) -> int:
    """Frames a stage's inbox replaced before the stage took them, over every stage's last report.

    Counted where they happen, so reports taken at different instants still add up (captured minus
    decided would count the frames in flight, up to a report period's worth)."""
    return sum(int(n) for report in stats.values() for n in (report.get("overwritten") or {}).values()
               if isinstance(n, int))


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
            # A message nobody listened to (the serial stage's decisions) was still a frame handled.
            count = sum(stats.get("published", {}).values()) + sum(stats.get("unheard", {}).values())
            at = stats["_at"]
            prev = self._last.get(stage)
            fps = (count - prev[1]) / (at - prev[0]) if prev and at > prev[0] else 0.0
            if not prev or at > prev[0]:
                self._last[stage] = (at, count)
            parts.append(f"{stage} {fps:4.1f}")
        line = "fps " + " ".join(parts)
        last: tuple[int, str] | None = snapshot["last"]
        if last is not None:
            line += f" | cmd {last[0]:02d} ({last[1]})"
        if port_value is not None:
            line += f" wire {port_value:02d}"
        if snapshot["stats"]:
            line += f" | dropped {dropped_frames(snapshot['stats'])}"
        lat = snapshot["latency_ms"]
        if lat:
            line += f" | latency p50 {lat[len(lat) // 2]:.1f} ms"
        return line
