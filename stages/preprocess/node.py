"""Preprocess stage process: frames -> masked Canny edge maps."""

from __future__ import annotations

from lanepilot.bus.node import StageNode
from lanepilot.bus.topics import EDGES, FRAMES
from lanepilot.config import AppConfig
from lanepilot.lifecycle import StopFlag
from lanepilot.stage_runner import run_stage
from lanepilot.stages.preprocess.step import PreprocessStep
from lanepilot.transform import run_transform


def preprocess_loop(config: AppConfig, node: StageNode, stop: StopFlag) -> None:
    run_transform(node, stop, FRAMES, EDGES, PreprocessStep(config))


def main(argv: list[str] | None = None) -> int:
    return run_stage("preprocess", preprocess_loop, argv)


if __name__ == "__main__":
    raise SystemExit(main())
