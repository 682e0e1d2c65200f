"""The loop of a one-in, one-out stage process: take the newest input, run the step, publish."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from lanepilot.base.lifecycle import StopFlag
from lanepilot.bus.node import StageNode
from lanepilot.bus.topics import Topic


def run_transform(node: StageNode, stop: StopFlag, source: Topic, sink: Topic, step: Callable[[Any], Any],
                  extra_stats: Callable[[], dict[str, Any]] | None = None) -> None:
    inbox = node.subscribe(source)
    outbox = node.publisher(sink)
    node.ready(extra_stats)
    while not stop.is_set():
        item = inbox.take(timeout=0.2)
        if item is not None:
            outbox.put(step(item[0]))
