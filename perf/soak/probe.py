"""The soak's own client on the car's bus: who is alive, what the stages count, control, and garbage.

It joins the board's hub like any tool. Liveliness tells when a killed stage is back (the moment its
recovery is measured from); the stages' stats tell how many malformed payloads each dropped; control
arms the car at the start and drives the emergency-stop and disarm faults. ``garbage`` is the outside
client of the chaos schedule: for a while it puts payloads on every topic that must not decode (random
bytes, real messages cut short, wrong magic, another type's header), never a well-formed message. The
probe subscribes to nothing heavy while the car just drives, so it does not load what it measures.
"""

from __future__ import annotations

import json
import random
import threading
import time
from collections import defaultdict
from collections.abc import Callable
from dataclasses import dataclass, field

import zenoh

from lanepilot.base.codec import DecodeError
from lanepilot.base.messages import CONTROL_COMMANDS, Control, Stats
from lanepilot.bus.node import declare_publisher, watch_alive, watch_stats
from lanepilot.bus.topics import CONTROL, FRAMES, TOPICS, stats_key

GARBAGE_RATE_HZ = 50.0
SAMPLE_WAIT_S = 1.0
NO_TYPE = 200
"""Type ids from here up belong to no message: a header retyped to one can never pass for a command."""
SAMPLE_TOPICS = ("frames", "edges", "lanes", "steering", "decisions")
"""Topics whose real payloads are cut short or mangled to make garbage of the right size and shape."""


@dataclass
class AliveEvent:
    t_s: float
    name: str
    up: bool


def wait_up(events: list[AliveEvent], lock: threading.Lock, name: str, after_s: float,
            timeout_s: float) -> float | None:
    """When ``name`` next came up after ``after_s`` (its token declared), waiting up to ``timeout_s``."""
    deadline = time.monotonic() + timeout_s
    while True:
        with lock:
            up = next((e.t_s for e in events if e.name == name and e.up and e.t_s > after_s), None)
        if up is not None or time.monotonic() >= deadline:
            return up
        time.sleep(0.02)


@dataclass
class Probe:
    session: zenoh.Session
    vehicle: str
    alive: list[AliveEvent] = field(default_factory=list)
    decode_errors: dict[tuple[str, int], dict[str, int]] = field(default_factory=dict)
    """(stage, pid) -> its latest malformed-payload counts per topic."""
    garbage_sent: int = 0
    on_alive: Callable[[AliveEvent], None] | None = None
    """Also told of every liveliness change (the agent passes them on)."""
    _samples: dict[str, bytes] = field(default_factory=dict)
    _lock: threading.Lock = field(default_factory=threading.Lock)

    def __post_init__(self) -> None:
        self._subs = [watch_alive(self.session, self.vehicle, self._on_alive),
                      watch_stats(self.session, self.vehicle, self._on_stats)]
        self._control = declare_publisher(self.session, self.vehicle, CONTROL)

    def _on_alive(self, sample: zenoh.Sample) -> None:
        event = AliveEvent(time.monotonic(), str(sample.key_expr).rsplit("/", 1)[-1],
                           sample.kind == zenoh.SampleKind.PUT)
        with self._lock:
            self.alive.append(event)
        if self.on_alive is not None:
            self.on_alive(event)

    def _on_stats(self, sample: zenoh.Sample) -> None:
        try:
            report = json.loads(Stats.decode(sample.payload.to_bytes()).json)
        except (DecodeError, ValueError):
            return
        with self._lock:
            self.decode_errors[(str(report.get("stage")), int(report.get("pid", 0)))] = dict(
                report.get("decode_errors", {}))

    def _sampler(self, name: str) -> Callable[[zenoh.Sample], None]:
        def keep(sample: zenoh.Sample) -> None:
            if name not in self._samples:
                self._samples[name] = sample.payload.to_bytes()
        return keep

    def wait_up(self, name: str, after_s: float, timeout_s: float) -> float | None:
        return wait_up(self.alive, self._lock, name, after_s, timeout_s)

    def errors_by_process(self) -> dict[str, dict[str, int]]:
        """``stage/pid`` -> malformed payloads per topic, as last reported."""
        with self._lock:
            return {f"{stage}/{pid}": dict(counts) for (stage, pid), counts in self.decode_errors.items()}

    def control(self, command: str, wait_s: float = 3.0) -> float:
        """Send arm / disarm / estop (three times, as ``lanepilot arm`` does); the time of the first."""
        deadline = time.monotonic() + wait_s
        while not self._control.matching_status.matching and time.monotonic() < deadline:
            time.sleep(0.02)
        msg = Control(command=CONTROL_COMMANDS.index(command), origin=b"lanepilot soak")
        sent = time.monotonic()
        for _ in range(3):
            msg.header.publish_ns = time.monotonic_ns()
            self._control.put(msg.encode())
            time.sleep(0.02)
        return sent

    def _take_samples(self) -> None:
        """A real payload of each pipeline topic, to mangle. Subscribed only for as long as that takes: a
        subscriber to frames for the whole run would have the hub relay 7 MB/s to the soak and load the
        pipeline it measures."""
        missing = [name for name in SAMPLE_TOPICS if name not in self._samples]
        if not missing:
            return
        subs = [self.session.declare_subscriber(TOPICS[name].key(self.vehicle), self._sampler(name))
                for name in missing]
        deadline = time.monotonic() + SAMPLE_WAIT_S
        while time.monotonic() < deadline and any(name not in self._samples for name in missing):
            time.sleep(0.02)
        for sub in subs:
            sub.undeclare()

    def garbage(self, seconds: float, rng: random.Random, stop: threading.Event) -> None:
        """Malformed payloads on every topic at ``GARBAGE_RATE_HZ`` for ``seconds``."""
        self._take_samples()
        keys = [t.key(self.vehicle) for t in TOPICS.values() if "*" not in t.suffix]
        keys.append(stats_key(self.vehicle, "soak"))
        pubs = [self.session.declare_publisher(k) for k in keys]
        try:
            deadline = time.monotonic() + seconds
            while time.monotonic() < deadline and not stop.is_set():
                for pub in pubs:
                    pub.put(self._mangled(rng))
                    self.garbage_sent += 1
                stop.wait(1.0 / GARBAGE_RATE_HZ)
        finally:
            for pub in pubs:
                pub.undeclare()

    def _mangled(self, rng: random.Random) -> bytes:
        real = self._samples.get(rng.choice(SAMPLE_TOPICS)) or self._samples.get(FRAMES.name) or b"LP\x01\x01"
        way = rng.randrange(4)
        if way == 0:
            return rng.randbytes(rng.randrange(0, 512))
        if way == 1:
            return real[:rng.randrange(0, max(1, len(real) - 1))]
        if way == 2:
            return b"XX" + real[2:]
        return real[:2] + bytes([NO_TYPE + rng.randrange(256 - NO_TYPE)]) + real[3:64]

    def close(self) -> None:
        for sub in self._subs:
            sub.undeclare()
        self._control.undeclare()


def counts_by_stage(decode_errors: dict[tuple[str, int], dict[str, int]]) -> dict[str, int]:
    totals: dict[str, int] = defaultdict(int)
    for (stage, _pid), counts in decode_errors.items():
        totals[stage] += sum(counts.values())
    return dict(totals)
