"""Scoring one labelled line (issue 17): the predicted line's x at each labelled point's row.

A line is found in a frame when, at every scored point, the predicted x lies within ``tolerance``
(3 % of the width) of the label. A point is scored when its row lies in the detector's view, from
the ROI's top row down to the image's bottom: the car steers by those rows, and above them the
detector sees nothing by design (as the pair scorer leaves out points extrapolated past the image).
The lateral error is ``|predicted x - label x|`` at the nearest scored point (the first), in % of
the width, over the frames where a line was predicted. The frame's record in ``results.json`` holds,
per labelled row ``y``, ``x_center`` (predicted) and ``label_x_center`` (the label).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .detector import Detection
from .labels import finite
from .linelabels import LineLabel
from .scoring import DEFAULT_TOLERANCE, FrameScore

__all__ = ["LineResult", "predict_line", "score_line"]


def _scored(label: LineLabel, roi_top_image: float) -> tuple[bool, ...]:
    return tuple(roi_top_image <= y <= label.height - 1 for _, y in label.points)


def score_line(
    label: LineLabel, predicted: Sequence[float | None], scored: Sequence[bool], tolerance: float = DEFAULT_TOLERANCE
) -> FrameScore:
    """One frame's line score; ``found_left``/``right`` and ``both`` are the pair's and stay None."""
    tol_px = tolerance * label.width
    pairs = [(guess, x) for guess, (x, _), keep in zip(predicted, label.points, scored, strict=True) if keep]
    found = None if not pairs else all(finite(g) and abs(g - x) <= tol_px for g, x in pairs)  # type: ignore[operator]
    error = None
    if pairs and finite(pairs[0][0]):
        error = 100.0 * abs(pairs[0][0] - pairs[0][1]) / label.width  # type: ignore[operator]
    return FrameScore(found_left=None, found_right=None, both=None, all_found=found, error_pct=error)


def predict_line(label: LineLabel, detection: Detection, side: str | None) -> tuple[tuple[float | None, ...],
                                                                                     tuple[bool, ...]]:
    """The detection's x of ``side`` (None: the model predicts no such line) at the label's rows, and
    which of the rows are scored."""
    scored = _scored(label, detection.roi_top_in_image())
    if side is None:
        return tuple(None for _ in label.points), scored
    return tuple(detection.x_at(side, y) for _, y in label.points), scored


@dataclass
class LineResult:
    """One frame's labelled line: what was predicted at its rows, its score and the detection."""

    label: LineLabel
    predicted: tuple[float | None, ...]
    scored: tuple[bool, ...]
    score: FrameScore
    ms: float
    side: str | None
    detection: Detection | None = field(default=None, repr=False)

    def record(self, root: Path) -> dict[str, Any]:
        """The frame's record for ``results.json``."""
        try:
            image = str(self.label.image.relative_to(root))
        except ValueError:
            image = str(self.label.image)
        rows = {
            f"{y:g}": {"x_center": None if guess is None else round(guess, 1), "label_x_center": x, "scored": keep}
            for guess, (x, y), keep in zip(self.predicted, self.label.points, self.scored, strict=True)
        }
        s = self.score
        return {
            "image": image,
            "source": self.label.source,
            "label_format": f"{self.label.line}_line",
            "line": self.label.line,
            "rows": rows,
            "found": s.all_found,
            "all_labelled_found": s.all_found,
            "error_pct": None if s.error_pct is None else round(s.error_pct, 3),
            "ms": round(self.ms, 3),
        }
