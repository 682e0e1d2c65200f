"""The web view's drawings over a camera frame, as the paper's figures show them: pure functions of the
frame and the messages about it, so they are tested without a bus.

Colours (BGR): the ROI yellow, raw Hough segments blue, hough's averaged lanes red, tracking's lanes
green (and in both, the centre line of a centre-line lane model), the driving position magenta on
the ROI's top row, the setpoint (the image centre) cyan.
"""

from __future__ import annotations

import cv2
import numpy as np

from lanepilot.base.messages import Lanes, Steering
from lanepilot.base.schema.preprocess import PreprocessParams

RED = (0, 0, 255)
GREEN = (0, 200, 0)
BLUE = (255, 128, 0)
YELLOW = (0, 220, 255)
MAGENTA = (255, 0, 255)
CYAN = (255, 255, 0)
JPEG_QUALITY = 85


def roi_polygon(width: int, height: int, roi_top: int, params: PreprocessParams) -> np.ndarray:
    """The ROI trapezoid (or the paper's rectangle) as int32 corners, clockwise from top left."""
    top_half = params.roi_top_width_fraction * width / 2
    bottom_half = params.roi_bottom_width_fraction * width / 2
    cx = width / 2
    return np.array([[cx - top_half, roi_top], [cx + top_half, roi_top], [cx + bottom_half, height - 1],
                     [cx - bottom_half, height - 1]], dtype=np.int32)


def lane_points(slope: float | None, intercept: float | None, y0: int, y1: int) -> tuple[tuple[int, int], ...] | None:
    """The lane y = slope*x + intercept between rows y0 and y1, as two integer points."""
    if slope is None or intercept is None or abs(slope) < 1e-6:
        return None
    return tuple((int(round((y - intercept) / slope)), int(y)) for y in (y0, y1))  # type: ignore[return-value]


def drawn_lines(msg: Lanes | Steering) -> list[tuple[float | None, float | None]]:
    """The lines a message holds, as (slope, intercept): left and right, and the centre line of the
    ``centre`` and ``centre+edge`` lane models (none for a pair)."""
    return [(msg.left_slope, msg.left_intercept), (msg.right_slope, msg.right_intercept),
            (msg.centre_slope, msg.centre_intercept)]


def draw(image: np.ndarray, lanes: Lanes | None, steering: Steering | None, params: PreprocessParams) -> np.ndarray:
    """A BGR copy of the frame with every overlay drawn."""
    out = image.copy() if image.ndim == 3 else cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
    height, width = out.shape[:2]
    roi_top = lanes.roi_top if lanes is not None else steering.roi_top if steering is not None else height // 2
    cv2.polylines(out, [roi_polygon(width, height, roi_top, params)], True, YELLOW, 1)
    cv2.line(out, (width // 2, roi_top - 12), (width // 2, height - 1), CYAN, 1)
    if lanes is not None:
        segments = np.frombuffer(lanes.segments, dtype=np.int16).reshape(-1, 4)
        for x1, y1, x2, y2 in segments:
            cv2.line(out, (int(x1), int(y1)), (int(x2), int(y2)), BLUE, 1)
    if steering is not None:
        for slope, intercept in drawn_lines(steering):
            points = lane_points(slope, intercept, roi_top, height - 1)
            if points is not None:
                cv2.line(out, *points, GREEN, 1)
    if lanes is not None:
        for slope, intercept in drawn_lines(lanes):
            points = lane_points(slope, intercept, roi_top, height - 1)
            if points is not None:
                cv2.line(out, *points, RED, 2)
    if steering is not None and steering.position is not None:
        cv2.circle(out, (int(round(steering.position)), roi_top), 5, MAGENTA, 2)
    return out


def jpeg(image: np.ndarray) -> bytes:
    """4:4:4 chroma: thin coloured overlays keep their colour instead of bleeding into 2x2 blocks."""
    ok, data = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY,
                                            cv2.IMWRITE_JPEG_SAMPLING_FACTOR, cv2.IMWRITE_JPEG_SAMPLING_FACTOR_444])
    if not ok:
        raise ValueError("JPEG encoding failed")
    return data.tobytes()
