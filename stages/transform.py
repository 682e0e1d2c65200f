"""The generic shell of a one-in, one-out stage (preprocess, hough, tracking): its wiring-table entry
says what it reads, what it writes, its step and the config section it takes and serves live.

``python -m lanepilot.stages.hough`` (each stage package's ``__main__``) runs this shell for that
stage, so a process is named for what it runs (``ps``, ``top``, the perf suite) while the shell is one.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from lanepilot.base.config import AppConfig
from lanepilot.base.lifecycle import StopFlag
from lanepilot.bus.node import StageNode
from lanepilot.bus.topics import Topic
from lanepilot.bus.wiring import BY_NAME, ProcessSpec
from lanepilot.stages.paramserver import serve_params
from lanepilot.stages.shell import run_stage

TAKE_TIMEOUT_S = 0.2


def run_transform(node: StageNode, stop: StopFlag, source: Topic, sink: Topic, step: Callable[[Any], Any],
                  extra_stats: Callable[[], dict[str, Any]] | None = None) -> None:
    """Take the newest input, run the step, publish; until stopped."""
    inbox = node.subscribe(source)
    outbox = node.publisher(sink)
    node.ready(extra_stats)
    while not stop.is_set():
        item = inbox.take(timeout=TAKE_TIMEOUT_S)
        if item is not None:
            outbox.put(step(item[0]))


def transform_loop(spec: ProcessSpec) -> Callable[[AppConfig, StageNode, StopFlag], None]:
    def loop(config: AppConfig, node: StageNode, stop: StopFlag) -> None:
        step = spec.build_step(config)
        serve_params(node, config, step.retune)
        run_transform(node, stop, spec.inputs[0], spec.outputs[0], step, getattr(step, "stats", None))

    return loop


def main(stage: str, argv: list[str] | None = None) -> int:
    spec = BY_NAME[stage]
    return run_stage(stage, transform_loop(spec), argv)
