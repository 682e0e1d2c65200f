"""Capture stage process: a frame source -> working-size frames on the bus, paced at the source's rate.

The capture time stamped here (monotonic ns, when the frame reached capture) travels down the whole
pipeline, so the serial stage's decision gives each frame's end-to-end latency.
"""

from __future__ import annotations

import logging
import time

from lanepilot.bus.messages import Frame, Header
from lanepilot.bus.node import StageNode
from lanepilot.bus.topics import FRAMES
from lanepilot.config import AppConfig
from lanepilot.lifecycle import StartupError, StopFlag
from lanepilot.stage_runner import run_stage
from lanepilot.stages.capture.sources import Pacer, SourceError, open_source, resize_to

log = logging.getLogger("capture")

DEFAULT_RATE_HZ = 30.0


def capture_loop(config: AppConfig, node: StageNode, stop: StopFlag) -> None:
    cfg = config.capture
    try:
        source = open_source(cfg.source, loop=cfg.loop, seed=cfg.seed, fps=cfg.fps or None)
    except SourceError as error:
        raise StartupError(str(error)) from None
    rate = cfg.fps or source.nominal_fps or DEFAULT_RATE_HZ
    pacer = None if cfg.max_rate else Pacer(rate)
    frames = node.publisher(FRAMES)
    node.ready()
    log.info("capturing %s at %s, %dx%d", cfg.source, "max rate" if pacer is None else f"{rate:g} fps",
             cfg.width, cfg.height)
    frame_id = 0
    with source:
        while not stop.is_set():
            if pacer is not None:
                delay = pacer.wait_s(time.monotonic())
                if delay > 0 and stop.wait(delay):
                    break
            try:
                shot = source.read()
            except SourceError as error:
                raise StartupError(str(error)) from None
            if shot is None:
                log.info("end of source after %d frames", frame_id)
                break
            capture_ns = time.monotonic_ns()
            image = resize_to(shot.image, cfg.width, cfg.height)
            frame_id += 1
            frames.put(Frame(header=Header(frame_id=frame_id, capture_ns=capture_ns), width=cfg.width,
                             height=cfg.height, channels=3, truth_center=shot.truth_center,
                             truth_row=shot.truth_row_fraction, pixels=image))
            if cfg.max_frames and frame_id >= cfg.max_frames:
                log.info("reached max_frames=%d", cfg.max_frames)
                break
    node.publish_stats()


def main(argv: list[str] | None = None) -> int:
    return run_stage("capture", capture_loop, argv)


if __name__ == "__main__":
    raise SystemExit(main())
