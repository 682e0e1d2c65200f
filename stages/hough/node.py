"""Hough stage process: edge maps -> one averaged left and one right lane, with segment counts."""

from __future__ import annotations

from lanepilot.base.config import AppConfig
from lanepilot.base.lifecycle import StopFlag
from lanepilot.bus.node import StageNode
from lanepilot.bus.topics import EDGES, LANES
from lanepilot.stages.hough.step import HoughStep
from lanepilot.stages.paramserver import serve_params
from lanepilot.stages.shell import run_stage
from lanepilot.stages.transform import run_transform


def hough_loop(config: AppConfig, node: StageNode, stop: StopFlag) -> None:
    step = HoughStep(config)
    serve_params(node, config, step.retune)
    run_transform(node, stop, EDGES, LANES, step)


def main(argv: list[str] | None = None) -> int:
    return run_stage("hough", hough_loop, argv)


if __name__ == "__main__":
    raise SystemExit(main())
