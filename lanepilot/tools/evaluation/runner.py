"""Run a detector over labelled frames, one source at a time, and score every frame once.

Each source gets its own config (preset, then the source's camera profile, then the user's file and
flags), chosen before its first frame and never changed per frame. Where frames form a sequence
(frames of one video, in order) the lanes can also be run through the tracking stage's Kalman core,
scored separately, since a tracker is only meaningful across consecutive frames.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import cv2

from lanepilot.base.config import AppConfig

from .detector import Detection, Detector
from .labels import FrameLabel, group_by_source
from .scoring import DEFAULT_TOLERANCE, FrameScore, Prediction, SourceSummary, score_frame, summarize

__all__ = [
    "CAMERA_FOR_SOURCE",
    "SPLITS",
    "FrameResult",
    "Progress",
    "SourceRun",
    "camera_for",
    "ScoredFrame",
    "run_sources",
    "split_frames",
    "summarize_frames",
]

log = logging.getLogger(__name__)

# The camera profile of each known source; anything else runs with the paper's.
CAMERA_FOR_SOURCE = {"tusimple": "tusimple", "culane": "culane", "tape": "tape", "held-out-dashcam": "dashcam"}
TRACKED_SUFFIX = "+tracking"
SEQUENCE_SUFFIX = "+sequence"
SEQUENCE_FOLDER = "sequence"
"""Where a video's consecutive frames lie, beside its labelled frames' folder (the DeepPiCar data)."""
SPLITS = ("all", "tune", "report")
"""``--split``: every frame, the tuning half, or the reporting half (``split_frames``)."""


def split_frames(frames: Sequence[FrameLabel], split: str) -> list[FrameLabel]:
    """One half of every source's frames, by a rule fixed before any tuning (issue 14).

    Each source's frames in path order, which is time order within a clip (and the order of the
    clips): the first half, rounded up, is for tuning, the rest for reporting. The later half of a
    video imitates a held-out set better than every other frame would, since neighbouring frames
    look alike.
    """
    if split not in SPLITS:
        raise ValueError(f"split must be one of {', '.join(SPLITS)}, got {split!r}")
    if split == "all":
        return list(frames)
    chosen: list[FrameLabel] = []
    for labels in group_by_source(frames).values():
        ordered = sorted(labels, key=lambda f: str(f.image))
        half = (len(ordered) + 1) // 2
        chosen.extend(ordered[:half] if split == "tune" else ordered[half:])
    return chosen


def camera_for(source: str, override: str | None) -> str:
    """The camera profile a source runs with: the user's choice for every source, else the source's own."""
    if override and override != "auto":
        return override
    return CAMERA_FOR_SOURCE.get(source, "paper")


@dataclass
class FrameResult:
    """One frame: its label, what was predicted at the label's rows, its score and the detection."""

    label: FrameLabel
    prediction: Prediction
    score: FrameScore
    ms: float
    detection: Detection | None = field(default=None, repr=False)

    def record(self, root: Path) -> dict[str, Any]:
        """The frame's record for ``results.json``."""
        try:
            image = str(self.label.image.relative_to(root))
        except ValueError:
            image = str(self.label.image)
        rows = {}
        for i, row in enumerate(self.label.rows):
            rows[str(row.y)] = {
                "x_left": _round(self.prediction.x_left[i]),
                "x_right": _round(self.prediction.x_right[i]),
                "label_x_left": row.x_left,
                "label_x_right": row.x_right,
            }
        s = self.score
        return {
            "image": image,
            "source": self.label.source,
            "label_format": self.label.label_format,
            "rows": rows,
            "found_left": s.found_left,
            "found_right": s.found_right,
            "both_found": s.both,
            "all_labelled_found": s.all_found,
            "error_pct": _round(s.error_pct, 3),
            "ms": round(self.ms, 3),
        }


def _round(value: float | None, digits: int = 1) -> float | None:
    return None if value is None else round(value, digits)


class ScoredFrame(Protocol):
    """What a run's frame offers the report: a pair label's ``FrameResult`` or a line's ``LineResult``."""

    score: FrameScore
    ms: float

    def record(self, root: Path) -> dict[str, Any]: ...


@dataclass
class SourceRun:
    """One source's results: the camera profile it ran with, its frames and its summary."""

    source: str
    camera: str
    frames: Sequence[ScoredFrame]
    summary: SourceSummary


class Progress:
    """Progress as log lines: at most one every ``interval_s``, and always the last."""

    def __init__(self, total: int, interval_s: float = 2.0) -> None:
        self.total = total
        self.done = 0
        self._interval = interval_s
        self._last = time.monotonic()
        self._start = self._last

    def step(self, what: str) -> None:
        self.done += 1
        now = time.monotonic()
        if self.done == self.total or now - self._last >= self._interval:
            self._last = now
            filled = int(20 * self.done / max(1, self.total))
            log.info(
                "[%s%s] %d/%d frames, %.1f s (%s)",
                "#" * filled,
                "." * (20 - filled),
                self.done,
                self.total,
                now - self._start,
                what,
            )


def predict(label: FrameLabel, detection: Detection) -> Prediction:
    """The detection's x at the label's rows."""
    return Prediction(
        x_left=tuple(detection.x_at("left", row.y) for row in label.rows),
        x_right=tuple(detection.x_at("right", row.y) for row in label.rows),
    )


def tracked_prediction(label: FrameLabel, detection: Detection, tracker: Any, interval: float = 1.0) -> Prediction:
    """The tracker's lanes after this frame, ``interval`` recording frames after the last it saw."""
    out = tracker.update(detection.left, detection.right, interval)
    sx = detection.image_size[0] / detection.work_size[0]
    sy = detection.image_size[1] / detection.work_size[1]

    def at(line: Any, y: float) -> float | None:
        return None if line is None else float(line.x_at(y / sy) * sx)

    return Prediction(
        x_left=tuple(at(out.left, row.y) for row in label.rows),
        x_right=tuple(at(out.right, row.y) for row in label.rows),
    )


def run_sources(
    frames: Sequence[FrameLabel],
    config_for: Callable[[str], tuple[str, AppConfig]],
    *,
    track: bool = False,
    tolerance: float = DEFAULT_TOLERANCE,
) -> list[SourceRun]:
    """Detect and score every frame, grouped by source; ``config_for(source)`` gives (camera, config).

    With ``track``, sources whose frames form sequences get a second run, ``<source>+tracking``,
    scoring the tracking stage's lanes (the tracker restarts at each new sequence). Labelled frames
    that sample a recording (DeepPiCar's every fourth) reach the tracker that many frames apart, from
    their names' indices; a recording's frame is read as one of the tracker's reference frames.
    """
    groups = group_by_source(frames)
    progress = Progress(sum(len(g) for g in groups.values()))
    runs = []
    for source, labels in groups.items():
        camera, config = config_for(source)
        detector = Detector(config)
        log.info("%s: %d frames, camera profile %s, %dx%d", source, len(labels), camera, *detector.size)
        results: list[FrameResult] = []
        tracked: list[FrameResult] = []
        tracker: Any = None
        sequence = None
        last_index: int | None = None
        for label in labels:
            image = cv2.imread(str(label.image), cv2.IMREAD_COLOR)
            if image is None:
                log.warning("%s: unreadable image, skipped", label.image)
                progress.step(source)
                continue
            detection = detector(image)
            prediction = predict(label, detection)
            score = score_frame(label, prediction, tolerance)
            results.append(FrameResult(label, prediction, score, detection.ms, detection))
            if track and label.sequence:
                if label.sequence != sequence:
                    tracker, sequence, last_index = new_tracker(config, detector), label.sequence, None
                index = _frame_index(label.image)
                gap = index - last_index if index is not None and last_index is not None else 0
                last_index = index
                tp = tracked_prediction(label, detection, tracker, float(gap) if gap > 0 else 1.0)
                tracked.append(FrameResult(label, tp, score_frame(label, tp, tolerance), detection.ms, None))
            progress.step(source)
        runs.append(SourceRun(source, camera, results, summarize_frames(source, results)))
        if tracked:
            name = source + TRACKED_SUFFIX
            runs.append(SourceRun(name, camera, tracked, summarize_frames(name, tracked)))
        if track:
            consecutive = _run_consecutive(labels, config, camera, tolerance)
            if consecutive:
                name = source + SEQUENCE_SUFFIX
                runs.append(SourceRun(name, camera, consecutive, summarize_frames(name, consecutive)))
    return runs


def _frame_index(path: Path) -> int | None:
    """The frame index of a ``<video>_<index>_...`` name, None for any other name."""
    parts = path.stem.split("_")
    return int(parts[1]) if len(parts) >= 2 and parts[1].isdigit() else None


def consecutive_frames(labels: Sequence[FrameLabel]) -> list[tuple[Path, FrameLabel | None]]:
    """A labelled sequence's every frame, in order, from its ``sequence/`` folder, with its label if any.

    The labelled frames of a video may be a sample of it (every fourth, for DeepPiCar); when the data
    also holds the consecutive frames (a ``sequence`` folder beside the labelled frames' folder, the
    frames named as the labelled ones are), tracking runs over every one of them, as on the car, and
    is scored at the labelled ones. Only frames from the first to the last labelled index are run, so
    a split's half stays its own.
    """
    by_sequence: dict[str, list[FrameLabel]] = {}
    for label in labels:
        if label.sequence and _frame_index(label.image) is not None:
            by_sequence.setdefault(label.sequence, []).append(label)
    out: list[tuple[Path, FrameLabel | None]] = []
    for group in by_sequence.values():
        folder = group[0].image.parent.parent / SEQUENCE_FOLDER
        video = group[0].image.stem.split("_")[0]
        if not folder.is_dir():
            continue
        named = {label.image.name: label for label in group}
        indices = [_frame_index(label.image) or 0 for label in group]
        first, last = min(indices), max(indices)
        indexed = [(_frame_index(p), p) for p in folder.glob(f"{video}_*") if p.suffix.lower() in (".png", ".jpg")]
        frames = [p for i, p in sorted((i, p) for i, p in indexed if i is not None and first <= i <= last)]
        if not any(p.name in named for p in frames):
            continue
        out.extend((p, named.get(p.name)) for p in frames)
    return out


def _run_consecutive(
    labels: Sequence[FrameLabel], config: AppConfig, camera: str, tolerance: float
) -> list[FrameResult]:
    """Track over a sequence's consecutive frames and score the labelled ones (``<source>+sequence``)."""
    frames = consecutive_frames(labels)
    if not frames:
        return []
    detector = Detector(config)
    tracker = new_tracker(config, detector)
    log.info("%s: tracking over %d consecutive frames", labels[0].source, len(frames))
    results = []
    for path, label in frames:
        image = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if image is None:
            log.warning("%s: unreadable image, skipped", path)
            continue
        detection = detector(image)
        if label is None:
            tracker.update(detection.left, detection.right)
            continue
        tp = tracked_prediction(label, detection, tracker)
        results.append(FrameResult(label, tp, score_frame(label, tp, tolerance), detection.ms, None))
    return results


def summarize_frames(source: str, results: Sequence[ScoredFrame]) -> SourceSummary:
    """One run's summary from its frames' scores and detector times."""
    return summarize(source, [r.score for r in results], [r.ms for r in results])


def new_tracker(config: AppConfig, detector: Detector) -> Any:
    """A tracker for a sequence of labelled frames, with the config's tracking parameters."""
    # Imported here: the tracking core loads filterpy and scipy (about a second), needed only now.
    from lanepilot.stages.tracking.core import LaneTracker

    width, height = detector.size
    return LaneTracker(config.tracking, width, height, detector.roi_top())
