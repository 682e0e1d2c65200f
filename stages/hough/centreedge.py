"""A Duckietown road: the (dashed) centre line and the solid edge line to its right (issue 17, ours).

The ``centre+edge`` lane model's finder. The car drives in the lane between a centre line on its
left and an edge line on its right, both on the ground, so both pass through one vanishing point on
the horizon: the pair is searched in the accumulator ``centreline.vote_lines`` fills, as
``vanishing`` searches a lane pair. Every pixel of a dashed line votes for its line's cell, so the
dashes add up as a solid line does. The pair is the best-scoring (centre, edge) combination whose
vanishing points agree within ``vp_tolerance`` of the width, whose lines straddle the image centre
at the bottom row (the car is in the lane between them), and whose width there lies in
``lane_width_range``; ``width_prior`` weighs it as for a pair. The stronger line needs
``min_support`` votes, the other a quarter of that (a worn centre line beside a bright edge).

The feature map carries no colour, so which line is which follows from the side: the centre line is
the left one. With no pair, the stronger line alone is reported on its side, as ``single_side``
does for a lane pair.
"""

from __future__ import annotations

import numpy as np

from lanepilot.base.schema.hough import HoughParams

from ..lanes import Line
from .centreline import LineVotes, shaped, steer_row, vote_lines

__all__ = ["find_centre_edge"]

# The weaker line of a pair needs this fraction of min_support (as vanishing's pair search).
_WEAK_SIDE = 0.25
# Cells kept per side before the pair search combines them.
_PEAKS = 64
# Pairs tried, best first, before giving up on a pair.
_PAIRS_TRIED = 5


def _peaks(score: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(score, vanishing index, bin index) of the ``_PEAKS`` best cells."""
    flat = score.ravel()
    k = min(_PEAKS, flat.size)
    keep = np.argpartition(-flat, k - 1)[:k]
    v, b = np.unravel_index(keep, score.shape)
    return flat[keep], v, b


def _side(votes: LineVotes, left: bool) -> np.ndarray:
    """Votes of the cells whose line meets the bottom row on this side of the image centre."""
    side = votes.bottoms < 0.5 * votes.width if left else votes.bottoms > 0.5 * votes.width
    return np.where(votes.steep & side[None, :], votes.acc, 0.0)


def _still_a_lane(centre: Line, edge: Line, votes: LineVotes, params: HoughParams, roi_top: int | None) -> bool:
    """The refitted lines still bound a lane: apart at every row from the steering row down, its
    width at the bottom row in range, the car between them."""
    ys = np.linspace(steer_row(votes.height, params, roi_top), votes.y_b, 5)
    gap = np.array([edge.x_at(y) - centre.x_at(y) for y in ys])
    low, high = params.lane_width_range
    half = 0.5 * votes.width
    return bool(np.all(gap > 0) and low * votes.width <= gap[-1] <= high * votes.width
                and centre.x_at(votes.y_b) < half < edge.x_at(votes.y_b))


def find_centre_edge(
    edges: np.ndarray, params: HoughParams, roi_top: int | None = None
) -> tuple[Line | None, Line | None, int, int]:
    """(centre line, edge line, their votes) of a binary feature map; None for a line not found."""
    votes = vote_lines(edges, params)
    if votes is None:
        return None, None, 0, 0
    width, height = votes.width, votes.height
    min_votes = max(params.min_support * height, 1e-9)
    score_c, score_e = _side(votes, left=True), _side(votes, left=False)
    sc, vc, bc = _peaks(score_c)
    se, ve, be = _peaks(score_e)
    lane = votes.bottoms[be][None, :] - votes.bottoms[bc][:, None]
    # Apart at the steering row too: two lines that cross below the horizon are no lane.
    place = votes.x_at(steer_row(height, params, roi_top))
    apart = place[ve, be][None, :] - place[vc, bc][:, None] > 0
    gap = np.abs(votes.vps[ve][None, :] - votes.vps[vc][:, None])
    step = params.cluster_tolerance * width
    w_lo, w_hi = params.lane_width_range
    ok = (
        (np.maximum(sc[:, None], se[None, :]) >= min_votes)
        & (np.minimum(sc[:, None], se[None, :]) >= _WEAK_SIDE * min_votes)
        & apart
        & (lane >= w_lo * width)
        & (lane <= w_hi * width)
        & (gap <= max(step, params.vp_tolerance * width) + 1e-9)
    )
    if ok.any():
        total = sc[:, None] + se[None, :]
        if params.width_prior > 0:
            mid, half = 0.5 * (w_lo + w_hi) * width, max(0.5 * (w_hi - w_lo) * width, 1e-9)
            total = total * np.exp(-params.width_prior * ((lane - mid) / half) ** 2)
        total = np.where(ok, total, -np.inf)
        fitted: dict[tuple[int, int], Line] = {}

        def fit(v: int, b: int) -> Line:
            """A cell's line, refitted and grown once however many pairs it is tried in."""
            if (v, b) not in fitted:
                fitted[(v, b)] = shaped(votes, votes.line(v, b), params, roi_top)
            return fitted[(v, b)]

        # Best pairs first; the refit moves lines a little, so the lane is checked again after it.
        for flat_index in np.argsort(-total, axis=None)[: min(_PAIRS_TRIED, int(ok.sum()))]:
            i, j = np.unravel_index(int(flat_index), total.shape)
            centre, edge = fit(int(vc[i]), int(bc[i])), fit(int(ve[j]), int(be[j]))
            if _still_a_lane(centre, edge, votes, params, roi_top):
                return centre, edge, int(round(sc[i])), int(round(se[j]))
    best_c, best_e = float(score_c.max()), float(score_e.max())
    if not params.single_side or max(best_c, best_e) < min_votes:
        return None, None, 0, 0
    score = score_c if best_c >= best_e else score_e
    v, b = np.unravel_index(int(np.argmax(score)), score.shape)
    line = shaped(votes, votes.line(int(v), int(b)), params, roi_top)
    support = int(round(float(score[v, b])))
    return (line, None, support, 0) if best_c >= best_e else (None, line, 0, support)
