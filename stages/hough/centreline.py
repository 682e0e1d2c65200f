"""One line down the middle of the road: the ``centre`` lane model's finder (issue 17, ours).

A robot-race track or a line follower's course has no pair of side lines, only one line the car
keeps under itself: solid or dashed, of any colour (the ``contrast`` feature map already finds a band
of any colour). It is found as ``vanishing`` finds a pair, by voting in the parameters a ground line
really has: every feature pixel votes, for every vanishing-point x on the horizon row, for where its
line through that point meets the bottom row; one ``bincount`` fills the (vanishing x, bottom x)
accumulator. A dashed line's dashes all vote for the same cell, so the gaps between them cost nothing,
and clutter that does not point at a vanishing point spreads out.

The line is the accumulator's best cell, each weighed by a Gaussian prior on how far the line lies
from where the car keeps it (``expected_x`` at the row the car steers by; judged at the bottom row,
where lines lie furthest apart): another line beside it (a track's edge) must earn being followed
with far more paint. The line must be steeper than the
shallowest lane the camera's angle bands allow. The voted line is refitted by weighted least squares
to its own pixels, one per row, and with ``centre_lane_model = "curve"`` grown into a curve as a pair's lines
are. Lines are fitted as x(y), so a line straight under the camera (vertical in the image) is no
special case; it is handed on as a ``Line`` of very large slope.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lanepilot.base.schema.hough import HoughParams

from ..lanes import Line
from ..pixels import set_pixels
from .curves import Curve, grow_curve
from .linefit import pixels_near, weighted_line
from .vanishing import curve_rows

__all__ = ["LineVotes", "find_centre", "line_of_xy", "refit", "shaped", "steer_row", "vote_lines"]

# Pixels this close to the horizon (of the horizon-to-bottom span) are left out: their votes swing
# across the bottom row with every pixel of noise.
_NEAR_HORIZON = 0.08
# The prior on the line's place, one sigma as a fraction of the width.
_PLACE_SIGMA = 0.2
# A refit needs this many inlier pixels (one per row) over this share of the rows below the horizon.
_REFIT_MIN_PIXELS = 8
_REFIT_MIN_SPAN = 0.15
# dx/dy of an x(y) fit closer to 0 than this is stored as this: y = m*x + b cannot hold a vertical line.
_MIN_LEAN = 1e-6


@dataclass(frozen=True)
class LineVotes:
    """The accumulator of one feature map and the pixels that filled it."""

    xs: np.ndarray
    ys: np.ndarray
    vps: np.ndarray
    """Vanishing-point x of each accumulator row (on the horizon row)."""
    bottoms: np.ndarray
    """Bottom-row x at the centre of each accumulator column."""
    acc: np.ndarray
    """(vanishing points, bottom bins) votes, each pixel weighing its depth below the horizon."""
    y_h: float
    y_b: float
    width: int
    height: int
    steep: np.ndarray
    """Cells whose line is steep enough to be a lane line seen by this camera."""

    def x_at(self, row: float) -> np.ndarray:
        """x of every cell's line at ``row``, (vanishing points, bins)."""
        share = (row - self.y_h) / (self.y_b - self.y_h)
        return self.vps[:, None] + (self.bottoms[None, :] - self.vps[:, None]) * share

    def line(self, v: int, b: int) -> Line:
        """The straight line of cell (v, b)."""
        vp, xb = float(self.vps[v]), float(self.bottoms[b])
        return line_of_xy((xb - vp) / (self.y_b - self.y_h), vp - (xb - vp) / (self.y_b - self.y_h) * self.y_h)


def line_of_xy(lean: float, offset: float) -> Line:
    """The ``Line`` of ``x = lean * y + offset``; a vertical one gets a tiny lean instead."""
    if abs(lean) < _MIN_LEAN:
        lean = math.copysign(_MIN_LEAN, lean) if lean else _MIN_LEAN
    return Line(1.0 / lean, -offset / lean)


def _shallowest_deg(params: HoughParams) -> float:
    """The shallowest angle off the horizontal a lane line may have: the bands' flattest edge."""
    return max(1.0, min(abs(params.left_band_deg[1]), abs(params.right_band_deg[0])))


def vote_lines(edges: np.ndarray, params: HoughParams) -> LineVotes | None:
    """Fill the (vanishing x, bottom x) accumulator of a binary feature map; None when it is empty."""
    height, width = edges.shape
    y_b = float(height - 1)
    y_h = params.horizon_fraction * (height - 1)
    dy = y_b - y_h
    ys, xs = set_pixels(edges)
    keep = ys > y_h + _NEAR_HORIZON * dy
    ys, xs = ys[keep].astype(np.float64), xs[keep].astype(np.float64)
    if xs.size == 0:
        return None
    step = params.cluster_tolerance * width
    lo, hi = params.vp_range
    vps = np.arange(lo * width, hi * width + 0.5 * step, step)
    x_min, n_bins = -width, int(math.ceil(3 * width / step))
    bottoms = x_min + (np.arange(n_bins) + 0.5) * step
    magnify = dy / (ys - y_h)
    bottom = vps[None, :] + (xs[:, None] - vps[None, :]) * magnify[:, None]
    bins = np.floor((bottom - x_min) / step).astype(np.int64)
    valid = (bins >= 0) & (bins < n_bins)
    flat = (np.arange(vps.size)[None, :] * n_bins + bins)[valid]
    # Near rows weigh more: the line is wide and clear there, and every line crowds the far rows. The
    # pair's orientation test (``orientation``) is not applied: on the dashed carpet track it stopped
    # the car at 3 m where it drives 20 m without, and it changed no count of the labelled frames.
    depth = np.broadcast_to(((ys - y_h) / dy)[:, None], bins.shape)[valid]
    acc = np.bincount(flat, weights=depth, minlength=vps.size * n_bins).reshape(vps.size, n_bins)
    acc[:, 1:-1] += 0.5 * (acc[:, :-2] + acc[:, 2:])  # a bin's neighbours count half: tolerance
    max_lean = dy / math.tan(math.radians(_shallowest_deg(params)))
    steep = np.abs(bottoms[None, :] - vps[:, None]) <= max_lean
    return LineVotes(xs, ys, vps, bottoms, acc, y_h, y_b, width, height, steep)


def refit(votes: LineVotes, line: Line, tol: float) -> Line:
    """Least squares x = a*y + b over the pixels near ``line`` (wide, then narrow), one per row.

    The voted line is only as good as its grid cell; the refit settles it on its own pixels. Too few
    of them, or over too few rows, and the voted line stands.
    """
    xs, ys, y_h, y_b = votes.xs, votes.ys, votes.y_h, votes.y_b
    depth = np.clip((ys - y_h) / (y_b - y_h), 0.0, 1.0)
    for reach in (2.0 * tol, tol):
        near = pixels_near(xs, ys, line, reach * depth)
        if near.size < _REFIT_MIN_PIXELS or np.ptp(ys[near]) < _REFIT_MIN_SPAN * (y_b - y_h):
            return line
        fit = weighted_line(ys[near], xs[near], depth[near])
        if fit is None:
            return line
        line = line_of_xy(*fit)
    return line


def shaped(votes: LineVotes, line: Line, params: HoughParams, roi_top: int | None) -> Line:
    """The refitted line, grown into a curve over its pixels with ``centre_lane_model = "curve"``."""
    tol = params.cluster_tolerance * votes.width
    line = refit(votes, line, tol)
    if params.centre_lane_model != "curve":
        return line
    rows = curve_rows(votes.height, params, roi_top)
    max_bow = params.curve_max_bow * votes.width
    grown = grow_curve(votes.xs, votes.ys, line, rows, votes.y_h, 2.0 * tol, max_bow, 0.5 * max_bow)
    return grown if grown is not None else Curve.of(line, *rows)


def steer_row(height: int, params: HoughParams, roi_top: int | None) -> float:
    """The row the car steers by: the ROI's top row (or, unknown, the curve model's top row)."""
    return curve_rows(height, params, roi_top)[0]


def find_centre(
    edges: np.ndarray, params: HoughParams, roi_top: int | None = None, expected_x: float | None = None
) -> tuple[Line | None, int]:
    """The centre line of a binary feature map and its votes; (None, 0) when none has ``min_support``.

    ``expected_x`` is where, at the steering row, the car keeps the line (default: the image centre).
    """
    votes = vote_lines(edges, params)
    if votes is None:
        return None, 0
    half = 0.5 * votes.width
    expected = half if expected_x is None else float(expected_x)
    # Lines part most at the bottom row, so that is where the prior tells them apart: the expected
    # line there is the one through the horizon's centre and ``expected`` at the steering row.
    magnify = (votes.y_b - votes.y_h) / max(steer_row(votes.height, params, roi_top) - votes.y_h, 1.0)
    bottom = float(np.clip(half + (expected - half) * magnify, -votes.width, 2.0 * votes.width))
    prior = np.exp(-0.5 * ((votes.bottoms[None, :] - bottom) / (_PLACE_SIGMA * votes.width)) ** 2)
    score = np.where(votes.steep, votes.acc * prior, 0.0)
    v, b = np.unravel_index(int(np.argmax(score)), score.shape)
    support = float(votes.acc[v, b])
    if not votes.steep[v, b] or support < max(params.min_support * votes.height, 1e-9):
        return None, 0
    return shaped(votes, votes.line(int(v), int(b)), params, roi_top), int(round(support))
