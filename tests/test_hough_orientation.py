"""The vote's orientation test: a pixel votes only for lines it lies along (stages/hough/orientation.py)."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from lanepilot.base.schema.hough import HoughParams
from lanepilot.stages.hough.core import detect_lanes
from lanepilot.stages.hough.orientation import lies_along, local_directions

HORIZON = 60.0
VANISHING_X = 160.0


@pytest.mark.parametrize("angle_deg", [0.0, 30.0, 60.0, 90.0, 120.0, 150.0])
def test_a_drawn_line_has_its_own_direction(angle_deg: float) -> None:
    edges = np.zeros((240, 320), np.uint8)
    dx, dy = math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))
    cv2.line(edges, (int(160 - 80 * dx), int(120 - 80 * dy)), (int(160 + 80 * dx), int(120 + 80 * dy)), 255, 1)
    ys, xs = np.nonzero(edges)
    middle = np.hypot(xs - 160.0, ys - 120.0) < 60
    cos2, sin2, coherent = local_directions(edges, ys[middle], xs[middle])
    assert coherent.all()
    turned = np.degrees(np.arctan2(sin2, cos2)) / 2.0
    error = (turned - angle_deg + 90.0) % 180.0 - 90.0
    assert np.max(np.abs(error)) < 3.0
    assert lies_along(cos2, sin2, np.full_like(cos2, dx), np.full_like(cos2, dy), 10.0).all()
    assert not lies_along(cos2, sin2, np.full_like(cos2, -dy), np.full_like(cos2, dx), 10.0).any()


def test_a_lone_dot_has_no_direction() -> None:
    edges = np.zeros((240, 320), np.uint8)
    edges[150, 100] = 255
    _, _, coherent = local_directions(edges, np.array([150]), np.array([100]))
    assert not coherent[0]


def _x_on(bottom_x: float, y: float) -> float:
    """x at row ``y`` of the line through the vanishing point that meets the bottom row at ``bottom_x``."""
    return VANISHING_X + (bottom_x - VANISHING_X) * (y - HORIZON) / (239.0 - HORIZON)


def _road_with_grain() -> np.ndarray:
    """A lane pair through one vanishing point, and grain: short dashes across the lane, strung along a
    false left line through the same vanishing point, more of them than the left tape has pixels."""
    edges = np.zeros((240, 320), np.uint8)
    for bottom_x in (40.0, 290.0):
        for y in range(100, 240):
            edges[y, int(round(_x_on(bottom_x, y)))] = 255
    for y in range(104, 240, 5):
        x = int(round(_x_on(100.0, y)))
        edges[y, x - 5:x + 6] = 255
    return edges


def test_grain_outvotes_the_tape_without_the_orientation_test_and_not_with_it() -> None:
    edges = _road_with_grain()
    base = dict(selection="vp", horizon_fraction=HORIZON / 239.0, vp_range=(0.3, 0.7), vp_tolerance=0.05,
                lane_width_range=(0.5, 1.0), left_band_deg=(-80.0, -15.0), right_band_deg=(15.0, 80.0),
                straddle=True, min_support=0.02, cluster_tolerance=0.02)
    blind = detect_lanes(edges, HoughParams(**base), roi_top=100)
    seeing = detect_lanes(edges, HoughParams(**base, orientation_tolerance_deg=30.0), roi_top=100)
    assert blind.left is not None and abs(blind.left.x_at(230.0) - _x_on(100.0, 230.0)) < 5.0
    assert seeing.left is not None and abs(seeing.left.x_at(230.0) - _x_on(40.0, 230.0)) < 3.0
    assert seeing.right is not None and abs(seeing.right.x_at(230.0) - _x_on(290.0, 230.0)) < 3.0


def test_the_tolerance_is_checked() -> None:
    with pytest.raises(ValueError, match="orientation_tolerance_deg"):
        HoughParams(orientation_tolerance_deg=95.0)
