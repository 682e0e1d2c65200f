"""Lanes that bend: a second-order curve per side, grown from the straight line the pair search chose.

Tight turns seen from a low camera bend within the frame, so a straight line through the near rows
misses the tape further up (and the other way round). A ``Curve`` is a ``Line`` (its chord between
two rows, so every consumer that knows straight lines still gets the right x at those rows) plus how
far its middle bows off that chord. Over ``s = (y - y0) / (y1 - y0)`` in [0, 1]:

    x(y) = (1 - s) * x0 + s * x1 + 4 * bow * s * (1 - s)

which is a quadratic in y, parametrised by three values in pixels at the rows that matter (the ROI's
top row, where the car steers by, and the bottom row) instead of by ill-conditioned coefficients of
y**2. ``grow_curve`` follows one line's pixels band by band from the bottom row up, re-fitting the
curve as it goes so the search window bends with the tape, then fits it robustly (outliers left out)
with a prior on the bow that noise cannot overcome, and a hard bound on it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..lanes import Line
from .linefit import nearest_per_row

__all__ = ["Curve", "fit_curve", "grow_curve"]

# Row bands the search climbs through, bottom to top.
_BANDS = 5
# A curve needs this many pixels, spread over this share of its rows; else the straight line stands.
_MIN_PIXELS = 12
_MIN_SPAN = 0.4
# Pixels further than this many robust sigmas (or the window) from the fit are left out of the last fit.
_TRIM_SIGMAS = 2.5
# Trimmed refits after the growing.
_TRIMS = 1
# Noise of one pixel's position across the line, px: the prior on the bow is weighed against it.
_PIXEL_STD = 1.0


@dataclass(frozen=True)
class Curve(Line):
    """A lane ``x = chord(y) + 4 * bow * s * (1 - s)``, ``s = (y - y0) / (y1 - y0)``; the Line is the chord.

    ``bow`` (px) is the curve's x minus the chord's at the middle row; positive bows to the right.
    Outside [y0, y1] the same quadratic is extrapolated.
    """

    bow: float = 0.0
    y0: float = 0.0
    y1: float = 1.0

    def x_at(self, y: float) -> float:
        chord = super().x_at(y)
        s = (y - self.y0) / (self.y1 - self.y0)
        return chord + 4.0 * self.bow * s * (1.0 - s)

    def xs_at(self, ys: np.ndarray) -> np.ndarray:
        """Vectorised ``x_at``."""
        return _model(np.asarray(ys, dtype=np.float64), *self.params())

    def params(self) -> tuple[float, float, float, float, float]:
        """(x0, x1, bow, y0, y1)."""
        return super().x_at(self.y0), super().x_at(self.y1), self.bow, self.y0, self.y1

    def reframed(self, y0: float, y1: float) -> Curve:
        """The same quadratic, its chord and bow stated between rows ``y0`` and ``y1``."""
        ym = 0.5 * (y0 + y1)
        x0, x1, xm = self.x_at(y0), self.x_at(y1), self.x_at(ym)
        return Curve.from_rows(x0, x1, xm - 0.5 * (x0 + x1), y0, y1)

    @classmethod
    def from_rows(cls, x0: float, x1: float, bow: float, y0: float, y1: float) -> Curve:
        """The curve through x0 at row y0 and x1 at row y1, bowing ``bow`` px off its chord midway."""
        chord = Line.through(x0, y0, x1, y1) if x0 != x1 else Line.through(x0, y0, x1 + 1e-6, y1)
        return cls(chord.slope, chord.intercept, float(bow), float(y0), float(y1))

    @classmethod
    def of(cls, line: Line, y0: float, y1: float) -> Curve:
        """A straight line (or a curve) as a curve between rows y0 and y1."""
        if isinstance(line, Curve):
            return line.reframed(y0, y1)
        return cls(line.slope, line.intercept, 0.0, float(y0), float(y1))


def _model(ys: np.ndarray, x0: float, x1: float, bow: float, y0: float, y1: float) -> np.ndarray:
    s = (ys - y0) * (1.0 / (y1 - y0))
    return x0 + (x1 - x0) * s + (4.0 * bow) * s * (1.0 - s)


@dataclass(frozen=True)
class _Anchor:
    """Where the straight line meets the two rows, and how far (px, one sigma) a curve may leave it there."""

    x: tuple[float, float]
    std: tuple[float, float]


def fit_curve(
    xs: np.ndarray, ys: np.ndarray, weights: np.ndarray, y0: float, y1: float, bow_std: float, max_bow: float
) -> tuple[float, float, float]:
    """Weighted least squares (x0, x1, bow), the bow pulled to 0 with a prior of ``bow_std`` px, bounded.

    The prior is what keeps a few stray pixels, or a line seen only near the car, from bending the
    curve: the bow must be paid for by many pixels along the rows. The bound is the physical one:
    no lane the camera can see bows more than ``max_bow`` px over the span.
    """
    normal, rhs = _normal(xs, ys, weights, y0, y1)
    return _solve(normal, rhs, bow_std, max_bow)


def _normal(xs: np.ndarray, ys: np.ndarray, weights: np.ndarray, y0: float, y1: float) -> tuple[np.ndarray, np.ndarray]:
    """The weighted normal equations of these pixels (the basis keeps them well conditioned: values in [0, 1])."""
    s = (ys - y0) * (1.0 / (y1 - y0))
    a = np.empty((3, ys.size))
    a[1] = s
    a[0] = 1.0 - s
    a[2] = 4.0 * s * a[0]
    aw = a * weights
    return aw @ a.T, aw @ xs


def _solve(
    normal: np.ndarray, rhs: np.ndarray, bow_std: float, max_bow: float, anchor: _Anchor | None = None
) -> tuple[float, float, float]:
    """The curve of the normal equations with its priors: the bow towards 0, the ends towards the line.

    Three unknowns: solved by Cramer's rule in plain floats, far cheaper than a LAPACK call this small.
    """
    (a, b, c), (_, e, f), (_, _, i) = normal.tolist()
    r0, r1, r2 = rhs.tolist()
    i += (_PIXEL_STD / max(bow_std, 1e-9)) ** 2
    if anchor is not None:
        w0 = (_PIXEL_STD / anchor.std[0]) ** 2
        w1 = (_PIXEL_STD / anchor.std[1]) ** 2
        a += w0
        e += w1
        r0 += w0 * anchor.x[0]
        r1 += w1 * anchor.x[1]
    det = a * (e * i - f * f) - b * (b * i - f * c) + c * (b * f - e * c)
    if abs(det) < 1e-12:
        return _chord(a, b, c, e, f, r0, r1, 0.0)
    x0 = (r0 * (e * i - f * f) - b * (r1 * i - f * r2) + c * (r1 * f - e * r2)) / det
    x1 = (a * (r1 * i - f * r2) - r0 * (b * i - f * c) + c * (b * r2 - r1 * c)) / det
    bow = (a * (e * r2 - r1 * f) - b * (b * r2 - r1 * c) + r0 * (b * f - e * c)) / det
    if abs(bow) > max_bow:
        # Re-solve the chord with the bow held at the bound, so the ends stay on the pixels.
        return _chord(a, b, c, e, f, r0, r1, math.copysign(max_bow, bow))
    return x0, x1, bow


def _chord(
    a: float, b: float, c: float, e: float, f: float, r0: float, r1: float, bow: float
) -> tuple[float, float, float]:
    """The normal equations solved for the chord alone, the bow held."""
    r0, r1 = r0 - c * bow, r1 - f * bow
    det = a * e - b * b
    if abs(det) < 1e-12:
        return r0 / max(a, 1e-12), r1 / max(e, 1e-12), bow
    return (r0 * e - b * r1) / det, (a * r1 - b * r0) / det, bow


def _median(values: np.ndarray) -> float:
    """The (upper) median by a sort, far cheaper than ``np.median`` for a few hundred values."""
    return float(np.sort(values)[values.size // 2])


def grow_curve(
    xs: np.ndarray,
    ys: np.ndarray,
    line: Line,
    rows: tuple[float, float],
    horizon: float,
    reach: float,
    max_bow: float,
    bow_std: float,
) -> Curve | None:
    """The curve of one line's pixels between ``rows`` (top, bottom), grown from ``line``.

    None when the pixels are too few or do not earn a bow: the line then stands as it is.
    ``reach`` (px) is how far across the line a pixel may lie at the bottom row; it narrows towards
    the ``horizon`` row as the lane does, with a floor of two pixels. Distances are measured across
    the model (not along a row), so a shallow tape in a turn is followed as well as a steep one.
    ``ys`` must be sorted ascending (as ``np.nonzero`` gives them).
    """
    y0, y1 = rows
    x0, x1 = line.x_at(y0), line.x_at(y1)
    if not (math.isfinite(x0) and math.isfinite(x1)):
        return None
    model = (x0, x1, 0.0)
    lo, hi = np.searchsorted(ys, [y0, y1 + 0.5])
    xs, ys = xs[lo:hi], ys[lo:hi]
    # Only pixels the curve could reach at all: within the bound and a window of the straight line.
    keep = _across(xs, ys, model, y0, y1) <= max_bow + reach
    xs, ys = xs[keep], ys[keep]
    if xs.size < _MIN_PIXELS:
        return None
    depth = np.clip((ys - horizon) / max(y1 - horizon, 1e-9), 0.05, 1.0)
    window = np.maximum(2.0, reach * depth)
    # The curve leaves the line it grew from only as far as its pixels pull it: at the top row, near
    # the vanishing point the line was voted through, that is about a window's width.
    top_depth = max((y0 - horizon) / max(y1 - horizon, 1e-9), 0.0)
    anchor = _Anchor((x0, x1), (max(2.0, reach * top_depth), max(2.0, reach)))
    # Bands from the bottom row up: each is searched around the curve fitted to the bands below it,
    # whose normal equations are summed as the search climbs.
    cuts = np.searchsorted(ys, y1 + 1.0 - (y1 + 1.0 - y0) / _BANDS * np.arange(_BANDS + 1))
    taken: list[np.ndarray] = []
    normal, rhs = np.zeros((3, 3)), np.zeros(3)
    count = 0
    for k in range(_BANDS):
        band = slice(cuts[k + 1], cuts[k])
        miss = _across(xs[band], ys[band], model, y0, y1)
        inside = np.flatnonzero(miss <= window[band])
        if inside.size == 0:
            continue
        # One pixel per row, the nearest: an edge crossing the line must not outvote it.
        inside = inside[nearest_per_row(miss[inside], ys[band][inside])]
        picked = cuts[k + 1] + inside
        taken.append(picked)
        count += picked.size
        n, r = _normal(xs[picked], ys[picked], depth[picked], y0, y1)
        normal += n
        rhs += r
        if count >= _MIN_PIXELS // 2:
            model = _solve(normal, rhs, bow_std, max_bow, anchor)
    if count < _MIN_PIXELS:
        return None
    chosen = np.concatenate(taken)
    if np.ptp(ys[chosen]) < _MIN_SPAN * (y1 - y0):
        return None
    # The last fit leaves out the pixels far off the curve (a crossing edge, glare beside the tape).
    for _ in range(_TRIMS):
        resid = np.abs(xs[chosen] - _model(ys[chosen], *model, y0, y1))
        sigma = 1.4826 * _median(resid) + 0.5
        inliers = chosen[resid <= np.minimum(window[chosen], _TRIM_SIGMAS * sigma)]
        if inliers.size < _MIN_PIXELS:
            return None
        normal, rhs = _normal(xs[inliers], ys[inliers], depth[inliers], y0, y1)
        model = _solve(normal, rhs, bow_std, max_bow, anchor)
    straight = _solve(normal, rhs, 1e-9, 0.0, anchor)
    if not _bends(xs[inliers], ys[inliers], depth[inliers], model, straight, y0, y1):
        return None
    return Curve.from_rows(*model, y0, y1)


def _bends(
    xs: np.ndarray, ys: np.ndarray, w: np.ndarray, curved: tuple[float, float, float],
    straight: tuple[float, float, float], y0: float, y1: float,
) -> bool:
    """Whether the pixels earn the bow: the curve's residuals beat the line's by more than one more
    parameter costs (the Bayesian information criterion), so a straight lane stays straight."""
    def rss(model: tuple[float, float, float]) -> float:
        return float(w @ (xs - _model(ys, *model, y0, y1)) ** 2) + 1e-9

    n = xs.size
    return n * math.log(rss(straight) / rss(curved)) > math.log(n)


def _across(xs: np.ndarray, ys: np.ndarray, model: tuple[float, float, float], y0: float, y1: float) -> np.ndarray:
    """Each pixel's distance from the model across it: the row distance times the cosine of its lean."""
    x0, x1, bow = model
    span = 1.0 / (y1 - y0)
    s = (ys - y0) * span
    dxdy = ((x1 - x0) + (4.0 * bow) * (1.0 - 2.0 * s)) * span
    return np.abs(xs - (x0 + (x1 - x0) * s + (4.0 * bow) * s * (1.0 - s))) / np.sqrt(1.0 + dxdy * dxdy)
