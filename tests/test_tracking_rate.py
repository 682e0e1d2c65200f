"""Tracking at any frame rate: the noises are per frame at ``noise_reference_fps``, scaled to the interval.

The default tracking settings were tuned at 6 fps. Applied per frame at 30 fps, they let a lane move
25 times as freely a second, and a track accepted a detection 55 px off after a few predicted frames.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from lanepilot.base.codec import Header
from lanepilot.base.config import load_config
from lanepilot.base.schema.tracking import TrackingParams
from lanepilot.stages.lanes import Line
from lanepilot.stages.tracking.core import LaneTracker, SideStatus
from lanepilot.stages.tracking.interval import MAX_INTERVAL_S, FrameInterval

W, H, TOP = 320, 240, 120
TOP_WIDTH, BOTTOM_WIDTH = 80.0, 300.0
REFERENCE_FPS = 6.0


def default_params() -> TrackingParams:
    """The tracking settings ``lanepilot run`` uses, so that these tests follow the product."""
    return load_config().tracking


def road(center: float) -> tuple[Line, Line]:
    left = Line.through(center - TOP_WIDTH / 2, TOP, center - BOTTOM_WIDTH / 2, H - 1)
    right = Line.through(center + TOP_WIDTH / 2, TOP, center + BOTTOM_WIDTH / 2, H - 1)
    return left, right


def shifted(line: Line, dx: float) -> Line:
    return Line.through(line.x_at(TOP) + dx, TOP, line.x_at(H - 1) + dx, H - 1)


def noisy(line: Line, rng: np.random.Generator, std: float) -> Line:
    return Line.through(line.x_at(TOP) + rng.normal(0, std), TOP, line.x_at(H - 1) + rng.normal(0, std), H - 1)


def test_the_reference_rate_gives_an_interval_of_exactly_one() -> None:
    clock = FrameInterval(REFERENCE_FPS, frame_rate=REFERENCE_FPS)
    assert [clock(Header(frame_id=k)) for k in range(5)] == [1.0] * 5


def test_a_fixed_rate_counts_frame_ids_and_a_dropped_frame_widens_the_step() -> None:
    clock = FrameInterval(REFERENCE_FPS, frame_rate=30.0)
    steps = [clock(Header(frame_id=k)) for k in (10, 11, 12, 14, 14)]
    assert steps == pytest.approx([0.2, 0.2, 0.2, 0.4, 0.2])


def test_a_self_paced_source_is_timed_by_its_capture_stamps_within_bounds() -> None:
    clock = FrameInterval(REFERENCE_FPS)
    stamps_ms = [0, 40, 80, 80, 5080]
    steps = [clock(Header(frame_id=k, capture_ns=ms * 1_000_000)) for k, ms in enumerate(stamps_ms)]
    assert steps == pytest.approx([1.0, 0.24, 0.24, 1.0, MAX_INTERVAL_S * REFERENCE_FPS])


def test_the_interval_is_the_only_change_at_the_reference_rate() -> None:
    """Given interval 1 explicitly, every output equals the update without one."""
    rng = np.random.default_rng(3)
    detections = [tuple(noisy(line, rng, 2.0) for line in road(150.0 + 3.0 * k)) for k in range(40)]
    a, b = (LaneTracker(default_params(), W, H, TOP) for _ in range(2))
    assert [a.update(*d) for d in detections] == [b.update(*d, interval=1.0) for d in detections]


def _after_predicted_frames(interval: float, fps: float) -> SideStatus:
    """A road held for 2 s at ``fps``; the left lane unseen for 4 frames; then seen 55 px off. The lane's
    own gate alone decides (the lane-width check, which would also reject a lane this much narrower, is off)."""
    t = LaneTracker(dataclasses.replace(default_params(), lane_width_tolerance=0.0), W, H, TOP)
    left, right = road(160.0)
    for _ in range(int(2 * fps)):
        t.update(left, right, interval)
    for _ in range(4):
        t.update(None, right, interval)
    return t.update(shifted(left, 55.0), right, interval).left_status


def test_at_30_fps_a_detection_far_off_after_predicted_frames_is_gated_out() -> None:
    assert _after_predicted_frames(REFERENCE_FPS / 30.0, 30.0) is SideStatus.REJECTED


def test_the_per_frame_noises_of_6_fps_applied_at_30_fps_would_accept_it() -> None:
    """What the tracker did before it was given the interval: the same frames, each read as 1/6 s."""
    assert _after_predicted_frames(1.0, 30.0) is SideStatus.MEASURED


@pytest.mark.parametrize("fps", [6.0, 15.0, 30.0, 60.0])
def test_a_lane_sweeping_into_a_turn_is_measured_at_every_rate(fps: float) -> None:
    """The road's centre accelerates at 60 px/s^2 for a second (a turn's entry seen at 320x240: 30 px
    in that second), then sweeps on at 60 px/s: every frame is measured at every rate, and the position
    follows within 6 px (the position filter lags an acceleration by about as much at every rate)."""
    t = LaneTracker(default_params(), W, H, TOP)
    rng = np.random.default_rng(int(fps))
    interval = REFERENCE_FPS / fps
    statuses, errors = [], []
    for k in range(int(2 * fps)):
        time_s = k / fps
        centre = 130.0 + 30.0 * min(time_s, 1.0) ** 2 + 60.0 * max(time_s - 1.0, 0.0)
        out = t.update(*(noisy(line, rng, 1.5) for line in road(centre)), interval=interval)
        statuses += [out.left_status, out.right_status]
        if time_s > 0.5 and out.position is not None:
            errors.append(abs(out.position - centre))
    starting = 2 * (t.params.reacquire_frames - 1)  # both sides' frames before their tracks start
    assert all(s is SideStatus.MEASURED for s in statuses[starting:]), statuses.count(SideStatus.REJECTED)
    assert errors and max(errors) < 6.0, max(errors)


def test_an_unmeasured_lane_keeps_its_speed_for_as_long_at_any_rate() -> None:
    """Half the speed kept per 6 fps frame is 1/64 kept per second, whatever the rate: after a third of
    a second unmeasured, a lane sweeping 24 px/s has moved 6 px at 6 fps, and within 1.5 px of that at
    30 fps (where the decay falls between steps differs). Kept per 30 fps frame, it would move 1.6 px."""
    moved = {}
    for fps in (6.0, 30.0):
        params = dataclasses.replace(default_params(), max_predict_frames=100)
        t = LaneTracker(params, W, H, TOP)
        interval, centre = REFERENCE_FPS / fps, 160.0
        for _ in range(int(3 * fps)):
            centre += 24.0 / fps
            t.update(*road(centre), interval=interval)
        for _ in range(round(fps / 3)):
            out = t.update(None, None, interval=interval)
        assert out.left is not None
        moved[fps] = out.left.x_at(TOP) - (centre - TOP_WIDTH / 2)
    assert moved[6.0] == pytest.approx(4.0 * (1 + 0.5), abs=1.0)
    assert moved[30.0] == pytest.approx(moved[6.0], abs=1.5)



def test_a_lane_leaving_the_side_is_judged_where_it_was_seen_not_at_the_bottom_row() -> None:
    """At 30 fps, a left lane seen from the ROI's top (x 75) to where it leaves the frame (row 180). A
    detection 2 px off at the top and 16 px off where it leaves is 30 px off at the bottom row, far
    outside the frame: its angle is a little off, the lane is where it was, and it passes the gate
    (it was gated out while the bottom row's x was taken as measured). 30 px off at the top row,
    inside the frame, a detection is gated out."""
    interval = REFERENCE_FPS / 30.0
    _, right = road(160.0)
    steady = Line.through(75.0, TOP, 0.0, 180.0)
    t = LaneTracker(default_params(), W, H, TOP)
    for _ in range(20):
        t.update(steady, right, interval)
    tilted = Line.through(75.0 + 2.0, TOP, 16.0, 180.0)
    assert tilted.x_at(H - 1) - steady.x_at(H - 1) == pytest.approx(29.8, abs=0.1)
    assert t.update(tilted, right, interval).left_status is SideStatus.MEASURED
    for _ in range(5):
        t.update(steady, right, interval)
    shifted_top = Line.through(75.0 + 30.0, TOP, 30.0, 180.0)
    assert t.update(shifted_top, right, interval).left_status is SideStatus.REJECTED
