"""Capture as a paced stream of working-size frames: shared by the process shell and the in-process runner.

The capture time stamped here (monotonic ns, when the frame reached capture) travels down the whole
pipeline, so the serial stage's decision gives each frame's end-to-end latency.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Iterator

from lanepilot.base.codec import Header
from lanepilot.base.config import CaptureConfig
from lanepilot.base.lifecycle import StartupError, StopFlag
from lanepilot.base.messages import Frame
from lanepilot.stages.capture.flow import InFlightWindow
from lanepilot.stages.capture.luma import to_gray
from lanepilot.stages.capture.memory import is_memory_spec
from lanepilot.stages.capture.pacing import Pacer
from lanepilot.stages.capture.source import FrameSource, SourceError, resize_to
from lanepilot.stages.capture.sources import open_source
from lanepilot.stages.threads import limit_opencv_threads

log = logging.getLogger("capture")

DEFAULT_RATE_HZ = 30.0


def open_configured(cfg: CaptureConfig) -> tuple[FrameSource, float]:
    """The configured source and its pacing rate; a source that cannot open is a one-line StartupError.

    A ``memory`` source stores its frames at the working size, so no frame is resized while measuring.
    """
    limit_opencv_threads()
    size = (cfg.width, cfg.height) if is_memory_spec(cfg.source) else None
    try:
        source = open_source(cfg.source, loop=cfg.loop, seed=cfg.seed, fps=cfg.fps or None, size=size)
    except SourceError as error:
        raise StartupError(str(error)) from None
    return source, cfg.fps or source.nominal_fps or DEFAULT_RATE_HZ


def paced_frames(source: FrameSource, rate_hz: float, cfg: CaptureConfig, stop: StopFlag,
                 window: InFlightWindow | None = None, gray: bool = False) -> Iterator[Frame]:
    """Frames at ``rate_hz`` (or as fast as possible with max_rate) until the source ends or stop is set.

    With max_rate, a ``window`` (the capture process's) holds each frame back until few enough are in
    flight; in one process the caller's own loop does that. ``gray`` sends luma only (see ``luma``).
    """
    pacer = None if cfg.max_rate else Pacer(rate_hz)
    frame_id = 0
    while not stop.is_set():
        if pacer is not None:
            delay = pacer.wait_s(time.monotonic())
            if delay > 0 and stop.wait(delay):
                return
        elif window is not None:
            window.wait_turn(frame_id + 1)
        try:
            shot = source.read()
        except SourceError as error:
            raise StartupError(str(error)) from None
        if shot is None:
            log.info("end of source after %d frames", frame_id)
            return
        capture_ns = time.monotonic_ns()
        image = resize_to(shot.image, cfg.width, cfg.height)
        if gray:
            image = to_gray(image)
        frame_id += 1
        yield Frame(header=Header(frame_id=frame_id, capture_ns=capture_ns), width=cfg.width, height=cfg.height,
                    channels=1 if image.ndim == 2 else image.shape[2], truth_center=shot.truth_center,
                    truth_row=shot.truth_row_fraction, pixels=image)
        if cfg.max_frames and frame_id >= cfg.max_frames:
            log.info("reached max_frames=%d", cfg.max_frames)
            return
