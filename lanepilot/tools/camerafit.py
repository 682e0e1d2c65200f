"""Measure a camera from frames of a straight stretch: horizon, lane width and tape width in pixels.

What differs between cameras (where the floor's horizon lies, how wide the lane and its tape are
where they meet the bottom row) is geometry, so it is measured rather than tuned: on a straight,
both lines of the ego lane are straight in the image and meet at the horizon. Each frame's feature
map (the configured features, with a line width generous enough for any tape) gives Hough segments;
each side's line is the best-supported cluster of segments next to the frame's centre (the candidate
search of the ``pair`` selection); the two lines' crossing is that frame's vanishing point. Medians
over the frames make the figures steady against a frame with glare or a missed line. The tape's
width is the run each line crosses in a row, of the colour mask (colour features) or of the pixels
nearer the line's grey than the floor's (half the contrast), scaled to the bottom row.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from collections.abc import Iterable
from dataclasses import dataclass

import cv2
import numpy as np

from lanepilot.base.config import AppConfig

log = logging.getLogger(__name__)

__all__ = ["FEATURE_CHOICES", "FLOOR_FREE", "CameraFit", "FrameLines", "choose_features", "fit_camera", "frame_lines",
           "with_perspective"]

FEATURE_CHOICES: tuple[dict[str, str], ...] = (
    {"features": "ridge", "ridge_polarity": "bright"},
    {"features": "ridge", "ridge_polarity": "dark"},
    {"features": "color"},
    {"features": "contrast"},
)
"""The feature maps calibration tries: tape lighter than the floor, darker, of another colour, or any
band unlike the floor on both sides (``contrast``: preferred when it does as well, as it holds for any
floor and tape)."""
FLOOR_FREE = {"features": "contrast"}

# Generous settings for finding the lines before anything is known about the camera.
_WIDE = (15.0, 85.0)  # |angle| of a lane line seen from a forward camera, degrees
_HOUGH = {"rho": 1.0, "theta": math.radians(1.0), "threshold": 15, "min_length": 12, "max_gap": 12}
_CLUSTER = 0.03  # segments of one line agree within this fraction of the width at two rows
_SEED_LINES = 12
# The tape's width is measured every few rows below the ROI's middle, where the tape is widest.
_TAPE_ROW_STEP = 3
# A fit needs its lines found, meeting at one horizon, in at least this share of the frames.
_MIN_AGREEING = 0.5
# A line this much wider than the one nearest the centre on its side is the tape (and that a grout line).
_WIDER = 1.5
_TAPE_QUANTILE = 75


@dataclass(frozen=True)
class FrameLines:
    """One frame's ego lines (x at the bottom row and at ``mid_row``) and the tape runs they cross.

    ``tape_runs`` holds (row, run length) of the raw mask where a line crosses a row inside the frame.
    """

    left: tuple[float, float]
    right: tuple[float, float]
    mid_row: float
    bottom_row: float
    tape_runs: tuple[tuple[float, float], ...]

    def vanishing_point(self) -> tuple[float, float] | None:
        """Where the two lines cross: (x, row); None if they are parallel in the image."""
        (lb, lm), (rb, rm) = self.left, self.right
        dy = self.bottom_row - self.mid_row
        gl, gr = (lm - lb) / dy, (rm - rb) / dy  # x change per row going up
        if abs(gl - gr) < 1e-9:
            return None
        up = (rb - lb) / (gl - gr)
        return lb + gl * up, self.bottom_row - up

    def angles_deg(self) -> tuple[float, float]:
        """Each line's angle in the project's convention (left negative, right positive)."""
        dy = self.bottom_row - self.mid_row

        def angle(x_bottom: float, x_mid: float) -> float:
            dx = x_bottom - x_mid
            a = math.degrees(math.atan2(dy, abs(dx))) if dx else 90.0
            return -a if dx < 0 else a

        return angle(*self.left), angle(*self.right)


@dataclass(frozen=True)
class CameraFit:
    """A camera's geometry measured on a straight, in working pixels, with how many frames agreed.

    ``lane_width_px`` and ``tape_width_px`` are at the bottom row (the tape's horizontal run there,
    which may lie beyond the frame's edges: scaled from the rows where it is seen).
    """

    width: int
    height: int
    horizon_row: float
    vanishing_x: float
    lane_width_px: float
    tape_width_px: float | None
    left_angle_deg: float
    right_angle_deg: float
    frames: int
    frames_used: int
    frames_found: int = 0
    """Frames whose two lines were found and cross (``frames_used`` of them agree on the horizon)."""
    horizon_spread: float = 0.0
    """Robust spread (1.4826 MAD) of the frames' vanishing-point rows, px: how well the frames agree."""


def _features(config: AppConfig, image: np.ndarray) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:
    """The thinned feature map (with room for a wide tape, and only pieces the frame does not cut), the
    colour mask (colour features) and the image the tape's runs are read from: grey, or Lab for the
    ``contrast`` map (tape of any colour)."""
    from lanepilot.stages.preprocess import core

    params = dataclasses.replace(
        config.preprocess, roi_top_width_fraction=1.0, roi_bottom_width_fraction=1.0,
        line_max_width_px=max(config.preprocess.line_max_width_px, image.shape[1] // 6), contrast_keep_cut=False)
    edges = core.Preprocessor(params)(image)
    colour = image if image.ndim == 3 else cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
    if params.features == "contrast":
        return edges, None, cv2.cvtColor(colour, cv2.COLOR_BGR2LAB)
    gray = cv2.cvtColor(colour, cv2.COLOR_BGR2GRAY)
    mask = core.color_mask(colour, params) if params.features == "color" else None
    return edges, mask, gray


def _half_contrast_mask(gray_row: np.ndarray, x: float, dark: bool) -> np.ndarray:
    """Pixels of a row nearer the line's level than the floor's (the floor being the row's median)."""
    g = gray_row.astype(np.int16)
    if dark:
        g = 255 - g
    xi = int(round(min(max(x, 0), g.size - 1)))
    peak = int(g[max(0, xi - 2): xi + 3].max())
    floor = int(np.median(g))
    if peak - floor < 8:
        return np.zeros(g.size, bool)
    return g >= (peak + floor) / 2


def _half_distance_mask(lab_row: np.ndarray, x: float) -> np.ndarray:
    """Pixels of a row (Lab) nearer the line's colour than the floor's (the row's median), by L1 distance:
    the half-contrast rule for tape that may be lighter, darker or only of another hue."""
    lab = lab_row.astype(np.int16)
    xi = int(round(min(max(x, 0), lab.shape[0] - 1)))
    floor = np.median(lab, axis=0)
    distance = np.abs(lab - floor).sum(axis=1)
    near = distance[max(0, xi - 2): xi + 3]
    peak = lab[max(0, xi - 2) + int(np.argmax(near))]
    if near.max() < 8:
        return np.zeros(lab.shape[0], bool)
    return np.abs(lab - peak).sum(axis=1) < distance

def _side_lines(x_bottom: np.ndarray, x_mid: np.ndarray, length: np.ndarray, tol: float, centre: float,
                left: bool) -> list[tuple[float, float]]:
    """One side's well-supported segment clusters (x at the bottom and middle rows), nearest the centre first."""
    from lanepilot.stages.hough.pairing import candidates

    side = (x_bottom < centre) if left else (x_bottom >= centre)
    if not side.any():
        return []
    cand = candidates(x_bottom[side], x_mid[side], length[side], tol, _SEED_LINES)
    strong = cand.support >= 0.5 * cand.support.max()
    out: list[tuple[float, float]] = []
    for i in np.argsort(-cand.x_bottom if left else cand.x_bottom):
        line = float(cand.x_bottom[i]), float(cand.x_mid[i])
        if strong[i] and all(abs(line[0] - o[0]) > tol or abs(line[1] - o[1]) > tol for o in out):
            out.append(line)
    return out


def _run_width(mask_row: np.ndarray, x: float) -> float | None:
    """Length of the mask's run at (or within two pixels of) column ``x`` in one row."""
    width = mask_row.size
    xi = int(round(x))
    near = [c for c in range(xi - 2, xi + 3) if 0 <= c < width and mask_row[c]]
    if not near:
        return None
    c = min(near, key=lambda v: abs(v - x))
    lo, hi = c, c
    while lo > 0 and mask_row[lo - 1]:
        lo -= 1
    while hi < width - 1 and mask_row[hi + 1]:
        hi += 1
    if lo == 0 or hi == width - 1:
        return None  # cut by the frame's edge: not the tape's width
    return float(hi - lo + 1)


def frame_lines(config: AppConfig, image: np.ndarray) -> FrameLines | None:
    """The ego lines of one frame of a straight (at the working size); None when a side is missing."""
    height, width = image.shape[:2]
    edges, mask, gray = _features(config, image)
    dark = config.preprocess.ridge_polarity == "dark"
    lab = config.preprocess.features == "contrast"
    raw = cv2.HoughLinesP(edges, _HOUGH["rho"], _HOUGH["theta"], int(_HOUGH["threshold"]),
                          minLineLength=_HOUGH["min_length"], maxLineGap=_HOUGH["max_gap"])
    if raw is None:
        return None
    seg = raw.reshape(-1, 4).astype(np.float64)
    dx, dy = seg[:, 2] - seg[:, 0], seg[:, 3] - seg[:, 1]
    angle = np.degrees(np.arctan2(np.abs(dy), np.abs(dx)))
    keep = (angle >= _WIDE[0]) & (angle <= _WIDE[1])
    seg, dx, dy = seg[keep], dx[keep], dy[keep]
    if seg.shape[0] < 2:
        return None
    bottom = float(height - 1)
    top = float(np.nonzero(edges.any(axis=1))[0].min()) if edges.any() else 0.5 * bottom
    mid = 0.5 * (top + bottom)
    per_row = dx / dy
    x_bottom = seg[:, 0] + per_row * (bottom - seg[:, 1])
    x_mid = seg[:, 0] + per_row * (mid - seg[:, 1])
    length = np.hypot(dx, dy)
    tol = _CLUSTER * width
    def runs(line: tuple[float, float], first_row: int) -> dict[int, float]:
        xb, xm = line
        found = {}
        for row in range(first_row, height, _TAPE_ROW_STEP):
            x = xb + (xm - xb) * (bottom - row) / (bottom - mid)
            if mask is not None:
                row_mask = mask[row]
            elif lab:
                row_mask = _half_distance_mask(gray[row], x)
            else:
                row_mask = _half_contrast_mask(gray[row], x, dark)
            run = _run_width(row_mask, x)
            if run is not None:
                found[row] = run
        return found

    chosen = []
    for is_left in (True, False):
        lines = _side_lines(x_bottom, x_mid, length, tol, 0.5 * width, left=is_left)
        if not lines:
            return None
        measured = [runs(line, int(top)) for line in lines]
        pick = 0
        for k in range(1, len(lines)):
            # The tape, not a grout line or a crack beside it: a strong line at least half as wide again
            # as the one nearest the centre, row for row where both are seen whole, is taken instead.
            common = sorted(set(measured[k]) & set(measured[pick]))
            if common and np.median([measured[k][r] / measured[pick][r] for r in common]) >= _WIDER:
                pick = k
        chosen.append((lines[pick], [(float(r), w) for r, w in measured[pick].items()]))
    (left, left_runs), (right, right_runs) = chosen
    if not left[1] > left[0] or not right[1] < right[0]:
        return None
    tapes = left_runs + right_runs
    return FrameLines(left, right, mid, bottom, tuple(tapes))


_GUESSED_HORIZONS = (0.1, 0.2, 0.3, 0.4)
"""The contrast map's perspective needs a horizon: before one is measured, these are tried."""


def fit_camera(config: AppConfig, images: Iterable[np.ndarray]) -> CameraFit | None:
    """Medians over frames of a straight (already at the working size).

    None unless at least half the frames show both lines meeting at one horizon inside the frame.
    The ``contrast`` map with no horizon yet (``horizon_fraction`` < 0) is tried with a few guessed
    ones (and none) and the fit that most frames agree on is kept: without a perspective, far tape
    is taken for a spot.
    """
    frames = list(images)
    pre = config.preprocess
    if pre.features != "contrast" or pre.horizon_fraction >= 0:
        return _fit_once(config, frames)
    trials = [config] + [dataclasses.replace(config, preprocess=dataclasses.replace(
        pre, horizon_fraction=h, roi_top_fraction=max(pre.roi_top_fraction, h + 0.02)))
        for h in _GUESSED_HORIZONS]
    fits = [f for f in (_fit_once(t, frames) for t in trials) if f is not None]
    return max(fits, key=_key) if fits else None


def _fit_once(config: AppConfig, images: Iterable[np.ndarray]) -> CameraFit | None:
    """``fit_camera`` with the config's feature map as it is."""
    found: list[FrameLines] = []
    total = 0
    shape = (0, 0)
    for image in images:
        total += 1
        shape = image.shape[:2]
        lines = frame_lines(config, image)
        if lines is not None and lines.vanishing_point() is not None:
            found.append(lines)
    if not found:
        return None
    height, width = shape
    vps = np.array([f.vanishing_point() for f in found])
    # A frame whose crossing is far from the others' (a wrong line) does not count.
    row_med = float(np.median(vps[:, 1]))
    spread = max(2.0, 3.0 * 1.4826 * float(np.median(np.abs(vps[:, 1] - row_med))))
    good = [f for f, vp in zip(found, vps, strict=True) if abs(vp[1] - row_med) <= spread]
    vps = np.array([f.vanishing_point() for f in good])
    log.info("camera fit: %d of %d frames with both lines, %d agreeing", len(found), total, len(good))
    horizon = float(np.median(vps[:, 1]))
    if len(good) < _MIN_AGREEING * total or not 0.0 <= horizon < height - 1:
        # Too few frames agree (lines not found, or not a straight), or they meet off the frame: no fit,
        # rather than a profile that would mislead the detector.
        log.info("camera fit: not measured (%d of %d frames agree, horizon at row %.1f)", len(good), total, horizon)
        return None
    lanes = [f.right[0] - f.left[0] for f in good]
    # A run's length grows in proportion to the row's distance below the horizon: scaled to the bottom row.
    bottom = float(height - 1)
    tapes = [run * (bottom - horizon) / (row - horizon) for f in good for row, run in f.tape_runs if row > horizon + 1]
    angles = np.array([f.angles_deg() for f in good])
    return CameraFit(
        width=int(width), height=int(height),
        horizon_row=horizon, vanishing_x=float(np.median(vps[:, 0])),
        lane_width_px=float(np.median(lanes)),
        # The upper quartile: a run is cut short by a gap in the mask or a crossing line far more often
        # than it is lengthened, so short runs are the noise.
        tape_width_px=float(np.percentile(tapes, _TAPE_QUANTILE)) if tapes else None,
        left_angle_deg=float(np.median(angles[:, 0])), right_angle_deg=float(np.median(angles[:, 1])),
        frames=total, frames_used=len(good), frames_found=len(found),
        horizon_spread=1.4826 * float(np.median(np.abs(vps[:, 1] - horizon))),
    )


def with_perspective(config: AppConfig, fit: CameraFit) -> AppConfig:
    """The config with the fit's horizon and tape width as the ``contrast`` map's perspective.

    Before a fit the map looks for one tape width on every row; with the horizon it narrows the
    widths it accepts towards it, as the detector will run it. The ROI's top is moved below the
    horizon if it lay above it (the schema's rule).
    """
    horizon = round(fit.horizon_row / (fit.height - 1), 3)
    pre = config.preprocess
    changes: dict[str, object] = {"horizon_fraction": horizon,
                                  "roi_top_fraction": max(pre.roi_top_fraction, round(horizon + 0.02, 3))}
    if fit.tape_width_px is not None:
        changes["line_max_width_px"] = max(pre.line_min_width_px, int(math.ceil(fit.tape_width_px)))
    return dataclasses.replace(config, preprocess=dataclasses.replace(pre, **changes))


def _fit_with(config: AppConfig, choice: dict[str, str], images: list[np.ndarray],
              seed: CameraFit | None = None) -> tuple[CameraFit | None, float]:
    """The fit with one feature map, and the share of frames whose lines it found.

    The ``contrast`` map is first fitted with the perspective of ``seed`` (another map's fit), or
    with one tape width on every row when there is none; its share is the smaller of that and a
    second pass with its own fit's perspective, as the detector will run it, so it is chosen only if
    it finds the lines both ways. The geometry is the first pass's.
    """
    trial = dataclasses.replace(config, preprocess=dataclasses.replace(config.preprocess, **choice))
    first = trial if seed is None or choice != FLOOR_FREE else with_perspective(trial, seed)
    fit = fit_camera(first, images)
    if fit is None and first is not trial:
        fit = fit_camera(trial, images)
    if fit is None:
        return None, 0.0
    share = fit.frames_found / max(1, fit.frames)
    if choice == FLOOR_FREE:
        again = fit_camera(with_perspective(trial, fit), images)
        share = 0.0 if again is None else min(share, again.frames_found / max(1, again.frames))
    return fit, share


def _key(fit: CameraFit | None) -> tuple[float, float]:
    return (-1.0, 0.0) if fit is None else (fit.frames_used / max(1, fit.frames), -fit.horizon_spread)


def unknown_camera(config: AppConfig) -> AppConfig:
    """``config`` with no tape perspective: what a camera profile says of its horizon is what is measured."""
    return dataclasses.replace(config, preprocess=dataclasses.replace(config.preprocess, horizon_fraction=-1.0))


def choose_features(config: AppConfig, images: list[np.ndarray],
                    choices: tuple[dict[str, str], ...] = FEATURE_CHOICES) -> tuple[dict[str, str], CameraFit | None]:
    """The feature map (of ``choices``) that finds the straight's two lines best, and its fit.

    Whether the tape is lighter than the floor, darker, or only of another colour is the track's, not
    the camera's, and a wrong guess finds nothing (or the floor between two dark lines): each map is
    tried on the same frames, and the one whose lines are found, and meet at one horizon, in the most
    frames wins (ties: the steadier horizon). The ``contrast`` map wins whenever it finds the lines in
    as many frames as the best of the others: it does not depend on the floor, so the profile still
    holds when the car is moved to another one. Its fit is then the floor map's if that did as well.
    """
    best: tuple[dict[str, str], CameraFit | None] = (choices[0], None)
    best_key, best_found = (-1.0, 0.0), 0.0
    floor_free: tuple[dict[str, str], CameraFit | None, float] | None = None
    # The floor maps first: the best one's horizon seeds the contrast map's perspective.
    for choice in sorted(choices, key=lambda c: c == FLOOR_FREE):
        fit, found = _fit_with(config, choice, images, best[1])
        log.info("features %s: %s", choice, "no lines" if fit is None else
                 f"{fit.frames_used}/{fit.frames} frames agree ({found:.0%} found), horizon spread "
                 f"{fit.horizon_spread:.1f} px")
        if choice == FLOOR_FREE:
            floor_free = (choice, fit, found)
        elif _key(fit) > best_key:
            best, best_key, best_found = (choice, fit), _key(fit), found
    if floor_free is not None and floor_free[1] is not None and floor_free[2] >= best_found:
        # The geometry stays the floor map's when that found the lines in as many frames: before the
        # horizon is known the contrast map keeps one tape width on every row, and on the simulator's
        # straights its lines meet 1-3 px above the true horizon, the floor maps' within 1 px.
        if best[1] is not None and best_found >= floor_free[2]:
            return floor_free[0], best[1]
        return floor_free[0], floor_free[1]
    return best
