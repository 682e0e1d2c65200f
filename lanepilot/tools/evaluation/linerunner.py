"""Run the detector over single-line labels, one source at a time, and score each labelled line.

A source's frames run with one config, as ``runner`` runs pair labels. The lane model is the
config's ``[lanes] model``; left at ``pair`` (which finds no centre line), a source is run with the
model its labels call for: ``centre+edge`` when it labels an edge line too, else ``centre``. Each
image is detected once and every line labelled on it scored: the centre line against the model's
centre line, the edge line against the ``centre+edge`` model's right line. Each line is its own run,
``<source>:centre`` and ``<source>:edge``, so the table gives each its found rate and lateral error.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Callable, Sequence
from pathlib import Path

import cv2
import numpy as np

from lanepilot.base.config import AppConfig

from .detector import Detector
from .linelabels import LineLabel
from .linescoring import LineResult, predict_line, score_line
from .runner import Progress, SourceRun, summarize_frames
from .scoring import DEFAULT_TOLERANCE

__all__ = ["draw_line_result", "line_model", "run_line_sources", "write_line_overlays"]

log = logging.getLogger(__name__)

GREEN = (0, 200, 0)
RED = (0, 0, 255)


def line_model(config: AppConfig, labels: Sequence[LineLabel]) -> str:
    """The lane model a source of single-line labels runs with (see the module's docstring)."""
    if config.lanes.model != "pair":
        return config.lanes.model
    return "centre+edge" if any(label.line == "edge" for label in labels) else "centre"


def _side(model: str, line: str) -> str | None:
    """Which of the detection's lines a labelled line is scored against; None: the model has none."""
    if line == "centre":
        return "centre"
    return "right" if model == "centre+edge" else None


def run_line_sources(
    labels: Sequence[LineLabel],
    config_for: Callable[[str], tuple[str, AppConfig]],
    *,
    tolerance: float = DEFAULT_TOLERANCE,
) -> tuple[list[SourceRun], dict[str, str]]:
    """Detect and score every labelled line, grouped by source and line; also each run's lane model."""
    groups: dict[str, list[LineLabel]] = {}
    for label in labels:
        groups.setdefault(label.source, []).append(label)
    progress = Progress(len({label.image for label in labels}))
    runs: list[SourceRun] = []
    models: dict[str, str] = {}
    for source, group in groups.items():
        camera, config = config_for(source)
        model = line_model(config, group)
        detector = Detector(dataclasses.replace(config, lanes=dataclasses.replace(config.lanes, model=model)))
        log.info("%s: %d labelled lines, lane model %s, camera profile %s", source, len(group), model, camera)
        results: dict[str, list[LineResult]] = {}
        by_image: dict[Path, list[LineLabel]] = {}
        for label in group:
            by_image.setdefault(label.image, []).append(label)
        for image_path, image_labels in by_image.items():
            image = cv2.imread(str(image_path), cv2.IMREAD_COLOR)
            progress.step(source)
            if image is None:
                log.warning("%s: unreadable image, skipped", image_path)
                continue
            detection = detector(image)
            for label in image_labels:
                side = _side(model, label.line)
                predicted, scored = predict_line(label, detection, side)
                score = score_line(label, predicted, scored, tolerance)
                results.setdefault(label.line, []).append(
                    LineResult(label, predicted, scored, score, detection.ms, side, detection))
        for line, frames in results.items():
            name = f"{source}:{line}"
            runs.append(SourceRun(name, camera, frames, summarize_frames(name, frames)))
            models[name] = model
    return runs, models


def draw_line_result(image: np.ndarray, result: LineResult) -> np.ndarray:
    """The frame with the labelled points in green (a bar of the tolerance's width) and the line in red."""
    out = image.copy()
    height, width = out.shape[:2]
    thick = max(2, width // 400)
    detection = result.detection
    line = None if detection is None or result.side is None else detection.line_in_image(result.side)
    if line is not None and detection is not None:
        ys = np.linspace(detection.roi_top_in_image(), height - 1, 24)
        xs = np.array([line.x_at(y) for y in ys])
        keep = np.isfinite(xs) & (np.abs(xs) < 4 * width)
        points = np.round(np.column_stack([xs[keep], ys[keep]])).astype(np.int32)
        cv2.polylines(out, [points], False, RED, thick, cv2.LINE_AA)
    tol = int(round(0.03 * width))
    for x, y in result.label.points:
        centre = (int(round(x)), int(round(y)))
        cv2.circle(out, centre, thick * 2, GREEN, -1, cv2.LINE_AA)
        cv2.line(out, (centre[0] - tol, centre[1]), (centre[0] + tol, centre[1]), GREEN, max(1, thick // 2))
    s = result.score
    text = f"{result.label.line} {s.all_found} err {'-' if s.error_pct is None else f'{s.error_pct:.1f}%'}"
    cv2.putText(out, text, (10, 30), cv2.FONT_HERSHEY_SIMPLEX, max(0.6, width / 1000), (255, 255, 255), 2)
    return out


def write_line_overlays(folder: Path, runs: Sequence[SourceRun]) -> int:
    """An overlay of every labelled line not found, beside the pair failures; returns how many."""
    count = 0
    for run in runs:
        for result in run.frames:
            if not isinstance(result, LineResult) or not result.score.failed:
                continue
            image = cv2.imread(str(result.label.image), cv2.IMREAD_COLOR)
            if image is None:
                continue
            target = folder / run.source.replace(":", "-")
            target.mkdir(parents=True, exist_ok=True)
            cv2.imwrite(str(target / (result.label.image.stem + ".jpg")), draw_line_result(image, result))
            count += 1
    return count
