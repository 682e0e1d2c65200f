"""Lane-pair voting through a shared vanishing point: the ``vp`` selection of ``HoughParams`` (ours).

A Hough transform in the parameters a lane pair really has. Both ego lanes of a straight road pass
through one vanishing point on the horizon row; given that point's x, a lane is fixed by where it
meets the bottom row. So every feature pixel votes, for every vanishing-point x on a grid, for the
bottom-row x of the line through it and that point: a (vanishing x, bottom x) accumulator, filled by
one ``bincount``. Sparse evidence (Botts' dots, worn dashes) that ``HoughLinesP`` cannot join into
segments still adds up here, and clutter that does not point at the vanishing point spreads out.

The pair is the best left and right peak whose vanishing points agree (within ``vp_tolerance``), whose
lines lie in their angle bands and whose width at the bottom row is a lane's (``lane_width_range``,
optionally weighed by a width prior, and ``straddle``: the lane under the camera). The stronger line
needs ``min_support`` votes, the weaker a quarter of it: a faded line beside a clear one, pinned down
by the shared vanishing point and the width. Each chosen line is then refitted by weighted least
squares to the pixels near it, one per row (outliers left out), so a lane need not pass exactly
through the grid point, and the checks are made again on the refitted pair. Everything is vectorised
over pixels and grid cells.
"""

from __future__ import annotations

import math

import numpy as np

from lanepilot.base.schema.hough import HoughParams

from ..lanes import Line
from ..pixels import set_pixels
from .curves import Curve, grow_curve
from .linefit import pixels_near, weighted_line
from .orientation import vote_weights
from .pairing import PairResult

__all__ = ["vote_pair"]

# Pixels this close to the horizon (a fraction of the horizon-to-bottom span) are left out: their
# votes swing across the bottom row with every pixel of noise.
_NEAR_HORIZON = 0.08
# The weaker line of a pair needs this fraction of min_support.
_WEAK_SIDE = 0.25
# Pairs tried, best first, before giving up on a pair.
_PAIRS_TRIED = 5
# Peaks kept per side and vanishing point before the pair search.
_PEAKS = 4
# Peaks per side, over all vanishing points, that the pair search combines.
_PAIR_PEAKS = 64
# A vp_tolerance above this (of the width) lets a pair's lines point at different vanishing points.
_SHARED_VP = 0.1
# A refit needs this many inlier pixels spread over this share of the rows below the horizon.
_REFIT_MIN_PIXELS = 8
_REFIT_MIN_SPAN = 0.15


def _band_limits(band: tuple[float, float], dy: float) -> tuple[float, float]:
    """The range of |bottom x - vanishing x| that puts a line's angle inside a band (of either sign)."""
    lo, hi = sorted((abs(band[0]), abs(band[1])))
    far = dy / math.tan(math.radians(max(lo, 1e-3)))
    near = dy / math.tan(math.radians(min(hi, 89.999)))
    return near, far


def _refit(xs: np.ndarray, ys: np.ndarray, line: Line, y_h: float, y_b: float, tol: float) -> tuple[Line, bool]:
    """Least squares x = a*y + b over the pixels near ``line``, twice (wide, then narrow); outliers out.

    The voted line is only as good as its grid cell; the refit lets it settle on its own pixels.
    Too few of them, or too few rows, and the voted line stands: the flag says whether its own
    pixels pinned it down (False: the voted line, unsupported).
    """
    depth = np.clip((ys - y_h) / (y_b - y_h), 0.0, 1.0)
    pinned = False
    for reach in (2.0 * tol, tol):
        near = pixels_near(xs, ys, line, reach * depth)
        if near.size < _REFIT_MIN_PIXELS or np.ptp(ys[near]) < _REFIT_MIN_SPAN * (y_b - y_h):
            return line, pinned
        # Near rows weigh more: they are where the car is, and where a curve bends a straight line least.
        fit = weighted_line(ys[near], xs[near], depth[near])
        if fit is None or fit[0] == 0.0:
            return line, pinned
        a, b = fit
        line, pinned = Line(1.0 / a, -b / a), True
    return line, pinned


def _strongest(score: np.ndarray, x: np.ndarray, vp: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The ``_PAIR_PEAKS`` best-scoring peaks of one side (all of them when there are fewer)."""
    if score.size <= _PAIR_PEAKS:
        return score, x, vp
    keep = np.argpartition(-score, _PAIR_PEAKS - 1)[:_PAIR_PEAKS]
    return score[keep], x[keep], vp[keep]


def _gap_limits(step: float, width: int, params: HoughParams) -> tuple[float, float]:
    """How far right (positive) or left of the left line the right line may cross the horizon row."""
    return -max(step, params.vp_tolerance * width), params.vp_tolerance * width


def _in_band(line: Line, band: tuple[float, float]) -> bool:
    """A refitted line still in its side's angle band. The refit settles on the line's own pixels: a
    light's streak in a glossy floor, vertical in the image, is voted for at the band's steep edge
    and settles outside it."""
    low, high = band
    return low <= line.angle_deg() <= high


def _still_a_pair(
    left: Line, right: Line, width: int, y_h: float, y_b: float, step: float, params: HoughParams, y_top: float
) -> bool:
    """The width, straddle and shared-vanishing-point checks, on refitted lines, and the two lines
    apart at the ROI's top row ``y_top``.

    The refit lets each line settle on its own pixels; one that slid onto a car's edge or a kerb no
    longer meets its partner near the horizon, and the pair is not a lane any more. Two grid steps of
    slack: a line of sparse dots is refitted with a shakier slope, which swings it at the horizon.
    """
    if not (_in_band(left, params.left_band_deg) and _in_band(right, params.right_band_deg)):
        return False
    xl, xr = left.x_at(y_b), right.x_at(y_b)
    lane = xr - xl
    if not (math.isfinite(lane) and params.lane_width_range[0] * width <= lane <= params.lane_width_range[1] * width):
        return False
    low, high = _gap_limits(step, width, params)
    gap = right.x_at(y_h) - left.x_at(y_h)
    if not (math.isfinite(gap) and low - 2 * step <= gap <= high + 2 * step):
        return False
    # A loose vp_tolerance lets the lines meet below the horizon; lanes that cross inside the ROI,
    # in front of the car, are not a lane (a flat line across the frame taken for one side). With a
    # shared vanishing point the gap above bounds that already, and a road camera's ROI may reach up
    # to where its lanes meet.
    if params.vp_tolerance > _SHARED_VP and not right.x_at(y_top) - left.x_at(y_top) > 0:
        return False
    return not params.straddle or (xl < 0.5 * width < xr)


def curve_rows(height: int, params: HoughParams, roi_top: int | None) -> tuple[float, float]:
    """The rows a curve spans: the ROI's top row (or, unknown, just below the horizon) to the bottom row."""
    y_b = float(height - 1)
    y_h = params.horizon_fraction * (height - 1)
    top = float(roi_top) if roi_top is not None else y_h + _NEAR_HORIZON * (y_b - y_h)
    return min(max(top, y_h + 1.0), y_b - 2.0), y_b


def _curved(
    xs: np.ndarray, ys: np.ndarray, line: Line | None, rows: tuple[float, float], y_h: float, tol: float,
    width: int, params: HoughParams,
) -> Line | None:
    """``line`` grown into a curve over its pixels (``curve_max_bow`` > 0), or the line itself."""
    if line is None or params.lane_model != "curve":
        return line
    max_bow = params.curve_max_bow * width
    grown = grow_curve(xs, ys, line, rows, y_h, 2.0 * tol, max_bow, 0.5 * max_bow)
    return grown if grown is not None else Curve.of(line, *rows)


def _curves_a_pair(left: Line, right: Line, rows: tuple[float, float], width: int, params: HoughParams) -> bool:
    """The grown pair is still a lane: its width at the bottom row in range, and apart at every row."""
    ys = np.linspace(rows[0], rows[1], 5)
    gap = np.array([right.x_at(y) - left.x_at(y) for y in ys])
    lane = gap[-1]
    low, high = params.lane_width_range
    return bool(np.all(gap > 0) and low * width <= lane <= high * width)


def vote_pair(edges: np.ndarray, params: HoughParams, roi_top: int | None = None) -> PairResult:
    """The ego-lane pair of a binary feature map by vanishing-point voting (None for a side not found).

    With ``lane_model = "curve"`` the lanes are ``Curve``s between ``roi_top`` and the bottom row.
    """
    height, width = edges.shape
    y_b = float(height - 1)
    y_h = params.horizon_fraction * (height - 1)
    dy = y_b - y_h
    ys, xs = set_pixels(edges)
    keep = ys > y_h + _NEAR_HORIZON * dy
    ys, xs = ys[keep].astype(np.float64), xs[keep].astype(np.float64)
    empty = PairResult(None, None, 0, 0)
    if xs.size == 0:
        return empty
    step = params.cluster_tolerance * width
    lo, hi = params.vp_range
    vps = np.arange(lo * width, hi * width + 0.5 * step, step)
    x_min, n_bins = -width, int(math.ceil(3 * width / step))
    centres = x_min + (np.arange(n_bins) + 0.5) * step

    # Votes: (pixels, vanishing points) -> bottom-row bin; out-of-range votes dropped.
    magnify = dy / (ys - y_h)
    bottom = vps[None, :] + (xs[:, None] - vps[None, :]) * magnify[:, None]
    bins = np.floor((bottom - x_min) / step).astype(np.int64)
    valid = (bins >= 0) & (bins < n_bins)
    flat = (np.arange(vps.size)[None, :] * n_bins + bins)[valid]
    # A pixel's vote weighs its depth below the horizon, and nothing for a line across its own
    # direction (``orientation``): a glare spot's streak or a patch of grain is no lane.
    depth = vote_weights(edges, xs, ys, vps, y_h, dy, params.orientation_tolerance_deg)[valid]
    acc = np.bincount(flat, weights=depth, minlength=vps.size * n_bins).reshape(vps.size, n_bins)
    acc[:, 1:-1] += 0.5 * (acc[:, :-2] + acc[:, 2:])  # a bin's neighbours count half: tolerance

    offset = centres[None, :] - vps[:, None]
    near_l, far_l = _band_limits(params.left_band_deg, dy)
    near_r, far_r = _band_limits(params.right_band_deg, dy)
    left_ok = (offset < 0) & (-offset >= near_l) & (-offset <= far_l)
    right_ok = (offset > 0) & (offset >= near_r) & (offset <= far_r)
    min_votes = params.min_support * height
    score_l = np.where(left_ok, acc, 0.0)
    score_r = np.where(right_ok, acc, 0.0)

    # Top peaks per side and vanishing point, then every left/right combination of them whose
    # vanishing points agree: the right line may meet the horizon row up to vp_tolerance of the width
    # right of the left line (a horizon set a little low), or as far left of it, and at least one grid
    # step (a curve turns the two lines' tangents either way).
    k = min(_PEAKS, n_bins)
    top_l = np.argpartition(-score_l, k - 1, axis=1)[:, :k]
    top_r = np.argpartition(-score_r, k - 1, axis=1)[:, :k]
    sl = np.take_along_axis(score_l, top_l, axis=1).ravel()
    sr = np.take_along_axis(score_r, top_r, axis=1).ravel()
    xl, xr = centres[top_l].ravel(), centres[top_r].ravel()
    hl, hr = np.repeat(vps, k), np.repeat(vps, k)
    # Only the strongest peaks of each side go into the pair matrix, so a wide vanishing-point range
    # (curves) costs linearly, not quadratically, in grid points.
    sl, xl, hl = _strongest(sl, xl, hl)
    sr, xr, hr = _strongest(sr, xr, hr)
    lane_width = xr[None, :] - xl[:, None]
    gap = hr[None, :] - hl[:, None]
    w_lo, w_hi = params.lane_width_range
    gap_lo, gap_hi = _gap_limits(step, width, params)
    # The stronger line must have min_support; the other only a fraction of it, since the vanishing
    # point and the width already pin it down (a faded line beside a clear one).
    strong = np.maximum(sl[:, None], sr[None, :]) >= max(min_votes, 1e-9)
    weak = np.minimum(sl[:, None], sr[None, :]) >= max(_WEAK_SIDE * min_votes, 1e-9)
    ok = (
        strong
        & weak
        & (lane_width >= w_lo * width)
        & (lane_width <= w_hi * width)
        & (gap >= gap_lo - 1e-9)
        & (gap <= gap_hi + 1e-9)
    )
    if params.straddle:
        ok &= (xl[:, None] < 0.5 * width) & (xr[None, :] > 0.5 * width)
    tol = params.cluster_tolerance * width
    rows = curve_rows(height, params, roi_top)

    def line_to(vp: float, xb: float) -> tuple[Line, bool]:
        return _refit(xs, ys, Line.through(vp, y_h, xb, y_b), y_h, y_b, tol)

    loose_vp = params.vp_tolerance > _SHARED_VP
    if ok.any():
        total = sl[:, None] + sr[None, :]
        if params.width_prior > 0:
            # A lane's width varies little for one camera: pairs far from the middle of the range
            # must earn it with more votes (a Gaussian prior, the range's half-width as its scale).
            mid, half = 0.5 * (w_lo + w_hi) * width, max(0.5 * (w_hi - w_lo) * width, 1e-9)
            total = total * np.exp(-params.width_prior * ((lane_width - mid) / half) ** 2)
        total = np.where(ok, total, -np.inf)
        # Best pairs first; the refit moves lines a little, so the checks are made again after it.
        for flat_index in np.argsort(-total, axis=None)[: min(_PAIRS_TRIED, int(ok.sum()))]:
            i, j = np.unravel_index(int(flat_index), total.shape)
            left, left_pinned = line_to(float(hl[i]), float(xl[i]))
            right, right_pinned = line_to(float(hr[j]), float(xr[j]))
            # A side under min_support is only a partner, pinned down by the shared vanishing point;
            # where the camera lets the two lines point at different ones (curves seen from low down),
            # its own pixels must pin it. A stub where a tape ends at the ROI's top, extrapolated to
            # the bottom row, is not a lane.
            weak_unpinned = loose_vp and (
                (not left_pinned and sl[i] < min_votes and sl[i] < sr[j])
                or (not right_pinned and sr[j] < min_votes and sr[j] <= sl[i])
            )
            if not weak_unpinned and _still_a_pair(left, right, width, y_h, y_b, step, params, rows[0]):
                bent_l = _curved(xs, ys, left, rows, y_h, tol, width, params)
                bent_r = _curved(xs, ys, right, rows, y_h, tol, width, params)
                if bent_l is not None and bent_r is not None and _curves_a_pair(bent_l, bent_r, rows, width, params):
                    left, right = bent_l, bent_r
                elif params.lane_model == "curve":
                    left, right = Curve.of(left, *rows), Curve.of(right, *rows)
                return PairResult(left=left, right=right, n_left=int(round(sl[i])), n_right=int(round(sr[j])))
    if not params.single_side:
        return empty
    best_l, best_r = float(score_l.max()), float(score_r.max())
    if max(best_l, best_r) < max(min_votes, 1e-9):
        return empty
    side_score = score_l if best_l >= best_r else score_r
    v, b = np.unravel_index(int(np.argmax(side_score)), side_score.shape)
    refitted = line_to(float(vps[v]), float(centres[b]))[0]
    if not _in_band(refitted, params.left_band_deg if best_l >= best_r else params.right_band_deg):
        return empty
    line = _curved(xs, ys, refitted, rows, y_h, tol, width, params)
    votes = int(round(side_score[v, b]))
    return PairResult(line, None, votes, 0) if best_l >= best_r else PairResult(None, line, 0, votes)
