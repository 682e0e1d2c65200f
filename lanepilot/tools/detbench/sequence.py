"""Bench 5, the tracking stage on real consecutive footage: the first 112 frames of the DeepPiCar video.

The dev labels cover every fourth of them (``deeppicar/frames/`` holds the same images). Every frame
goes through the detector and the tracking stage's core in order, as on the car; the labelled ones
are scored twice, on the tracked lanes and on the frame's own detection. This is eval's chain for
``tape+tracking`` (its detector, tracker and mapping), fed every frame instead of every fourth.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import cv2

from lanepilot.tools.evaluation.detector import Detector
from lanepilot.tools.evaluation.labels import EGO_FILE, FrameLabel, load_ego_lanes
from lanepilot.tools.evaluation.runner import camera_for, new_tracker, predict, tracked_prediction
from lanepilot.tools.evaluation.scoring import FrameScore, SourceSummary, score_frame, summarize

from .settings import Settings
from .verdict import BenchResult, Row, at_least, rate_text

__all__ = ["COLUMNS", "QUICK_FRAMES", "SEQUENCE_DIR", "SequenceFrame", "run_sequence", "sequence_frames"]

log = logging.getLogger(__name__)

SEQUENCE_DIR = Path("deeppicar") / "sequence"
SOURCE = "tape"
TARGET_PCT = 95.0
QUICK_FRAMES = 40
COLUMNS = ("lanes", "frames run", "labelled", "every tape [95% CI]", "both tapes [95% CI]", "err p90 %")


@dataclass(frozen=True)
class SequenceFrame:
    """One consecutive frame: its index in the video, its image, and its label when it has one."""

    index: int
    image: Path
    label: FrameLabel | None


def _index(path: Path) -> int | None:
    parts = path.stem.split("_")
    return int(parts[1]) if len(parts) >= 2 and parts[1].isdigit() else None


def sequence_frames(root: Path) -> list[SequenceFrame]:
    """The consecutive frames in video order, each with the dev label of the same image (by name)."""
    labels: dict[str, FrameLabel] = {}
    ego = root / EGO_FILE
    if ego.is_file():
        for label in load_ego_lanes(ego):
            if label.source == SOURCE:
                labels.setdefault(label.image.name, label)
    frames = []
    for path in sorted((root / SEQUENCE_DIR).glob("*.png")):
        index = _index(path)
        if index is not None:
            frames.append(SequenceFrame(index, path, labels.get(path.name)))
    return sorted(frames, key=lambda f: f.index)


def _row(name: str, run: int, summary: SourceSummary, checked: bool) -> Row:
    s = summary
    every = s.all_found
    value = None if every.rate is None else 100.0 * every.rate
    return Row(
        cells=(name, str(run), str(s.frames), rate_text(every.k, every.n, every.low, every.high),
               rate_text(s.both.k, s.both.n, s.both.low, s.both.high),
               "-" if s.error_p90 is None else f"{s.error_p90:.2f}"),
        checks=(at_least("every tape", value, TARGET_PCT, "%"),) if checked else (),
        data={"summary": s.as_dict()},
    )


def run_sequence(settings: Settings) -> BenchResult:
    result = BenchResult("sequence", "Real tape sequence: tracking over 112 consecutive DeepPiCar frames", COLUMNS,
                         label_cells=1)
    folder = settings.data / SEQUENCE_DIR
    if not folder.is_dir():
        result.skipped = f"no sequence folder {folder}"
        return result
    frames = sequence_frames(settings.data)
    if settings.quick:
        frames = frames[:QUICK_FRAMES]
    if not any(f.label for f in frames):
        result.skipped = f"no labelled frame among the {len(frames)} in {folder}"
        return result
    camera = camera_for(SOURCE, None)
    config = settings.config(camera)
    detector = Detector(config)
    tracker = new_tracker(config, detector)
    tracked: list[FrameScore] = []
    detected: list[FrameScore] = []
    ms: list[float] = []
    run = 0
    for frame in frames:
        image = cv2.imread(str(frame.image), cv2.IMREAD_COLOR)
        if image is None:
            log.warning("%s: unreadable, skipped (the tracker sees a gap)", frame.image)
            continue
        run += 1
        detection = detector(image)
        ms.append(detection.ms)
        if frame.label is None:
            tracker.update(detection.left, detection.right)
            continue
        detected.append(score_frame(frame.label, predict(frame.label, detection)))
        tracked.append(score_frame(frame.label, tracked_prediction(frame.label, detection, tracker)))
    log.info("sequence: %d frames run, %d labelled scored", run, len(tracked))
    result.add(_row("tracked (tracking stage, every frame)", run, summarize("tracked", tracked, ms), True))
    result.add(_row("detected (frame by frame)", run, summarize("detected", detected, ms), False))
    result.notes.append(
        f"Preset {settings.preset_name} at the `{camera}` camera profile; frames {frames[0].index:03d}-"
        f"{frames[-1].index:03d} in order, the labelled ones every fourth (dev labels of the same images).")
    if settings.quick:
        result.notes.append(f"Quick: the first {QUICK_FRAMES} frames only.")
    return result
