"""Preprocess stage process: frames -> masked Canny edge maps."""

from __future__ import annotations

from lanepilot.base.config import AppConfig
from lanepilot.base.lifecycle import StopFlag
from lanepilot.bus.node import StageNode
from lanepilot.bus.topics import EDGES, FRAMES
from lanepilot.stages.paramserver import serve_params
from lanepilot.stages.preprocess.step import PreprocessStep
from lanepilot.stages.shell import run_stage
from lanepilot.stages.transform import run_transform


def preprocess_loop(config: AppConfig, node: StageNode, stop: StopFlag) -> None:
    step = PreprocessStep(config)
    serve_params(node, config, step.retune)
    run_transform(node, stop, FRAMES, EDGES, step)


def main(argv: list[str] | None = None) -> int:
    return run_stage("preprocess", preprocess_loop, argv)


if __name__ == "__main__":
    raise SystemExit(main())
