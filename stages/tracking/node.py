"""Tracking stage process: averaged lanes -> tracked lanes, three smoothed positions, and a command."""

from __future__ import annotations

from lanepilot.base.config import AppConfig
from lanepilot.base.lifecycle import StopFlag
from lanepilot.bus.node import StageNode
from lanepilot.bus.topics import LANES, STEERING
from lanepilot.stages.paramserver import serve_params
from lanepilot.stages.shell import run_stage
from lanepilot.stages.tracking.step import TrackingStep
from lanepilot.stages.transform import run_transform


def tracking_loop(config: AppConfig, node: StageNode, stop: StopFlag) -> None:
    step = TrackingStep(config)
    serve_params(node, config, step.retune)
    run_transform(node, stop, LANES, STEERING, step, lambda: {"stops": step.stops})


def main(argv: list[str] | None = None) -> int:
    return run_stage("tracking", tracking_loop, argv)


if __name__ == "__main__":
    raise SystemExit(main())
