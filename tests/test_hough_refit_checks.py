"""The vp pair search checks its refitted lines again: no pair that crosses inside the ROI, no line
outside its angle band."""

from __future__ import annotations

import numpy as np

from lanepilot.base.config import load_config
from lanepilot.stages.hough.core import detect_lanes

ROI_TOP = 120


def _edges(lines: list[tuple[float, float]]) -> np.ndarray:
    """Pixels on each line ``y = slope * x + intercept`` over the ROI's rows."""
    edges = np.zeros((240, 320), np.uint8)
    for slope, intercept in lines:
        for y in range(ROI_TOP, 240):
            x = int(round((y - intercept) / slope))
            if 0 <= x < 320:
                edges[y, x] = 255
    return edges


def test_a_flat_line_across_the_frame_is_not_paired_with_a_lane_it_crosses() -> None:
    """The grand tour's tiles world at 6 fps: a flat line across the frame was paired with the right
    tape, crossing it at row 123, and steered the car off the track. The camera's loose vanishing
    point lets the lines meet below the horizon, but not in the ROI."""
    hough = load_config(camera="smallcar").hough
    right, flat = (0.50, 13.6), (-0.519, 236.9)
    found = detect_lanes(_edges([right, flat]), hough, roi_top=ROI_TOP)
    assert found.left is None or found.right is None or (
        found.right.x_at(ROI_TOP) > found.left.x_at(ROI_TOP)), (found.left, found.right)


def test_a_vertical_streak_voted_at_the_bands_edge_is_no_lane_once_refitted() -> None:
    """The hall world: a ceiling light's streak in the polished floor, vertical in the image, up from the
    bottom row. Its pixels vote for a line at the band's steep edge (85 degrees); refitted on them, the
    line is vertical, outside the band, and no lane."""
    hough = load_config(camera="smallcar").hough
    edges = np.zeros((240, 320), np.uint8)
    edges[195:240, 100] = 255
    found = detect_lanes(edges, hough, roi_top=ROI_TOP)
    for line, band in ((found.left, hough.left_band_deg), (found.right, hough.right_band_deg)):
        assert line is None or band[0] <= line.angle_deg() <= band[1], line
