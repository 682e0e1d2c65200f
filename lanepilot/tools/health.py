"""Health of a running car from the bus alone: topic rates against the topic table, stage liveliness.

A topic is ``dead`` when no message has arrived for 10 of its nominal periods, and ``slow`` when its
rate over the last window (10 periods, at least 2 s) is below 90% of the nominal one. Nominal rates come
from the topic table (``bus/topics.py``); a run paced differently (``--fps 15``) can say so with
``rates``. Topics a car need not have (telemetry without firmware, the simulator's camera) are
``absent`` until first seen; the pipeline's own topics are dead if silent for 10 periods from the start.

The judging is pure (``TopicHealth`` takes the time in), so it is tested without processes; the
``HealthMonitor`` only feeds it from Zenoh callbacks. Per-stage latency comes from the publish stamps
every message carries: a stage's share is its stamp minus the previous stage's.
"""

from __future__ import annotations

import bisect
import collections
import json
import struct
import threading
import time
from dataclasses import dataclass, field
from typing import Any

import zenoh

from lanepilot.base.codec import HEADER_SIZE, STAGES, DecodeError
from lanepilot.base.messages import Stats
from lanepilot.bus.node import watch_alive, watch_stats
from lanepilot.bus.topics import TOPICS, Topic
from lanepilot.bus.wiring import PIPELINE as WIRING

DEAD_PERIODS = 10
SLOW_FRACTION = 0.9
MIN_WINDOW_S = 2.0
LATENCY_SAMPLES = 300

PIPELINE: dict[str, str] = {p.name: p.outputs[0].name for p in WIRING}
"""Each stage's output topic (the wiring table's), whose rate is the stage's fps."""


def pipeline_rates(fps: float | None) -> dict[str, float] | None:
    """Nominal rates of the pipeline topics for a run paced at ``fps`` (None or 0: the table's)."""
    return {topic: fps for topic in PIPELINE.values()} if fps else None


@dataclass
class TopicHealth:
    """Arrival times of one topic and the verdict on them, at explicit times (ns)."""

    name: str
    rate_hz: float
    expected: bool
    started_ns: int
    arrivals: collections.deque[int] = field(default_factory=lambda: collections.deque(maxlen=4096))
    count: int = 0

    @property
    def period_ns(self) -> int:
        return int(1e9 / self.rate_hz)

    @property
    def window_ns(self) -> int:
        return max(int(MIN_WINDOW_S * 1e9), DEAD_PERIODS * self.period_ns)

    def observe(self, now_ns: int) -> None:
        self.arrivals.append(now_ns)
        self.count += 1

    def rate(self, now_ns: int) -> float:
        """Messages a second over the window (or since the first message, if that is shorter)."""
        if not self.arrivals:
            return 0.0
        since = max(now_ns - self.window_ns, self.started_ns)
        span = now_ns - since
        n = len(self.arrivals) - bisect.bisect_left(self.arrivals, since)
        return n / (span / 1e9) if span > 0 else 0.0

    def silent_ns(self, now_ns: int) -> int:
        return now_ns - (self.arrivals[-1] if self.arrivals else self.started_ns)

    def status(self, now_ns: int) -> str:
        if not self.arrivals and not self.expected:
            return "absent"
        if self.silent_ns(now_ns) >= DEAD_PERIODS * self.period_ns:
            return "dead"
        if not self.arrivals:
            return "waiting"
        first_full = self.arrivals[0] + self.window_ns
        if now_ns >= first_full and self.rate(now_ns) < SLOW_FRACTION * self.rate_hz:
            return "slow"
        return "ok"


def _percentile(sorted_values: list[float], q: float) -> float | None:
    if not sorted_values:
        return None
    return sorted_values[min(len(sorted_values) - 1, int(len(sorted_values) * q))]


class HealthMonitor:
    """Subscribes to every rated topic, the stats and the liveliness tokens of one vehicle."""

    def __init__(self, session: zenoh.Session, vehicle: str, rates: dict[str, float] | None = None) -> None:
        self.vehicle = vehicle
        now = time.monotonic_ns()
        self._lock = threading.Lock()
        self.topics: dict[str, TopicHealth] = {}
        self.alive: set[str] = set()
        self.ever_alive: set[str] = set()
        self.stats: dict[str, dict[str, Any]] = {}
        self.latency_ms: dict[str, collections.deque[float]] = {
            s: collections.deque(maxlen=LATENCY_SAMPLES) for s in [*STAGES, "total"]}
        self._subs: list[Any] = []
        for topic in TOPICS.values():
            if topic.rate_hz <= 0 or "*" in topic.suffix:
                continue
            rate = (rates or {}).get(topic.name, topic.rate_hz)
            self.topics[topic.name] = TopicHealth(topic.name, rate, topic.name in PIPELINE.values(), now)
            self._subs.append(session.declare_subscriber(topic.key(vehicle), self._handler(topic)))
        self._subs.append(watch_stats(session, vehicle, self._on_stats))
        self._subs.append(watch_alive(session, vehicle, self._on_alive))

    def _handler(self, topic: Topic) -> Any:
        health = self.topics[topic.name]
        stage_index = {t: STAGES.index(s) for s, t in PIPELINE.items()}.get(topic.name)

        def on_sample(sample: zenoh.Sample) -> None:
            now = time.monotonic_ns()
            payload = sample.payload.to_bytes()
            with self._lock:
                health.observe(now)
                if stage_index is not None and len(payload) >= HEADER_SIZE:
                    self._latency(payload, stage_index, topic.name == "decisions")

        return on_sample

    def _latency(self, payload: bytes, index: int, last: bool) -> None:
        """A stage's share of the latency: its publish stamp minus the previous stage's (or the capture)."""
        header = topic_header(payload)
        if header is None:
            return
        capture_ns, stamps = header
        mine = stamps[index]
        before = stamps[index - 1] if index > 0 else capture_ns
        if mine and before:
            self.latency_ms[STAGES[index]].append((mine - before) / 1e6)
        if last and mine and capture_ns:
            self.latency_ms["total"].append((mine - capture_ns) / 1e6)

    def _on_stats(self, sample: zenoh.Sample) -> None:
        try:
            stats = json.loads(Stats.decode(sample.payload.to_bytes()).json)
        except (DecodeError, ValueError):
            return
        stats["_at_ns"] = time.monotonic_ns()
        with self._lock:
            self.stats[str(stats.get("stage", "?"))] = stats

    def _on_alive(self, sample: zenoh.Sample) -> None:
        name = str(sample.key_expr).rsplit("/", 1)[-1]
        with self._lock:
            if sample.kind == zenoh.SampleKind.PUT:
                self.alive.add(name)
                self.ever_alive.add(name)
            else:
                self.alive.discard(name)

    def snapshot(self, now_ns: int | None = None) -> dict[str, Any]:
        """Everything judged at one instant: topics, stages (alive, fps, latency, drops, pid)."""
        now = time.monotonic_ns() if now_ns is None else now_ns
        with self._lock:
            topics = {name: {"status": h.status(now), "rate_hz": round(h.rate(now), 2), "nominal_hz": h.rate_hz,
                             "silent_s": round(h.silent_ns(now) / 1e9, 3), "count": h.count}
                      for name, h in self.topics.items()}
            stages: dict[str, dict[str, Any]] = {}
            for name in [*STAGES, *sorted((self.ever_alive | set(self.stats)) - set(STAGES))]:
                stats = self.stats.get(name, {})
                lat = sorted(self.latency_ms.get(name, ()))
                output = PIPELINE.get(name)
                stages[name] = {
                    "alive": name in self.alive,
                    "fps": topics[output]["rate_hz"] if output else None,
                    "output": output,
                    "output_status": topics[output]["status"] if output else None,
                    "p50_ms": _percentile(lat, 0.5),
                    "p99_ms": _percentile(lat, 0.99),
                    "drops": _drops(stats),
                    "pid": stats.get("pid"),
                }
            total = sorted(self.latency_ms["total"])
        return {"vehicle": self.vehicle, "topics": topics, "stages": stages,
                "total_p50_ms": _percentile(total, 0.5), "total_p99_ms": _percentile(total, 0.99)}

    def problems(self, now_ns: int | None = None) -> list[str]:
        """One phrase per thing wrong: dead or slow topics, stages without their liveliness token."""
        snap = self.snapshot(now_ns)
        out = [f"{name} {t['status']} ({t['rate_hz']:g} of {t['nominal_hz']:g} Hz)"
               for name, t in snap["topics"].items() if t["status"] in ("dead", "slow")]
        out += [f"stage {name} not alive" for name, s in snap["stages"].items() if name in STAGES and not s["alive"]]
        return out

    def close(self) -> None:
        for sub in self._subs:
            sub.undeclare()


def _drops(stats: dict[str, Any]) -> int | None:
    """Inputs a stage never processed: overwritten in its keep-latest inbox, or malformed."""
    if not stats:
        return None
    return int(sum(stats.get("overwritten", {}).values()) + sum(stats.get("decode_errors", {}).values()))


_HEADER = struct.Struct("<2sBBQqq" + "q" * len(STAGES))
"""The fixed message header of ``lanepilot/base/codec.py``, read here without decoding (or copying) the payload."""
if _HEADER.size != HEADER_SIZE:
    raise ImportError("health: the message header layout changed; update _HEADER")


def topic_header(payload: bytes) -> tuple[int, list[int]] | None:
    """(capture_ns, per-stage stamps) from a message's header."""
    if len(payload) < HEADER_SIZE or payload[:2] != b"LP":
        return None
    _magic, _type, _version, _frame, capture_ns, _publish, *stamps = _HEADER.unpack_from(payload)
    return capture_ns, stamps
