"""The world's endpoint on the bus: it publishes camera frames and collects what the pipeline made of them.

The world is not a stage: it publishes ``sim/camera`` (which the capture stage's ``sim`` source takes)
and listens to ``hough/lanes``, ``tracking/steering`` and ``serial/decision``, keyed by frame id, so
each rendered frame can be matched to its detected lanes, its tracking output and the serial stage's
decision. Payloads that fail to decode are counted and dropped, as in every stage.
"""

from __future__ import annotations

import collections
import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import zenoh

from lanepilot.base.codec import DecodeError, Header, Message
from lanepilot.base.config import AppConfig
from lanepilot.base.messages import Frame, Lanes, SerialDecision, Steering
from lanepilot.bus.node import declare_publisher, watch_alive
from lanepilot.bus.session import open_stage_session
from lanepilot.bus.topics import DECISIONS, LANES, SIM_CAMERA, STEERING, Topic
from lanepilot.bus.wiring import PIPELINE as WIRING

KEEP_FRAMES = 512
PRODUCTS_WAIT_S = 0.2
PIPELINE = tuple(p.name for p in WIRING)


class SimBus:
    def __init__(self, config: AppConfig) -> None:
        self.vehicle = config.vehicle
        self.session = open_stage_session(config.bus)
        self.decode_errors: collections.Counter[str] = collections.Counter()
        self._cond = threading.Condition()
        self._by_topic: dict[str, dict[int, tuple[Any, int]]] = {"lanes": {}, "steering": {}, "decisions": {}}
        self._alive: set[str] = set()
        self._camera = declare_publisher(self.session, self.vehicle, SIM_CAMERA)
        self._subs = [self._subscribe(t) for t in (LANES, STEERING, DECISIONS)]
        self._subs.append(watch_alive(self.session, self.vehicle, self._on_alive))

    def _subscribe(self, topic: Topic) -> Any:
        cls = topic.message
        store = self._by_topic[topic.name]

        def on_sample(sample: zenoh.Sample) -> None:
            now = time.monotonic_ns()
            try:
                msg: Message = cls.decode(sample.payload.to_bytes())
            except (DecodeError, ValueError, TypeError):
                self.decode_errors[topic.name] += 1
                return
            with self._cond:
                store[msg.header.frame_id] = (msg, now)
                if len(store) > KEEP_FRAMES:
                    for key in sorted(store)[: len(store) - KEEP_FRAMES]:
                        del store[key]
                self._cond.notify_all()

        return self.session.declare_subscriber(topic.key(self.vehicle), on_sample)

    def _on_alive(self, sample: zenoh.Sample) -> None:
        name = str(sample.key_expr).rsplit("/", 1)[-1]
        with self._cond:
            if sample.kind == zenoh.SampleKind.PUT:
                self._alive.add(name)
            else:
                self._alive.discard(name)
            self._cond.notify_all()

    def wait_ready(self, timeout_s: float, give_up: Callable[[], bool]) -> bool:
        """Until every stage holds its liveliness token and the capture stage listens to the camera."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline and not give_up():
            with self._cond:
                up = set(PIPELINE) <= self._alive
            if up and self._camera.matching_status.matching:
                return True
            time.sleep(0.02)
        return False

    def alive(self) -> set[str]:
        with self._cond:
            return set(self._alive)

    def publish(self, frame_id: int, image: np.ndarray, truth_center: float | None, truth_row: float | None) -> int:
        """One camera frame (BGR); returns its publish time (monotonic ns)."""
        h, w = image.shape[:2]
        now = time.monotonic_ns()
        frame = Frame(header=Header(frame_id=frame_id, capture_ns=now, publish_ns=now), width=w, height=h,
                      channels=3, truth_center=truth_center, truth_row=truth_row, pixels=image)
        self._camera.put(frame.encode())
        return now

    def wait_decision(self, frame_id: int, timeout_s: float) -> bool:
        """Whether the serial stage's decision for ``frame_id`` arrived within ``timeout_s``."""
        store = self._by_topic["decisions"]
        with self._cond:
            return self._cond.wait_for(lambda: frame_id in store, timeout_s)

    def decision_value(self, frame_id: int) -> int | None:
        """The value the serial stage decided for ``frame_id`` (None if no decision yet), leaving it queued."""
        with self._cond:
            item = self._by_topic["decisions"].get(frame_id)
        return None if item is None else item[0].value

    def take(self, frame_id: int) -> tuple[Lanes | None, Steering | None, SerialDecision | None, int | None]:
        """The frame's lanes, steering and decision (each None if it never came) and the decision's arrival.

        In a peer mesh each stage sends to this session over its own link, so a frame's decision can
        arrive before the lanes and steering it was made from: with a decision in hand, those are waited
        for a moment (they were published before it) rather than recorded as missing.
        """
        with self._cond:
            if frame_id in self._by_topic["decisions"]:
                self._cond.wait_for(lambda: all(frame_id in self._by_topic[t] for t in ("lanes", "steering")),
                                    PRODUCTS_WAIT_S)
            lanes = self._by_topic["lanes"].pop(frame_id, (None, 0))[0]
            steering = self._by_topic["steering"].pop(frame_id, (None, 0))[0]
            decision, arrived = self._by_topic["decisions"].pop(frame_id, (None, None))
        return lanes, steering, decision, arrived

    def close(self) -> None:
        for sub in self._subs:
            sub.undeclare()
        self._camera.undeclare()
        self.session.close()
