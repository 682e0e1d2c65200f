"""Hough core: edge map -> one left and one right lane, the paper's method (and our pair search).

Hough finds lines (HoughLinesP segments by default, or HoughLines' (rho, theta)); each is classified
by its angle into the paper's left and right bands, and each side's slopes and intercepts are averaged
into one lane. Pure and vectorised: numpy in, dataclasses out, no per-segment Python loop.

Angle convention: ``a = degrees(atan2(y2 - y1, x2 - x1))`` in image coordinates (y down) with the
segment ordered so that x2 >= x1. Left lanes rise to the right, so a is negative: [-50, -25]. Right
lanes have a in [25, 55]. HoughLines' theta is the normal's angle, theta = a + 90 degrees, which puts
the same bands at theta in [40, 65] and [115, 145]; ``theta_band_deg`` derives them, nothing restates
them.

``selection = "pair"`` (ours, see ``pairing``) replaces the per-side averaging by a joint search for
the lane pair; the angle bands still decide which side a line may belong to.

The lane model (``[lanes] model``, issue 17) picks what is looked for: ``pair`` is all of the above;
``centre`` one line near the image centre, ``centre+edge`` a centre line and the edge line to its
right (``linemodels`` says what each reports).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Literal

import cv2
import numpy as np

from lanepilot.base.schema.hough import HoughParams

from ..lanes import Line, average_lines, segment_slopes_intercepts
from .curves import Curve
from .linemodels import one_line_lanes
from .pairing import pair_lanes
from .vanishing import vote_pair

__all__ = [
    "HoughParams",
    "LaneDetection",
    "Side",
    "classify",
    "classify_angles",
    "detect_lanes",
    "lanes_from_rho_theta",
    "lanes_from_segments",
    "segment_angle_deg",
    "segment_angles_deg",
    "theta_band_deg",
]

log = logging.getLogger(__name__)

Side = Literal["left", "right"]

# HoughLines' theta is float32 (about 4e-6 degrees of noise); rounding keeps a line that sits exactly
# on a band edge, such as theta = 40 degrees, inside the band.
_THETA_DECIMALS = 4
# Chords a curved lane is drawn with in the debug segments.
_CURVE_PIECES = 6


@dataclass(frozen=True)
class LaneDetection:
    """One frame's lanes: the averaged left and right lines and how many lines fed each.

    ``segments`` (int32, (N, 4): x1, y1, x2, y2) holds every Hough line for debug views. For the
    standard transform each (rho, theta) line becomes two points far outside the frame, which
    ``cv2.line`` clips.
    """

    left: Line | None
    right: Line | None
    n_segments: int
    n_left: int
    n_right: int
    segments: np.ndarray = field(repr=False)
    centre: Line | None = None
    """The centre line (the ``centre`` and ``centre+edge`` lane models); None with ``pair``."""
    n_centre: int = 0


def theta_band_deg(angle_band_deg: tuple[float, float]) -> tuple[float, float]:
    """The HoughLines theta band (normal angle, degrees) of a lane-angle band: theta = a + 90."""
    return angle_band_deg[0] + 90.0, angle_band_deg[1] + 90.0


def segment_angle_deg(x1: float, y1: float, x2: float, y2: float) -> float:
    """The lane-convention angle of one segment, in (-90, 90]; the endpoints may come in either order."""
    if x2 < x1:
        x1, y1, x2, y2 = x2, y2, x1, y1
    if x2 == x1:
        return 90.0
    return math.degrees(math.atan2(y2 - y1, x2 - x1))


def segment_angles_deg(segments: np.ndarray) -> np.ndarray:
    """Vectorised ``segment_angle_deg`` over an (N, 4) array."""
    seg = np.asarray(segments, dtype=np.float64).reshape(-1, 4)
    dx = seg[:, 2] - seg[:, 0]
    dy = seg[:, 3] - seg[:, 1]
    flip = dx < 0
    dx = np.where(flip, -dx, dx)
    dy = np.where(flip, -dy, dy)
    return np.where(dx == 0, 90.0, np.degrees(np.arctan2(dy, dx)))


def classify(angle_deg: float, params: HoughParams) -> Side | None:
    """ "left", "right" or None for one angle; both bands include their edges."""
    low, high = params.left_band_deg
    if low <= angle_deg <= high:
        return "left"
    low, high = params.right_band_deg
    if low <= angle_deg <= high:
        return "right"
    return None


def classify_angles(angles_deg: np.ndarray, params: HoughParams) -> tuple[np.ndarray, np.ndarray]:
    """Vectorised ``classify``: boolean masks (left, right)."""
    a = np.asarray(angles_deg, dtype=np.float64)
    left = (a >= params.left_band_deg[0]) & (a <= params.left_band_deg[1])
    right = (a >= params.right_band_deg[0]) & (a <= params.right_band_deg[1])
    return left, right


def lanes_from_segments(
    segments: np.ndarray, params: HoughParams, shape: tuple[int, int] | None = None
) -> LaneDetection:
    """Classify (N, 4) segments by angle, then average each side (the paper) or search a pair (ours).

    The pair search needs the frame's ``shape`` (height, width); averaging does not.
    """
    segments = np.asarray(segments).reshape(-1, 4).astype(np.int32, copy=False)
    left_mask, right_mask = classify_angles(segment_angles_deg(segments), params)
    if params.selection == "pair":
        if shape is None:
            raise ValueError("the pair selection needs the frame shape")
        lengths = np.hypot(segments[:, 2] - segments[:, 0], segments[:, 3] - segments[:, 1])
        return _paired(segments, lengths, left_mask, right_mask, shape, params)
    slopes, intercepts = segment_slopes_intercepts(segments)
    weights = None
    if params.weight_by_length:
        weights = np.hypot(segments[:, 2] - segments[:, 0], segments[:, 3] - segments[:, 1])
    return LaneDetection(
        left=_average(slopes, intercepts, weights, left_mask),
        right=_average(slopes, intercepts, weights, right_mask),
        n_segments=len(segments),
        n_left=int(left_mask.sum()),
        n_right=int(right_mask.sum()),
        segments=segments,
    )


def lanes_from_rho_theta(lines: np.ndarray, shape: tuple[int, int], params: HoughParams) -> LaneDetection:
    """Classify (N, 2) (rho, theta) lines of a frame of ``shape`` and average each side.

    Infinite lines have no length to weight by, so they are averaged equally, as in the paper. The
    pair search weighs each line by its accumulator votes when ``lines`` is (N, 3) rho, theta, votes
    (``cv2.HoughLinesWithAccumulator``), else equally.
    """
    lines = np.asarray(lines, dtype=np.float64)
    columns = 3 if lines.ndim >= 2 and lines.shape[-1] == 3 else 2
    lines = lines.reshape(-1, columns)
    rho, theta = lines[:, 0], lines[:, 1]
    angles = np.round(np.degrees(theta), _THETA_DECIMALS) - 90.0
    left_mask, right_mask = classify_angles(angles, params)
    sin_t, cos_t = np.sin(theta), np.cos(theta)
    reach = float(shape[0] + shape[1])
    x0, y0 = rho * cos_t, rho * sin_t
    segments = np.stack(
        [x0 - reach * sin_t, y0 + reach * cos_t, x0 + reach * sin_t, y0 - reach * cos_t], axis=1
    ).astype(np.int32)
    if params.selection == "pair":
        votes = lines[:, 2] if columns == 3 else np.ones(len(lines))
        return _paired(segments, votes, left_mask, right_mask, shape, params)
    with np.errstate(divide="ignore", invalid="ignore"):
        slopes = -cos_t / sin_t
        intercepts = rho / sin_t
    return LaneDetection(
        left=_average(slopes, intercepts, None, left_mask),
        right=_average(slopes, intercepts, None, right_mask),
        n_segments=len(lines),
        n_left=int(left_mask.sum()),
        n_right=int(right_mask.sum()),
        segments=segments,
    )


def _paired(
    segments: np.ndarray,
    weights: np.ndarray,
    left_mask: np.ndarray,
    right_mask: np.ndarray,
    shape: tuple[int, int],
    params: HoughParams,
) -> LaneDetection:
    pair = pair_lanes(segments, weights, left_mask, right_mask, (int(shape[0]), int(shape[1])), params)
    return LaneDetection(
        left=pair.left,
        right=pair.right,
        n_segments=len(segments),
        n_left=pair.n_left,
        n_right=pair.n_right,
        segments=segments,
    )


def _voted(edges: np.ndarray, params: HoughParams, roi_top: int | None) -> LaneDetection:
    """The ``vp`` selection: no Hough segments; the chosen lines are the debug segments."""
    pair = vote_pair(edges, params, roi_top)
    segments = _drawn((pair.left, pair.right), edges.shape[0], params)
    return LaneDetection(
        left=pair.left,
        right=pair.right,
        n_segments=len(segments),
        n_left=pair.n_left,
        n_right=pair.n_right,
        segments=segments,
    )


def _drawn(lines: tuple[Line | None, ...], height: int, params: HoughParams) -> np.ndarray:
    """The chosen lines as debug segments: a straight line from the horizon down, a curve as chords."""
    top = params.horizon_fraction * (height - 1)
    drawn: list[list[float]] = []
    for line in lines:
        if line is None or line.slope == 0.0:
            continue
        if isinstance(line, Curve):
            # A curve is drawn as a few chords over its own rows.
            ys = np.linspace(line.y0, height - 1, _CURVE_PIECES + 1)
            xs = line.xs_at(ys)
            drawn += [[xs[k], ys[k], xs[k + 1], ys[k + 1]] for k in range(_CURVE_PIECES)]
        else:
            drawn.append([line.x_at(top), top, line.x_at(height - 1), height - 1])
    segments = np.asarray(drawn, dtype=np.float64).reshape(-1, 4)
    return np.clip(np.nan_to_num(segments), -1e6, 1e6).astype(np.int32)


def _one_line_models(
    edges: np.ndarray, params: HoughParams, roi_top: int | None, model: str, expected_x: float | None
) -> LaneDetection:
    """The ``centre`` and ``centre+edge`` lane models (``linemodels``); the lines are the debug segments."""
    found = one_line_lanes(edges, params, roi_top, model, expected_x)
    segments = _drawn(found.drawn(), edges.shape[0], params)
    return LaneDetection(left=found.left, right=found.right, n_segments=len(segments), n_left=found.n_left,
                         n_right=found.n_right, segments=segments, centre=found.centre, n_centre=found.n_centre)


def _average(slopes: np.ndarray, intercepts: np.ndarray, weights: np.ndarray | None, mask: np.ndarray) -> Line | None:
    if not mask.any():
        return None
    return average_lines(slopes[mask], intercepts[mask], None if weights is None else weights[mask])


def detect_lanes(
    edges: np.ndarray,
    params: HoughParams | None = None,
    roi_top: int | None = None,
    model: str = "pair",
    expected_x: float | None = None,
) -> LaneDetection:
    """Hough on a uint8 edge map, then one averaged lane per side (None for a side with no line).

    ``roi_top`` (the first row preprocess kept) is where curves (``curve_max_bow``) start their chord.
    ``model`` is the lane model; with ``centre``, ``expected_x`` is where the car keeps the line at the
    ROI's top row (default: the image centre).
    """
    params = params if params is not None else HoughParams()
    if edges.dtype != np.uint8 or edges.ndim != 2:
        raise ValueError(f"detect_lanes expects a 2-D uint8 edge map, got {edges.dtype} {edges.shape}")
    if model != "pair":
        return _one_line_models(edges, params, roi_top, model, expected_x)
    if params.selection == "vp":
        return _voted(edges, params, roi_top)
    theta_step = math.radians(params.theta_resolution_deg)
    if params.method == "standard":
        if params.selection == "pair":
            raw = cv2.HoughLinesWithAccumulator(edges, params.rho_resolution, theta_step, params.threshold)
            lines = np.empty((0, 3), np.float32) if raw is None else raw
            return lanes_from_rho_theta(lines, edges.shape, params)
        raw = cv2.HoughLines(edges, params.rho_resolution, theta_step, params.threshold)
        lines = np.empty((0, 2), np.float32) if raw is None else raw
        return lanes_from_rho_theta(lines, edges.shape, params)
    raw = cv2.HoughLinesP(
        edges,
        params.rho_resolution,
        theta_step,
        params.threshold,
        minLineLength=params.min_line_length,
        maxLineGap=params.max_line_gap,
    )
    # OpenCV 4 returns (N, 1, 4), OpenCV 5 (N, 4), and both None when nothing is found;
    # lanes_from_segments reshapes to (N, 4).
    return lanes_from_segments(np.empty((0, 4), np.int32) if raw is None else raw, params, edges.shape)
