"""Lane line geometry shared by the hough and tracking stages.

Hough detects segments and averages them into slope/intercept lines (the paper's method), while
tracking filters the same lines in OpenCV's (rho, theta) normal form. Keeping both conversions in one
place means the two stages can never disagree on a convention.

Conventions: image pixels, origin at the top-left, y pointing down. A lane is ``y = slope * x +
intercept``. Its angle is ``degrees(atan2(y2 - y1, x2 - x1))`` with ``x2 >= x1``, so it lies in
(-90, 90]; the normal form is ``x * cos(theta) + y * sin(theta) = rho`` with theta in [0, pi), as
``cv2.HoughLines`` returns it. For a non-vertical line, ``theta = angle + 90 degrees``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    "Line",
    "average_lines",
    "average_segments",
    "rho_theta_through",
    "segment_slopes_intercepts",
]

# A normal closer than this to the x axis means a (near) vertical line, which y = m*x + b cannot hold.
_MIN_SIN_THETA = 1e-9


@dataclass(frozen=True)
class Line:
    """A lane line ``y = slope * x + intercept`` in image pixels (y down)."""

    slope: float
    intercept: float

    def x_at(self, y: float) -> float:
        """x where the line crosses row ``y``; inf for a horizontal line, which crosses no single x."""
        if self.slope == 0.0:
            return math.inf
        return (y - self.intercept) / self.slope

    def y_at(self, x: float) -> float:
        """y of the line at column ``x``."""
        return self.slope * x + self.intercept

    def angle_deg(self) -> float:
        """The lane-convention angle ``degrees(atan2(dy, dx))`` with dx >= 0, in (-90, 90)."""
        return math.degrees(math.atan(self.slope))

    def to_rho_theta(self) -> tuple[float, float]:
        """OpenCV's normal form (rho, theta) with theta in (0, pi); rho may be negative, as in OpenCV."""
        norm = math.hypot(1.0, self.slope)
        theta = math.atan2(1.0, -self.slope)
        return self.intercept / norm, theta

    @classmethod
    def from_rho_theta(cls, rho: float, theta: float) -> Line:
        """The line ``x*cos(theta) + y*sin(theta) = rho``; raises ValueError if it is vertical."""
        sin_t = math.sin(theta)
        if abs(sin_t) < _MIN_SIN_THETA:
            raise ValueError(f"theta={theta!r} is a vertical line, which has no slope/intercept form")
        return cls(-math.cos(theta) / sin_t, rho / sin_t)

    @classmethod
    def through(cls, x1: float, y1: float, x2: float, y2: float) -> Line:
        """The line through two points; raises ValueError if they share an x (a vertical line)."""
        if x2 == x1:
            raise ValueError("points with equal x make a vertical line, which has no slope/intercept form")
        slope = (y2 - y1) / (x2 - x1)
        return cls(slope, y1 - slope * x1)


def rho_theta_through(x1: float, y1: float, x2: float, y2: float) -> tuple[float, float]:
    """(rho, theta), theta in [0, pi), of the line through two distinct points; vertical lines work too."""
    theta = math.atan2(x1 - x2, y2 - y1)
    if theta < 0.0:
        theta += math.pi
    if theta >= math.pi:
        theta -= math.pi
    return x1 * math.cos(theta) + y1 * math.sin(theta), theta


def segment_slopes_intercepts(segments: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-segment slope and intercept of an (N, 4) array of x1, y1, x2, y2, vectorised.

    Vertical segments give an infinite slope and NaN intercept; callers filter by angle first.
    """
    seg = np.asarray(segments, dtype=np.float64).reshape(-1, 4)
    dx = seg[:, 2] - seg[:, 0]
    dy = seg[:, 3] - seg[:, 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        slopes = dy / dx
        intercepts = seg[:, 1] - slopes * seg[:, 0]
    return slopes, intercepts


def average_lines(slopes: np.ndarray, intercepts: np.ndarray, weights: np.ndarray | None = None) -> Line | None:
    """One line whose slope and intercept are the (weighted) means; None when there is nothing to average.

    Averaging slope and intercept separately is the paper's method for merging one side's lines.
    """
    slopes = np.asarray(slopes, dtype=np.float64)
    if slopes.size == 0:
        return None
    intercepts = np.asarray(intercepts, dtype=np.float64)
    if weights is None:
        return Line(float(slopes.mean()), float(intercepts.mean()))
    w = np.asarray(weights, dtype=np.float64)
    total = float(w.sum())
    if total <= 0.0:
        return None
    return Line(float(slopes @ w) / total, float(intercepts @ w) / total)


def average_segments(segments: np.ndarray, weight_by_length: bool = False) -> Line | None:
    """Average an (N, 4) array of non-vertical segments into one Line; None when N is 0."""
    seg = np.asarray(segments, dtype=np.float64).reshape(-1, 4)
    slopes, intercepts = segment_slopes_intercepts(seg)
    weights = None
    if weight_by_length:
        weights = np.hypot(seg[:, 2] - seg[:, 0], seg[:, 3] - seg[:, 1])
    return average_lines(slopes, intercepts, weights)
