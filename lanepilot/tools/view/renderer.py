"""Renders the web view's frames on the car, and only while someone watches.

"Someone watches" is Zenoh's matching status of the ``view/frame`` publisher: a web server (this
machine's or a laptop's) subscribes only while a browser is connected. Until then the renderer does
not even subscribe to the raw frames and edge maps, so an unwatched car spends nothing on the view.
A frame is drawn once tracking's steering for it has arrived (so hough's lanes and tracking's lanes
of that very frame are on it), or 150 ms after the frame if tracking is silent.
"""

from __future__ import annotations

import collections
import logging
import threading
import time
from typing import Any

import zenoh

from lanepilot.base.codec import DecodeError, Message
from lanepilot.base.config import AppConfig
from lanepilot.base.messages import Edges, Frame, Lanes, Steering, ViewFrame
from lanepilot.bus.node import declare_publisher
from lanepilot.bus.topics import EDGES, FRAMES, LANES, STEERING, VIEW, Topic
from lanepilot.tools.view.overlay import draw, jpeg

log = logging.getLogger("view")

KEEP = 16
LATE_S = 0.150
POLL_S = 0.2


class Renderer:
    def __init__(self, session: zenoh.Session, config: AppConfig) -> None:
        self.session = session
        self.vehicle = config.vehicle
        self.params = config.preprocess
        self.rendered = 0
        self._cond = threading.Condition()
        self._by_topic: dict[str, collections.OrderedDict[int, tuple[Message, float]]] = {
            name: collections.OrderedDict() for name in ("frames", "edges", "lanes", "steering")}
        self._pub = declare_publisher(session, self.vehicle, VIEW)
        self._small = [self._subscribe(LANES), self._subscribe(STEERING)]
        self._large: list[Any] = []
        self._stop = threading.Event()
        self._last = 0
        self._thread = threading.Thread(target=self._loop, name="view-render", daemon=True)
        self._thread.start()

    def _subscribe(self, topic: Topic) -> Any:
        cls = topic.message

        def on_sample(sample: zenoh.Sample) -> None:
            try:
                msg = cls.decode(sample.payload.to_bytes())
            except DecodeError:
                return
            with self._cond:
                slot = self._by_topic[topic.name]
                slot[msg.header.frame_id] = (msg, time.monotonic())
                while len(slot) > KEEP:
                    slot.popitem(last=False)
                self._cond.notify()

        return self.session.declare_subscriber(topic.key(self.vehicle), on_sample)

    @property
    def watched(self) -> bool:
        return bool(self._pub.matching_status.matching)

    def _watch(self, on: bool) -> None:
        if on and not self._large:
            self._large = [self._subscribe(FRAMES), self._subscribe(EDGES)]
            log.info("someone is watching: rendering the view")
        elif not on and self._large:
            for sub in self._large:
                sub.undeclare()
            self._large = []
            with self._cond:
                self._by_topic["frames"].clear()
                self._by_topic["edges"].clear()
            log.info("nobody is watching: view rendering paused")

    def _next(self) -> int | None:
        """The newest frame ready to draw: its steering is in, or it has waited long enough."""
        now = time.monotonic()
        for frame_id, (_, at) in reversed(self._by_topic["frames"].items()):
            if frame_id <= self._last:
                return None
            if frame_id in self._by_topic["steering"] or now - at > LATE_S:
                return frame_id
        return None

    def _loop(self) -> None:
        while not self._stop.is_set():
            self._watch(self.watched)
            with self._cond:
                frame_id = self._next()
                if frame_id is None:
                    self._cond.wait(POLL_S if self._large else POLL_S * 2)
                    continue
                parts = {name: slot.get(frame_id, (None, 0.0))[0] for name, slot in self._by_topic.items()}
                self._last = frame_id
            self._render(frame_id, parts)

    def _render(self, frame_id: int, parts: dict[str, Message | None]) -> None:
        frame, edges = parts["frames"], parts["edges"]
        lanes, steering = parts["lanes"], parts["steering"]
        assert isinstance(frame, Frame)
        camera = jpeg(draw(frame.image(), lanes if isinstance(lanes, Lanes) else None,
                           steering if isinstance(steering, Steering) else None, self.params))
        edge_map = jpeg(edges.image()) if isinstance(edges, Edges) else b""
        msg = ViewFrame(header=frame.header.derive(), width=frame.width, height=frame.height,
                        camera_bytes=len(camera), jpeg=camera + edge_map)
        msg.header.publish_ns = time.monotonic_ns()
        self._pub.put(msg.encode())
        self.rendered += 1
        log.debug("rendered frame %d", frame_id)

    def close(self) -> None:
        self._stop.set()
        with self._cond:
            self._cond.notify_all()
        self._thread.join(2)
        for sub in [*self._small, *self._large]:
            sub.undeclare()
        self._pub.undeclare()
