"""The vp pair search's weak side: with a loose vanishing point it must be pinned by its own pixels."""

from __future__ import annotations

import numpy as np

from lanepilot.base.schema.hough import HoughParams
from lanepilot.stages.hough.core import detect_lanes

HORIZON = 40.0
ROI_TOP = 118


def _x_on(vanishing_x: float, bottom_x: float, y: float) -> float:
    return vanishing_x + (bottom_x - vanishing_x) * (y - HORIZON) / (239.0 - HORIZON)


def _map(right_rows: range) -> np.ndarray:
    """A clear left tape over the ROI, and the right tape's pixels on ``right_rows`` only."""
    edges = np.zeros((240, 320), np.uint8)
    for y in range(ROI_TOP, 240):
        edges[y, int(round(_x_on(160.0, 20.0, y)))] = 255
    for y in right_rows:
        edges[y, int(round(_x_on(160.0, 300.0, y)))] = 255
    return edges


def _params(vp_tolerance: float) -> HoughParams:
    return HoughParams(selection="vp", horizon_fraction=HORIZON / 239.0, vp_range=(-0.5, 1.5),
                       vp_tolerance=vp_tolerance, lane_width_range=(0.7, 1.2), left_band_deg=(-80.0, -15.0),
                       right_band_deg=(15.0, 80.0), straddle=True, min_support=0.04, cluster_tolerance=0.025,
                       orientation_tolerance_deg=30.0)


def test_a_stub_at_the_roi_top_is_no_partner_when_the_lines_may_not_share_a_vanishing_point() -> None:
    stub = _map(range(ROI_TOP, ROI_TOP + 9))  # where a tape ends at the ROI's top: 9 rows
    loose = detect_lanes(stub, _params(vp_tolerance=1.0), roi_top=ROI_TOP)
    shared = detect_lanes(stub, _params(vp_tolerance=0.03), roi_top=ROI_TOP)
    assert loose.left is not None and loose.right is None
    # With a shared vanishing point the same stub still makes the pair: the point pins it down.
    assert shared.left is not None and shared.right is not None
    assert abs(shared.right.x_at(239.0) - 300.0) < 10.0


def test_a_faint_but_long_weak_side_is_still_a_partner() -> None:
    faint = _map(range(ROI_TOP, 240, 12))  # ten pixels spread down the whole ROI
    found = detect_lanes(faint, _params(vp_tolerance=1.0), roi_top=ROI_TOP)
    assert found.left is not None and found.right is not None
    assert abs(found.right.x_at(239.0) - 300.0) < 10.0
