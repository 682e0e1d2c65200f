"""Scoring, as ``../shared/data/lanes/README.md`` suggests, on one frame and then per source.

A lane counts as found when its predicted x is within ``tolerance`` (3 % of the image width) of the
label at every scored row. A point the label had to extrapolate past the image's edge is not scored:
nobody can see it. A frame is a both-lane detection when both ego lanes are labelled and both found.
The lateral error is ``|predicted lane centre - labelled lane centre|`` at the lower row, in % of the
width, over the frames where both lanes were predicted. Rates come with a 95 % Wilson interval, since
frames of one clip are alike and the sets are small.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .labels import FrameLabel, RowLabel, finite

__all__ = [
    "DEFAULT_TOLERANCE",
    "FrameScore",
    "Prediction",
    "Rate",
    "SourceSummary",
    "score_frame",
    "summarize",
    "wilson",
]

DEFAULT_TOLERANCE = 0.03  # of the image width
_Z95 = 1.959963984540054


@dataclass(frozen=True)
class Rate:
    """k of n, with its 95 % Wilson interval; rate and bounds are None when n is 0."""

    k: int
    n: int
    low: float | None
    high: float | None

    @property
    def rate(self) -> float | None:
        return self.k / self.n if self.n else None

    def as_dict(self) -> dict[str, float | int | None]:
        return {"k": self.k, "n": self.n, "rate": self.rate, "low": self.low, "high": self.high}


def wilson(k: int, n: int, z: float = _Z95) -> Rate:
    """The Wilson score interval of k successes in n trials (z = 1.96: 95 %)."""
    if n <= 0:
        return Rate(k, n, None, None)
    if not 0 <= k <= n:
        raise ValueError(f"need 0 <= k <= n, got k={k}, n={n}")
    p = k / n
    denominator = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denominator
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denominator
    # At k = 0 or k = n the bound is exactly 0 or 1; rounding would put it a hair inside the rate.
    low = 0.0 if k == 0 else max(0.0, centre - half)
    high = 1.0 if k == n else min(1.0, centre + half)
    return Rate(k, n, low, high)


@dataclass(frozen=True)
class Prediction:
    """Predicted x of each lane at each scoring row (image pixels; None: no lane predicted)."""

    x_left: tuple[float | None, ...]
    x_right: tuple[float | None, ...]


@dataclass(frozen=True)
class FrameScore:
    """One frame's outcome. ``found_*`` is None for a side with nothing to score."""

    found_left: bool | None
    found_right: bool | None
    both: bool | None
    all_found: bool | None
    error_pct: float | None

    @property
    def failed(self) -> bool:
        """A frame to show as a failure: some labelled lane was not found."""
        return self.all_found is False


def _scorable(row: RowLabel, side: str, width: int) -> float | None:
    x = getattr(row, f"x_{side}")
    if x is None:
        return None
    if getattr(row, f"{side}_extrapolated") and not 0.0 <= x < width:
        return None
    return float(x)


def _side_found(label: FrameLabel, predicted: Sequence[float | None], side: str, tol_px: float) -> bool | None:
    scored = False
    for row, guess in zip(label.rows, predicted, strict=True):
        truth = _scorable(row, side, label.width)
        if truth is None:
            continue
        scored = True
        if not finite(guess) or abs(guess - truth) > tol_px:  # type: ignore[operator]
            return False
    return True if scored else None


def score_frame(label: FrameLabel, prediction: Prediction, tolerance: float = DEFAULT_TOLERANCE) -> FrameScore:
    """Score one frame's prediction against its label (rows in the label's order)."""
    tol_px = tolerance * label.width
    left = _side_found(label, prediction.x_left, "left", tol_px)
    right = _side_found(label, prediction.x_right, "right", tol_px)
    both = (left is True and right is True) if label.both_labelled else None
    sides = [s for s in (left, right) if s is not None]
    all_found = all(sides) if sides else None
    error = None
    lower = label.rows[0]
    pl, pr = prediction.x_left[0], prediction.x_right[0]
    if finite(lower.lane_center_x) and finite(pl) and finite(pr):
        error = 100.0 * abs(0.5 * (pl + pr) - lower.lane_center_x) / label.width  # type: ignore[operator]
    return FrameScore(found_left=left, found_right=right, both=both, all_found=all_found, error_pct=error)


@dataclass(frozen=True)
class SourceSummary:
    """One source's figures: the table row."""

    source: str
    frames: int
    both: Rate
    all_found: Rate
    left: Rate
    right: Rate
    error_p50: float | None
    error_p90: float | None
    error_max: float | None
    errors: tuple[float, ...]
    ms_per_frame: float | None

    def as_dict(self) -> dict[str, object]:
        return {
            "source": self.source,
            "frames": self.frames,
            "both_lanes": self.both.as_dict(),
            "all_labelled_found": self.all_found.as_dict(),
            "left": self.left.as_dict(),
            "right": self.right.as_dict(),
            "error_pct": {"p50": self.error_p50, "p90": self.error_p90, "max": self.error_max},
            "ms_per_frame": self.ms_per_frame,
        }


def _rate(values: Sequence[bool | None]) -> Rate:
    scored = [v for v in values if v is not None]
    return wilson(sum(scored), len(scored))


def summarize(source: str, scores: Sequence[FrameScore], ms: Sequence[float] = ()) -> SourceSummary:
    """Aggregate one source's frame scores (and per-frame detector times in ms)."""
    errors = np.asarray([s.error_pct for s in scores if s.error_pct is not None], dtype=np.float64)
    have = errors.size > 0
    return SourceSummary(
        source=source,
        frames=len(scores),
        both=_rate([s.both for s in scores]),
        all_found=_rate([s.all_found for s in scores]),
        left=_rate([s.found_left for s in scores]),
        right=_rate([s.found_right for s in scores]),
        error_p50=float(np.percentile(errors, 50)) if have else None,
        error_p90=float(np.percentile(errors, 90)) if have else None,
        error_max=float(errors.max()) if have else None,
        errors=tuple(float(e) for e in errors),
        ms_per_frame=float(np.mean(ms)) if len(ms) else None,
    )
