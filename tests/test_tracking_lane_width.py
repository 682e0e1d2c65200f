"""A detection must keep the lane width that the other side's prediction gives, alone or in a pair."""

from __future__ import annotations

import dataclasses

from lanepilot.base.config import load_config
from lanepilot.stages.lanes import Line
from lanepilot.stages.tracking.core import LaneTracker, SideStatus, TrackOutput
from tests.test_tracking_core import TOP, TOP_WIDTH, H, W, road


def _tracker(tolerance: float | None = None) -> LaneTracker:
    params = load_config().tracking  # the default preset's tracking, whose 6 fps gate is wide
    if tolerance is not None:
        params = dataclasses.replace(params, lane_width_tolerance=tolerance)
    tracker = LaneTracker(params, W, H, TOP)
    for _ in range(10):
        tracker.update(*road(160.0))
    return tracker


def _left_moved_at_top(dx: float) -> Line:
    left, _ = road(160.0)
    return Line.through(left.x_at(TOP) + dx, TOP, left.x_at(H - 1), H - 1)


def _lone_left(tracker: LaneTracker, dx: float) -> TrackOutput:
    return tracker.update(_left_moved_at_top(dx), None)


def test_the_default_preset_checks_the_width() -> None:
    assert load_config().tracking.lane_width_tolerance > 0


def test_a_lone_detection_that_narrows_the_lane_by_a_third_is_gated_out() -> None:
    narrowing = 0.35 * TOP_WIDTH
    out = _lone_left(_tracker(), narrowing)
    assert out.left_status is SideStatus.REJECTED
    assert abs(out.position - 160.0) < 0.5, out.position
    unchecked = _lone_left(_tracker(tolerance=0.0), narrowing)
    assert unchecked.left_status is SideStatus.MEASURED, "the lane's own gate passes it: the test needs that"
    assert unchecked.position > 163.0


def test_a_lone_detection_that_keeps_the_width_is_measured() -> None:
    out = _lone_left(_tracker(), 0.1 * TOP_WIDTH)
    assert out.left_status is SideStatus.MEASURED


def test_a_lane_that_widens_by_more_than_the_tolerance_is_gated_out_too() -> None:
    out = _lone_left(_tracker(tolerance=0.1), -0.15 * TOP_WIDTH)
    assert out.left_status is SideStatus.REJECTED
    assert _lone_left(_tracker(tolerance=0.2), -0.15 * TOP_WIDTH).left_status is SideStatus.MEASURED


def test_beside_a_lost_side_nothing_is_checked() -> None:
    tracker = _tracker()
    left, _ = road(160.0)
    for _ in range(load_config().tracking.max_predict_frames + 1):
        tracker.update(left, None)
    assert tracker.right.line is None, "the right side must be lost for this test"
    assert _lone_left(tracker, 0.35 * TOP_WIDTH).left_status is SideStatus.MEASURED


def test_of_a_pair_only_the_side_that_jumped_is_gated_out() -> None:
    """The carpet world at 6 fps: a pair whose left line had jumped a third of the lane inwards, while
    its right line stayed, was measured on both sides; the left track then ran off with the jump."""
    _, right = road(160.0)
    out = _tracker().update(_left_moved_at_top(0.38 * TOP_WIDTH), right)
    assert out.left_status is SideStatus.REJECTED and out.right_status is SideStatus.MEASURED
    assert abs(out.position - 160.0) < 0.5, out.position
    unchecked = _tracker(tolerance=0.0).update(_left_moved_at_top(0.38 * TOP_WIDTH), right)
    assert unchecked.left_status is SideStatus.MEASURED, "the lane's own gate passes it: the test needs that"

