"""``lanepilot calibrate IMAGE-OR-SOURCE``: fit the ROI and the angle bands to a real camera.

It runs the configured preprocess and Hough on a few frames (one image, or the first frames of a
video, camera or the synthetic road: ``--samples``) at the working size, measures every segment's angle with the
project's convention (``a = degrees(atan2(y2 - y1, x2 - x1))``, x2 >= x1, y down), and suggests:

- each band as the length-weighted 10th..90th percentile of that side's angles, widened by ``--margin``
  degrees (the paper's bands are -50..-25 and 25..55);
- the ROI's top row a little below where the two fitted lanes meet (the vanishing point), because
  above it there is no lane to find.

Segments are collected below the ROI's top row at full width with generous bands (15..80 degrees either
way; flatter lines are never lanes seen from a forward camera), so narrow bands or a narrow trapezoid
do not hide the lines that would correct them; the lanes are extrapolated up to their vanishing point.
The overlay PNG shows the suggested ROI (yellow), both bands as wedges at the lanes' feet (red left,
green right), and the segments coloured by side. ``--write-profile`` saves the result as a camera profile (``--camera
FILE.toml``); ``--config FILE --save`` writes it into a config file instead.

On frames of a straight stretch (a short video or an image folder: ``--samples`` of them) it also
measures the camera itself (``camerafit``): the horizon from the two lines' vanishing point, the lane's
width and the tape's width at the bottom row, and (``--features auto``) which feature map finds the
tape on this floor (lighter, darker, or another colour than it; ``contrast``, any tape on any floor,
is preferred when it finds the lines as well). The profile then holds everything the lane-pair search
needs to know about the camera (``horizon_fraction``, ``lane_width_range``, ``line_max_width_px``, the
ROI), and the same horizon as ``[preprocess] horizon_fraction``, where the contrast map's tape widths
narrow to nothing, so a new car needs no hand-tuning. ``--car`` says the camera is a small car's over a taped
track with tight turns: the bands are widened to follow the tape through them, the vanishing point
may lie beside the frame and the two lines need not share one, and lanes may bend (``curve_max_bow``).
"""

from __future__ import annotations

import dataclasses
import logging
import math
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

from lanepilot.base.config import AppConfig, ConfigError
from lanepilot.tools.camerafit import CameraFit, choose_features, fit_camera, unknown_camera
from lanepilot.tools.centrecalib import CentreFit

log = logging.getLogger("calibrate")

WIDE_LEFT = (-80.0, -15.0)
WIDE_RIGHT = (15.0, 80.0)
LOW_Q, HIGH_Q = 0.10, 0.90
MIN_SEGMENTS = 3
ROI_BELOW_VP = 0.04
"""The suggested ROI starts this fraction of the height below the vanishing point."""
ROI_LANE_SHARE = 0.4
"""With a measured horizon, the ROI starts where the lane is this share of its width at the bottom row
(the paper's half-frame ROI, for its camera's horizon near row 40 of 240)."""
ROI_FRAME_SHARE = 0.6
"""... or higher, where the lane is this share of the frame's width (the same row for the paper's
camera): a low or wide camera's tapes leave the frame's sides long before the bottom row, and an ROI
below where they do holds no tape."""
LANE_WIDTH_SLACK = 0.2
"""The lane-width range: the measured width at the bottom row, this share either way (the car turned)."""
TAPE_SLACK = 1.1
"""The widest run the feature maps keep: the tape's width at the bottom row, and this much more."""
CAR_MARGIN_DEG = 30.0
"""``--car``: the bands reach this far beyond a straight's angles, clipped to 15..85 degrees (turns)."""
CAR_VP_REACH = 1.0
"""``--car``: vanishing points searched this far (of the width) either side of the straight's."""
ROAD_VP_REACH = 0.15
CAR_MAX_BOW = 0.2
ROAD_MAX_BOW = 0.03


@dataclass(frozen=True)
class Suggestion:
    left_band_deg: tuple[float, float]
    right_band_deg: tuple[float, float]
    roi_top_fraction: float
    vanishing_point: tuple[float, float] | None
    n_left: int
    n_right: int
    notes: tuple[str, ...]
    fit: CameraFit | None = None
    car: bool = False
    features: dict[str, str] | None = None
    """The feature map calibration chose (``--features auto``), None to keep the config's."""
    centre: CentreFit | None = None
    """A centre-line car's measured offset (``[lanes] model = "centre"``), None otherwise."""

    def profile(self, config: AppConfig) -> dict[str, dict[str, Any]]:
        """The camera-profile overlay: working size, ROI and bands, and what the camera fit measured."""
        profile: dict[str, dict[str, Any]] = {
            "capture": {"width": config.capture.width, "height": config.capture.height},
            "preprocess": {"roi_top_fraction": self.roi_top_fraction,
                           "roi_top_width_fraction": config.preprocess.roi_top_width_fraction,
                           "roi_bottom_width_fraction": config.preprocess.roi_bottom_width_fraction},
            "hough": {"left_band_deg": list(self.left_band_deg), "right_band_deg": list(self.right_band_deg)},
        }
        if self.centre is not None:
            profile["lanes"] = {"centre_offset": self.centre.centre_offset}
        fit = self.fit
        if fit is None:
            return profile
        width = fit.width
        lane = fit.lane_width_px / width
        profile["preprocess"].update(self.features or {"features": config.preprocess.features})
        if fit.tape_width_px is not None:
            profile["preprocess"]["line_max_width_px"] = max(
                config.preprocess.line_min_width_px, int(math.ceil(TAPE_SLACK * fit.tape_width_px)))
        reach = CAR_VP_REACH if self.car else ROAD_VP_REACH
        vx = fit.vanishing_x / width
        horizon = round(fit.horizon_row / (fit.height - 1), 3)
        # The contrast map's perspective: tape narrows to nothing at the same horizon (above the ROI's top).
        profile["preprocess"]["horizon_fraction"] = horizon
        profile["hough"].update({
            "horizon_fraction": horizon,
            "lane_width_range": [round((1 - LANE_WIDTH_SLACK) * lane, 3), round((1 + LANE_WIDTH_SLACK) * lane, 3)],
            "vp_range": [round(vx - reach, 2), round(vx + reach, 2)],
            "curve_max_bow": CAR_MAX_BOW if self.car else ROAD_MAX_BOW,
        })
        if self.car:
            profile["hough"]["vp_tolerance"] = 1.0
        return profile


def with_fit(result: Suggestion, fit: CameraFit | None, car: bool, margin: float) -> Suggestion:
    """The suggestion with the camera's measured geometry: the ROI from the horizon, and (``car``) wide bands."""
    if fit is None:
        return dataclasses.replace(result, car=car, notes=result.notes + ("too few frames showed both lines "
                                   "meeting at one horizon in the frame: the "
                                   "horizon, lane and tape widths are not measured",))
    bottom = fit.height - 1
    share = min(ROI_LANE_SHARE, ROI_FRAME_SHARE * fit.width / fit.lane_width_px)
    roi = round((fit.horizon_row + share * (bottom - fit.horizon_row)) / fit.height, 2)
    roi = max(roi, round(fit.horizon_row / bottom + 0.01, 2))  # the horizon lies above the ROI's top
    left, right = result.left_band_deg, result.right_band_deg
    if car:
        wide = CAR_MARGIN_DEG - margin
        left = (round(max(-85.0, left[0] - wide), 1), round(min(-15.0, left[1] + wide), 1))
        right = (round(max(15.0, right[0] - wide), 1), round(min(85.0, right[1] + wide), 1))
    vp = (round(fit.vanishing_x, 1), round(fit.horizon_row, 1))
    return dataclasses.replace(result, left_band_deg=left, right_band_deg=right, roi_top_fraction=roi,
                               vanishing_point=vp, fit=fit, car=car)


def segment_angles(segments: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Angles (degrees, the project's convention) and lengths of (N, 4) segments."""
    seg = segments.reshape(-1, 4).astype(float)
    flip = seg[:, 2] < seg[:, 0]
    seg[flip] = seg[flip][:, [2, 3, 0, 1]]
    dx, dy = seg[:, 2] - seg[:, 0], seg[:, 3] - seg[:, 1]
    return np.degrees(np.arctan2(dy, dx)), np.hypot(dx, dy)


def _weighted_percentile(values: np.ndarray, weights: np.ndarray, q: float) -> float:
    order = np.argsort(values)
    cumulative = np.cumsum(weights[order])
    return float(values[order][np.searchsorted(cumulative, q * cumulative[-1])])


def _band(angles: np.ndarray, lengths: np.ndarray, limits: tuple[float, float], margin: float) -> tuple[float, float]:
    low = _weighted_percentile(angles, lengths, LOW_Q) - margin
    high = _weighted_percentile(angles, lengths, HIGH_Q) + margin
    return round(max(limits[0], low), 1), round(min(limits[1], high), 1)


def _fit(segments: np.ndarray, lengths: np.ndarray) -> tuple[float, float] | None:
    """Length-weighted slope and intercept of one side's segments."""
    if len(segments) == 0:
        return None
    s = segments.astype(float)
    dx = s[:, 2] - s[:, 0]
    keep = np.abs(dx) > 1e-6
    if not keep.any():
        return None
    slopes = (s[keep, 3] - s[keep, 1]) / dx[keep]
    intercepts = s[keep, 1] - slopes * s[keep, 0]
    w = lengths[keep]
    return float(np.average(slopes, weights=w)), float(np.average(intercepts, weights=w))


def suggest(segments: np.ndarray, height: int, current: AppConfig, margin: float = 5.0) -> Suggestion:
    """Bands and ROI from the segments of the calibration frames."""
    angles, lengths = segment_angles(segments)
    seg = segments.reshape(-1, 4)
    left = (angles >= WIDE_LEFT[0]) & (angles <= WIDE_LEFT[1])
    right = (angles >= WIDE_RIGHT[0]) & (angles <= WIDE_RIGHT[1])
    notes: list[str] = []
    bands = []
    for name, mask, limits, now in (("left", left, (-89.0, -1.0), current.hough.left_band_deg),
                                    ("right", right, (1.0, 89.0), current.hough.right_band_deg)):
        if mask.sum() < MIN_SEGMENTS:
            notes.append(f"only {int(mask.sum())} {name} segments: {name} band kept at {list(now)}")
            bands.append(tuple(now))
        else:
            bands.append(_band(angles[mask], lengths[mask], limits, margin))
    vp = None
    roi = current.preprocess.roi_top_fraction
    fits = _fit(seg[left], lengths[left]), _fit(seg[right], lengths[right])
    if fits[0] is not None and fits[1] is not None and abs(fits[0][0] - fits[1][0]) > 1e-6:
        (m1, b1), (m2, b2) = fits
        x = (b2 - b1) / (m1 - m2)
        y = m1 * x + b1
        if 0 <= y < height:
            vp = (round(x, 1), round(y, 1))
            roi = round(min(0.9, max(0.0, y / height + ROI_BELOW_VP)), 2)
        else:
            notes.append(f"the lanes meet off the frame (row {y:.0f}): ROI kept at {roi}")
    else:
        notes.append(f"no vanishing point: ROI kept at {roi}")
    return Suggestion(bands[0], bands[1], roi, vp, int(left.sum()), int(right.sum()), tuple(notes))  # type: ignore[arg-type]


def collect_segments(config: AppConfig, source: str, frames: int) -> tuple[np.ndarray, np.ndarray]:
    """Segments from the first ``frames`` frames (the ROI's rows at full width, wide bands), and the last
    frame for the overlay."""
    segments, images = collect(config, source, frames)
    return segments, images[-1]


def collect(config: AppConfig, source: str, frames: int) -> tuple[np.ndarray, list[np.ndarray]]:
    """Segments from the first ``frames`` frames (as ``collect_segments``) and those frames at the working size."""
    from lanepilot.stages.capture.source import SourceError, resize_to
    from lanepilot.stages.capture.sources import open_source

    try:
        opened = open_source(source, seed=config.capture.seed)
    except SourceError as error:
        raise ConfigError(str(error)) from None
    images: list[np.ndarray] = []
    with opened:
        for _ in range(frames):
            shot = opened.read()
            if shot is None:
                break
            images.append(resize_to(shot.image, config.capture.width, config.capture.height))
    if not images:
        raise ConfigError(f"{source}: no frame to calibrate on")
    return segments_of(config, images), images


def segments_of(config: AppConfig, images: list[np.ndarray]) -> np.ndarray:
    """Every frame's Hough segments (N, 4): the ROI's rows at full width, wide bands."""
    from lanepilot.stages.hough.core import detect_lanes
    from lanepilot.stages.preprocess.core import Preprocessor

    pre = Preprocessor(dataclasses.replace(config.preprocess, roi_top_width_fraction=1.0,
                                           roi_bottom_width_fraction=1.0))
    # The "average" selection returns every HoughLinesP segment; "vp" voting returns only its chords.
    hough = dataclasses.replace(config.hough, left_band_deg=WIDE_LEFT, right_band_deg=WIDE_RIGHT,
                                method="probabilistic", selection="average")
    found = [np.asarray(detect_lanes(pre(image), hough).segments).reshape(-1, 4) for image in images]
    return np.concatenate(found) if found else np.empty((0, 4), int)


def calibrate_images(config: AppConfig, images: list[np.ndarray], segments: np.ndarray, *, car: bool,
                     margin: float = 5.0, auto_features: bool = True) -> tuple[Suggestion, np.ndarray]:
    """The whole measurement on frames at the working size: bands, ROI and (on a straight) the camera fit.

    ``segments`` are the frames' segments with the config's feature map. Once the camera is measured,
    the bands are taken from the segments of the map and tape width the profile will use (a map made
    for thin road paint finds little of a small car's wide tape); those segments are returned too.
    """
    from lanepilot.tools.camerafit import with_perspective

    features = None
    if auto_features:
        features, fit = choose_features(unknown_camera(config), images)
    else:
        fit = fit_camera(unknown_camera(config), images)
    if fit is not None:
        chosen = dataclasses.replace(config, preprocess=dataclasses.replace(config.preprocess, **(features or {})))
        segments = segments_of(with_perspective(chosen, fit), images)
    result = suggest(segments, images[-1].shape[0], config, margin)
    return dataclasses.replace(with_fit(result, fit, car, margin), features=features), segments


def _wedge(foot: tuple[float, float], band: tuple[float, float], length: float, upward_left: bool) -> np.ndarray:
    points = [foot]
    for angle in band:
        dx, dy = math.cos(math.radians(angle)), math.sin(math.radians(angle))
        if upward_left:
            dx, dy = -dx, -dy
        points.append((foot[0] + dx * length, foot[1] + dy * length))
    return np.array(points, dtype=np.int32)


def overlay(image: np.ndarray, segments: np.ndarray, result: Suggestion, config: AppConfig) -> np.ndarray:
    """The frame with the suggested ROI, both bands as wedges and the segments by side."""
    from lanepilot.tools.view.overlay import roi_polygon

    out = image.copy()
    height, width = out.shape[:2]
    angles, _ = segment_angles(segments)
    for (x1, y1, x2, y2), angle in zip(segments.reshape(-1, 4), angles, strict=True):
        in_left = result.left_band_deg[0] <= angle <= result.left_band_deg[1]
        in_right = result.right_band_deg[0] <= angle <= result.right_band_deg[1]
        color = (255, 128, 0) if in_left else (0, 200, 255) if in_right else (128, 128, 128)
        cv2.line(out, (int(x1), int(y1)), (int(x2), int(y2)), color, 1)
    shade = out.copy()
    length = height * 0.6
    cv2.fillPoly(shade, [_wedge((width * 0.2, height - 1), result.left_band_deg, length, False)], (0, 0, 255))
    cv2.fillPoly(shade, [_wedge((width * 0.8, height - 1), result.right_band_deg, length, True)], (0, 200, 0))
    out = cv2.addWeighted(shade, 0.35, out, 0.65, 0)
    params = dataclasses.replace(config.preprocess, roi_top_fraction=result.roi_top_fraction)
    cv2.polylines(out, [roi_polygon(width, height, int(result.roi_top_fraction * height), params)], True,
                  (0, 220, 255), 1)
    if result.vanishing_point is not None:
        cv2.drawMarker(out, tuple(int(v) for v in result.vanishing_point), (255, 0, 255), cv2.MARKER_CROSS, 12, 2)
    return out


def toml_profile(result: Suggestion, config: AppConfig, source: str) -> str:
    from lanepilot.tools.params import toml_value

    lines = [f"# Camera profile from `lanepilot calibrate {source}`: {result.n_left} left and {result.n_right} right",
             "# segments; bands are their 10..90th angle percentiles plus a margin, the ROI starts below the",
             "# vanishing point."]
    if result.fit is not None:
        fit = result.fit
        lines += [f"# Measured over {fit.frames_used} frames of a straight: horizon at row {fit.horizon_row:.1f}, "
                  f"lane {fit.lane_width_px:.1f} px",
                  "# and tape " + ("not seen whole" if fit.tape_width_px is None else f"{fit.tape_width_px:.1f} px")
                  + " wide at the bottom row" + (" (--car: wide bands, curves)." if result.car else ".")]
    if result.centre is not None:
        lines.append(f"# The centre line, over {result.centre.frames_used} of {result.centre.frames} frames: "
                     f"{result.centre.centre_offset:+.3f} of the width off the image centre.")
    for section, values in result.profile(config).items():
        lines.append(f"\n[{section}]")
        lines += [f"{key} = {toml_value(value)}" for key, value in values.items()]
    return "\n".join(lines) + "\n"
