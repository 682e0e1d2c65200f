"""A stage's view of the bus: typed publishers and bounded subscribers over one Zenoh session.

Subscribers decode inside Zenoh's callback, so every malformed payload is counted exactly (a ring
buffer in front of the decoder would silently overwrite some). Decoded messages go to a keep-latest
slot (frames and their products: a slow stage sees only the newest) or to a small bounded FIFO
(commands, where each frame's decision matters). Nothing here is unbounded.
"""

from __future__ import annotations

import collections
import json
import logging
import os
import threading
import time
from collections.abc import Callable
from typing import Any, Generic, TypeVar

import zenoh

from lanepilot.base.codec import DecodeError, Message
from lanepilot.base.messages import Stats
from lanepilot.bus.topics import Delivery, Topic, alive_key, stats_key

log = logging.getLogger(__name__)

M = TypeVar("M", bound=Message)


class DropCounter:
    """Per-topic counts of payloads that failed to decode; thread-safe enough for += under the GIL."""

    def __init__(self) -> None:
        self.counts: dict[str, int] = collections.defaultdict(int)
        self._last_log = 0.0

    def drop(self, topic: Topic, error: Exception) -> None:
        self.counts[topic.name] += 1
        now = time.monotonic()
        if now - self._last_log > 1.0:
            self._last_log = now
            log.warning("dropped malformed %s message (%s); %d so far", topic.name, error,
                        self.counts[topic.name])


class Subscription(Generic[M]):
    """A bounded inbox for one topic: keep-latest (depth 1) or a FIFO of a few messages."""

    def __init__(self, session: zenoh.Session, vehicle: str, topic: Topic, drops: DropCounter,
                 depth: int = 1) -> None:
        self.topic = topic
        self._cls: type[M] = topic.message  # type: ignore[assignment]
        self._drops = drops
        self._queue: collections.deque[tuple[M, int]] = collections.deque(maxlen=depth)
        self._cond = threading.Condition()
        self.received = 0
        self.overwritten = 0
        self.last_receive_ns = 0
        self._sub = session.declare_subscriber(topic.key(vehicle), self._on_sample)

    def _on_sample(self, sample: zenoh.Sample) -> None:
        now = time.monotonic_ns()
        try:
            msg = self._cls.decode(sample.payload.to_bytes())
        except (DecodeError, ValueError, TypeError) as error:
            self._drops.drop(self.topic, error)
            return
        with self._cond:
            if len(self._queue) == self._queue.maxlen:
                self.overwritten += 1
            self._queue.append((msg, now))
            self.received += 1
            self.last_receive_ns = now
            self._cond.notify()

    def take(self, timeout: float | None) -> tuple[M, int] | None:
        """The oldest queued message and its receive time (ns), waiting up to ``timeout`` seconds."""
        with self._cond:
            if not self._queue and not self._cond.wait_for(lambda: bool(self._queue), timeout):
                return None
            return self._queue.popleft()

    def undeclare(self) -> None:
        self._sub.undeclare()


def declare_publisher(session: zenoh.Session, vehicle: str, topic: Topic, key: str | None = None) -> zenoh.Publisher:
    """The one way onto the bus: a publisher with the QoS its table entry's delivery gives, on the topic's
    key (or ``key``, one key of a wildcard topic such as ``stats/<stage>``).

    LATEST drops under congestion at data priority; COMMAND blocks (towards local subscribers: the hubs
    downgrade it to drop on remote links) at interactive-high priority. Both are express.
    """
    if topic.delivery is Delivery.COMMAND:
        cc, priority = zenoh.CongestionControl.BLOCK, zenoh.Priority.INTERACTIVE_HIGH
    else:
        cc, priority = zenoh.CongestionControl.DROP, zenoh.Priority.DATA
    return session.declare_publisher(key or topic.key(vehicle), congestion_control=cc, priority=priority,
                                     express=True)


def watch_alive(session: zenoh.Session, vehicle: str, callback: Callable[[zenoh.Sample], None]) -> Any:
    """Every process's liveliness token of ``vehicle``: a PUT when one comes up (or is already up), a DELETE
    when it goes."""
    return session.liveliness().declare_subscriber(alive_key(vehicle, "*"), callback, history=True)


def watch_stats(session: zenoh.Session, vehicle: str, callback: Callable[[zenoh.Sample], None]) -> Any:
    """Every stage's 1 Hz stats report of ``vehicle``."""
    return session.declare_subscriber(stats_key(vehicle, "*"), callback)


class Publisher:
    """Publishes one topic with its table policy, stamping publish time and this stage's slot.

    ``on_demand`` publishes only while a subscriber matches (Zenoh's matching status, about 2 us to
    read): a per-frame report nobody reads then costs neither its encoding nor a message's floor.
    """

    def __init__(self, session: zenoh.Session, vehicle: str, topic: Topic, stage: str | None,
                 on_demand: bool = False) -> None:
        self.topic = topic
        self.published = 0
        self.unheard = 0
        self.bytes_published = 0
        self._stage = stage
        self._on_demand = on_demand
        self._pub = declare_publisher(session, vehicle, topic)

    def put(self, msg: Message) -> int:
        """Encode and send (unless on demand and unheard); returns the publish time in monotonic ns."""
        now = time.monotonic_ns()
        msg.header.stamp(self._stage, now)
        if self._on_demand and not self._pub.matching_status.matching:
            self.unheard += 1
            return now
        payload = msg.encode()
        self._pub.put(payload)
        self.published += 1
        self.bytes_published += len(payload)
        return now

    def undeclare(self) -> None:
        self._pub.undeclare()


class StageNode:
    """One stage process's bus endpoint: session, liveliness token, topics and a 1 Hz stats report."""

    def __init__(self, session: zenoh.Session, vehicle: str, stage: str) -> None:
        self.session = session
        self.vehicle = vehicle
        self.stage = stage
        self.drops = DropCounter()
        self.counters: dict[str, Any] = collections.defaultdict(int)
        self._subs: list[Subscription[Any]] = []
        self._pubs: list[Publisher] = []
        self._token: zenoh.LivelinessToken | None = None
        self._stats_pub = session.declare_publisher(stats_key(vehicle, stage),
                                                    congestion_control=zenoh.CongestionControl.DROP)
        self._stats_extra: Callable[[], dict[str, Any]] | None = None
        self.up_ns = 0
        """When the stage declared itself ready (monotonic ns): the launcher's start-up report reads it."""
        self._stop = threading.Event()
        self._stats_thread = threading.Thread(target=self._stats_loop, name="stats", daemon=True)

    def subscribe(self, topic: Topic, depth: int = 1) -> Subscription[Any]:
        sub: Subscription[Any] = Subscription(self.session, self.vehicle, topic, self.drops, depth)
        self._subs.append(sub)
        return sub

    def publisher(self, topic: Topic, on_demand: bool = False) -> Publisher:
        pub = Publisher(self.session, self.vehicle, topic, self.stage, on_demand)
        self._pubs.append(pub)
        return pub

    def ready(self, extra_stats: Callable[[], dict[str, Any]] | None = None) -> None:
        """Declare the liveliness token the launcher waits for, and start reporting stats."""
        self._stats_extra = extra_stats
        self.up_ns = time.monotonic_ns()
        self._token = self.session.liveliness().declare_token(alive_key(self.vehicle, self.stage))
        self._stats_thread.start()

    def stats(self) -> dict[str, Any]:
        report: dict[str, Any] = {
            "stage": self.stage,
            "pid": os.getpid(),
            "up_ns": self.up_ns,
            "decode_errors": dict(self.drops.counts),
            "received": {s.topic.name: s.received for s in self._subs},
            "overwritten": {s.topic.name: s.overwritten for s in self._subs},
            "published": {p.topic.name: p.published for p in self._pubs},
            "bytes": {p.topic.name: p.bytes_published for p in self._pubs},
            "unheard": {p.topic.name: p.unheard for p in self._pubs if p.unheard},
            **self.counters,
        }
        if self._stats_extra is not None:
            report.update(self._stats_extra())
        return report

    def _stats_loop(self) -> None:
        while not self._stop.wait(1.0):
            self.publish_stats()

    def publish_stats(self) -> None:
        try:
            self._stats_pub.put(Stats(json=json.dumps(self.stats()).encode()).encode())
        except zenoh.ZError as error:
            log.debug("stats not published: %s", error)

    def close(self) -> None:
        self._stop.set()
        if self._token is not None:
            self._token.undeclare()
        for sub in self._subs:
            sub.undeclare()
