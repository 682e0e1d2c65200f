"""Capture stage process: a frame source -> working-size frames on the bus, paced at the source's rate."""

from __future__ import annotations

import logging
import time

from lanepilot.base.config import AppConfig
from lanepilot.base.lifecycle import StopFlag
from lanepilot.bus.node import StageNode
from lanepilot.bus.topics import DECISIONS, FRAMES, SIM_CAMERA
from lanepilot.stages.capture.flow import InFlightWindow
from lanepilot.stages.capture.gate import wait_for_go
from lanepilot.stages.capture.luma import gray_on_bus
from lanepilot.stages.capture.simsource import SIM_SOURCE, captured_frame
from lanepilot.stages.capture.step import open_configured, paced_frames
from lanepilot.stages.shell import run_stage

log = logging.getLogger("capture")


def capture_loop(config: AppConfig, node: StageNode, stop: StopFlag) -> None:
    cfg = config.capture
    if cfg.source == SIM_SOURCE:
        sim_loop(config, node, stop)
        return
    source, rate = open_configured(cfg)
    frames = node.publisher(FRAMES)
    window = InFlightWindow(node.subscribe(DECISIONS)) if cfg.max_rate else None
    node.ready()
    with source:
        if not wait_for_go(stop):
            return
        log.info("capturing %s at %s, %dx%d", cfg.source, "max rate" if cfg.max_rate else f"{rate:g} fps",
                 cfg.width, cfg.height)
        for frame in paced_frames(source, rate, cfg, stop, window, gray_on_bus(config)):
            frames.put(frame)
    node.publish_stats()


def sim_loop(config: AppConfig, node: StageNode, stop: StopFlag) -> None:
    """The simulator's camera: each frame on ``sim/camera`` becomes a captured frame; the world paces."""
    cfg = config.capture
    camera = node.subscribe(SIM_CAMERA)
    frames = node.publisher(FRAMES)
    node.ready()
    if not wait_for_go(stop):
        return
    log.info("capturing the simulator's camera (%s) at %dx%d", SIM_CAMERA.suffix, cfg.width, cfg.height)
    count = 0
    while not stop.is_set():
        item = camera.take(timeout=0.2)
        if item is None:
            continue
        frames.put(captured_frame(item[0], cfg.width, cfg.height, time.monotonic_ns()))
        count += 1
        if cfg.max_frames and count >= cfg.max_frames:
            log.info("reached max_frames=%d", cfg.max_frames)
            break
    node.publish_stats()


def main(argv: list[str] | None = None) -> int:
    return run_stage("capture", capture_loop, argv)


if __name__ == "__main__":
    raise SystemExit(main())
