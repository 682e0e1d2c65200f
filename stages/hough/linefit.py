"""Settling a voted line on its own pixels: the pixel nearest it in each row, and a weighted fit.

Both the pair's and the centre line's refits run this a few times a frame on a few hundred pixels,
where ``np.polyfit`` and ``np.unique`` cost more in their overhead than in their arithmetic: the fit
is a line's closed-form weighted least squares, and the rows' nearest pixels come from one sort.
"""

from __future__ import annotations

import numpy as np

from ..lanes import Line

__all__ = ["nearest_per_row", "pixels_near", "weighted_line"]


def nearest_per_row(miss: np.ndarray, ys: np.ndarray) -> np.ndarray:
    """Indices of the pixel nearest the model (smallest ``miss``) in each row ``ys``."""
    order = np.lexsort((miss, ys))
    rows = ys[order]
    first = np.empty(rows.size, bool)
    first[:1] = True
    np.not_equal(rows[1:], rows[:-1], out=first[1:])
    return order[first]


def pixels_near(xs: np.ndarray, ys: np.ndarray, line: Line, reach: np.ndarray) -> np.ndarray:
    """Indices of the pixels within ``reach`` (per pixel, at least 1 px) of ``line`` along their rows,
    one per row, the nearest: a horizontal edge crossing the line must not outvote it."""
    miss = np.abs(xs - (ys - line.intercept) / line.slope)
    near = np.flatnonzero(miss <= np.maximum(1.0, reach))
    return near[nearest_per_row(miss[near], ys[near])]


def weighted_line(ys: np.ndarray, xs: np.ndarray, w: np.ndarray) -> tuple[float, float] | None:
    """``(lean, offset)`` of ``x = lean * y + offset`` minimising ``sum((w * residual) ** 2)``, as
    ``np.polyfit(ys, xs, 1, w=w)``; None when the weighted rows do not spread (no lean to fit)."""
    weight = w * w
    total = float(weight.sum())
    if total <= 0.0:
        return None
    y_mean, x_mean = float(weight @ ys) / total, float(weight @ xs) / total
    dy = ys - y_mean
    spread = float(weight @ (dy * dy))
    if spread <= 1e-12 * total:
        return None
    lean = float(weight @ (dy * (xs - x_mean))) / spread
    return lean, x_mean - lean * y_mean
