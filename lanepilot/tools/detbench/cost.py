"""Bench 6, cost: ms a frame of preprocess + Hough (+ tracking), the chosen detector against the paper's.

Both run at 320x240 on the same frames (the DeepPiCar sequence, real 320x240 footage, or the
synthetic road without the shared data), in interleaved runs so a busy machine slows both alike;
each run's figure is its median frame, and the bench reports the median run. Only the stage cores
are timed (eval's ``Detector``, then the tracker's update), not decoding or resizing.
"""

from __future__ import annotations

import logging
import statistics
import time
from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from lanepilot.base.config import AppConfig
from lanepilot.stages.capture.synthetic import SyntheticRoad
from lanepilot.tools.evaluation.detector import Detector
from lanepilot.tools.evaluation.runner import new_tracker

from .sequence import SEQUENCE_DIR
from .settings import Settings
from .verdict import BenchResult, Row, at_most

__all__ = ["COLUMNS", "MAX_RATIO", "Timing", "cost_frames", "run_cost", "time_pipeline"]

log = logging.getLogger(__name__)

SIZE = (320, 240)
MAX_RATIO = 3.0
RUNS, QUICK_RUNS = 9, 2
QUICK_FRAMES = 30
SYNTHETIC_FRAMES = 112
COLUMNS = ("pipeline", "preset", "camera", "preprocess+hough ms [runs]", "+tracking ms [runs]", "vs paper")


@dataclass(frozen=True)
class Timing:
    """One run over the frames: the median frame's ms for detection alone and with tracking."""

    detect_ms: float
    total_ms: float


def cost_frames(settings: Settings) -> tuple[list[np.ndarray], str]:
    """The frames to time and what they are."""
    folder = settings.data / SEQUENCE_DIR
    paths = sorted(folder.glob("*.png")) if folder.is_dir() else []
    images = [img for img in (cv2.imread(str(p), cv2.IMREAD_COLOR) for p in paths) if img is not None]
    what = f"the {len(images)} DeepPiCar sequence frames"
    if not images:
        road = SyntheticRoad(seed=0, width=SIZE[0], height=SIZE[1])
        images = [road.render(i).image for i in range(SYNTHETIC_FRAMES)]
        what = f"{len(images)} synthetic-road frames (no shared data)"
    if settings.quick:
        images = images[:QUICK_FRAMES]
        what += f", the first {len(images)} (quick)"
    return images, what


def time_pipeline(config: AppConfig, images: Sequence[np.ndarray]) -> Timing:
    """Run the frames through a fresh detector and tracker; median ms of the frames."""
    detector = Detector(config)
    tracker = new_tracker(config, detector)
    detect, total = [], []
    for image in images:
        detection = detector(image)
        start = time.perf_counter()
        tracker.update(detection.left, detection.right)
        track_ms = 1e3 * (time.perf_counter() - start)
        detect.append(detection.ms)
        total.append(detection.ms + track_ms)
    return Timing(statistics.median(detect), statistics.median(total))


def _spread(values: Sequence[float]) -> str:
    return f"{statistics.median(values):.2f} [{min(values):.2f}-{max(values):.2f}]"


def run_cost(settings: Settings) -> BenchResult:
    result = BenchResult("cost", "Cost at 320x240: the chosen detector against the paper's", COLUMNS, label_cells=1)
    size = {"capture": {"width": SIZE[0], "height": SIZE[1]}}
    chosen, paper = settings.config(extra=size), settings.paper_config(size)
    images, what = cost_frames(settings)
    runs = QUICK_RUNS if settings.quick else RUNS
    timings: dict[str, list[Timing]] = {"paper": [], "chosen": []}
    for i in range(runs):
        # Interleaved, and in turn first: a machine that warms up or gets busier slows both alike.
        order = (("paper", paper), ("chosen", chosen))
        for name, config in order if i % 2 == 0 else order[::-1]:
            timings[name].append(time_pipeline(config, images))
        log.info("cost: run %d/%d: paper %.2f ms, %s %.2f ms a frame (with tracking)", i + 1, runs,
                 timings["paper"][-1].total_ms, chosen.preset, timings["chosen"][-1].total_ms)
    medians = {name: statistics.median(t.total_ms for t in ts) for name, ts in timings.items()}
    ratio = medians["chosen"] / medians["paper"] if medians["paper"] > 0 else None
    for name, config in (("paper", paper), ("chosen", chosen)):
        ts = timings[name]
        result.add(Row(
            cells=(name, config.preset, config.camera, _spread([t.detect_ms for t in ts]),
                   _spread([t.total_ms for t in ts]),
                   "1.00x" if name == "paper" else ("-" if ratio is None else f"{ratio:.2f}x")),
            checks=(at_most("vs paper", ratio, MAX_RATIO, "x"),) if name == "chosen" else (),
            data={"detect_ms": [t.detect_ms for t in ts], "total_ms": [t.total_ms for t in ts]},
        ))
    result.notes.append(f"On {what}; {runs} interleaved runs each, a run's figure is its median frame, shown as "
                        "the median run [fastest-slowest]; the ratio compares medians with tracking.")
    return result
