"""Joint lane-pair search: the ``pair`` selection of ``HoughParams`` (ours; the paper averages).

Each in-band line is described by where it crosses two rows: the bottom row and the row halfway
between the horizon and the bottom. Lines of one painted lane cross both rows at nearly the same x,
so a lane is a cluster in that plane; a stray line (a car's edge, a shadow, the next lane's line)
lies elsewhere and is left out instead of being averaged in. Seeds are the longest lines; a seed's
candidate lane is the length-weighted mean of the lines near it and scores their total length. The
chosen pair is the best-scoring left/right combination that passes the sanity checks: lane width at
the bottom row, a shared vanishing point near the horizon row, no crossing below it. All of it is
vectorised over candidates (a few per side), so the cost is a handful of small numpy operations.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lanepilot.base.schema.hough import HoughParams

from ..lanes import Line

__all__ = ["Candidate", "PairResult", "candidates", "pair_lanes", "reference_rows"]


@dataclass(frozen=True)
class Candidate:
    """Candidate lanes of one side: x at the two reference rows, their scores and line counts."""

    x_bottom: np.ndarray
    x_mid: np.ndarray
    support: np.ndarray
    count: np.ndarray


@dataclass(frozen=True)
class PairResult:
    """The chosen lanes (None for a side not reported) and how many lines support each."""

    left: Line | None
    right: Line | None
    n_left: int
    n_right: int


def reference_rows(height: int, params: HoughParams) -> tuple[float, float, float]:
    """(bottom, middle, horizon) rows used to describe and check lines in a frame this tall."""
    bottom = float(height - 1)
    horizon = params.horizon_fraction * (height - 1)
    return bottom, 0.5 * (horizon + bottom), horizon


def candidates(x_bottom: np.ndarray, x_mid: np.ndarray, weight: np.ndarray, tol: float, k: int) -> Candidate:
    """Up to ``k`` candidate lanes from lines given by their x at the two rows, with weights (lengths)."""
    if x_bottom.size == 0:
        empty = np.empty(0)
        return Candidate(empty, empty, empty, empty)
    seeds = np.argsort(-weight, kind="stable")[:k]
    near = (np.abs(x_bottom[None, :] - x_bottom[seeds, None]) <= tol) & (
        np.abs(x_mid[None, :] - x_mid[seeds, None]) <= tol
    )
    w = near * weight[None, :]
    support = w.sum(axis=1)
    return Candidate(
        x_bottom=(w @ x_bottom) / support,
        x_mid=(w @ x_mid) / support,
        support=support,
        count=near.sum(axis=1),
    )


def _line(x_bottom: float, x_mid: float, rows: tuple[float, float, float]) -> Line | None:
    if x_bottom == x_mid:
        return None
    return Line.through(x_bottom, rows[0], x_mid, rows[1])


def pair_lanes(
    segments: np.ndarray,
    weights: np.ndarray,
    left_mask: np.ndarray,
    right_mask: np.ndarray,
    shape: tuple[int, int],
    params: HoughParams,
) -> PairResult:
    """Choose one lane per side from (N, 4) lines already split into sides by angle."""
    height, width = shape
    rows = reference_rows(height, params)
    seg = np.asarray(segments, dtype=np.float64).reshape(-1, 4)
    dx = seg[:, 2] - seg[:, 0]
    dy = seg[:, 3] - seg[:, 1]
    usable = dy != 0
    with np.errstate(divide="ignore", invalid="ignore"):
        inverse = dx / dy  # x change per row: finite for every in-band (non-horizontal) line
    x_bottom = seg[:, 0] + inverse * (rows[0] - seg[:, 1])
    x_mid = seg[:, 0] + inverse * (rows[1] - seg[:, 1])
    tol = params.cluster_tolerance * width
    min_support = params.min_support * height
    sides = []
    for mask in (left_mask & usable, right_mask & usable):
        cand = candidates(x_bottom[mask], x_mid[mask], weights[mask], tol, params.max_candidates)
        keep = cand.support >= max(min_support, 1e-9)
        sides.append(Candidate(cand.x_bottom[keep], cand.x_mid[keep], cand.support[keep], cand.count[keep]))
    left, right = sides
    if left.support.size and right.support.size:
        # Every left/right combination at once: (K_left, K_right) matrices.
        low, high = params.lane_width_range
        lane_width = right.x_bottom[None, :] - left.x_bottom[:, None]
        mid_width = right.x_mid[None, :] - left.x_mid[:, None]
        reach = (rows[2] - rows[0]) / (rows[1] - rows[0])
        left_h = left.x_bottom + (left.x_mid - left.x_bottom) * reach
        right_h = right.x_bottom + (right.x_mid - right.x_bottom) * reach
        valid = (
            (lane_width >= low * width)
            & (lane_width <= high * width)
            & (mid_width > 0)
            & (np.abs(right_h[None, :] - left_h[:, None]) <= params.vp_tolerance * width)
        )
        if params.straddle:
            valid &= (left.x_bottom[:, None] < 0.5 * width) & (right.x_bottom[None, :] > 0.5 * width)
        if valid.any():
            score = np.where(valid, left.support[:, None] + right.support[None, :], -np.inf)
            i, j = np.unravel_index(int(np.argmax(score)), score.shape)
            return PairResult(
                left=_line(float(left.x_bottom[i]), float(left.x_mid[i]), rows),
                right=_line(float(right.x_bottom[j]), float(right.x_mid[j]), rows),
                n_left=int(left.count[i]),
                n_right=int(right.count[j]),
            )
    if not params.single_side:
        return PairResult(None, None, 0, 0)
    best_left = float(left.support.max()) if left.support.size else 0.0
    best_right = float(right.support.max()) if right.support.size else 0.0
    if best_left == 0.0 and best_right == 0.0:
        return PairResult(None, None, 0, 0)
    if best_left >= best_right:
        i = int(np.argmax(left.support))
        return PairResult(_line(float(left.x_bottom[i]), float(left.x_mid[i]), rows), None, int(left.count[i]), 0)
    j = int(np.argmax(right.support))
    return PairResult(None, _line(float(right.x_bottom[j]), float(right.x_mid[j]), rows), 0, int(right.count[j]))
