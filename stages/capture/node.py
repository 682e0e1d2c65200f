"""Capture stage process: a frame source -> working-size frames on the bus, paced at the source's rate."""

from __future__ import annotations

import logging

from lanepilot.bus.node import StageNode
from lanepilot.bus.topics import FRAMES
from lanepilot.config import AppConfig
from lanepilot.lifecycle import StopFlag
from lanepilot.stage_runner import run_stage
from lanepilot.stages.capture.step import open_configured, paced_frames

log = logging.getLogger("capture")


def capture_loop(config: AppConfig, node: StageNode, stop: StopFlag) -> None:
    cfg = config.capture
    source, rate = open_configured(cfg)
    frames = node.publisher(FRAMES)
    node.ready()
    log.info("capturing %s at %s, %dx%d", cfg.source, "max rate" if cfg.max_rate else f"{rate:g} fps",
             cfg.width, cfg.height)
    with source:
        for frame in paced_frames(source, rate, cfg, stop):
            frames.put(frame)
    node.publish_stats()


def main(argv: list[str] | None = None) -> int:
    return run_stage("capture", capture_loop, argv)


if __name__ == "__main__":
    raise SystemExit(main())
