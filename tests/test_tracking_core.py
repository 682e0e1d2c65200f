"""Tracking core: Kalman lane tracks, the gate, lane-width fallback, stop/resume, and smoothings."""

from __future__ import annotations

import numpy as np
import pytest

from lanepilot.stages.lanes import Line
from lanepilot.stages.tracking.core import LaneTracker, SideStatus, TrackingParams, TrackOutput

W, H, TOP = 320, 240, 120
TOP_WIDTH = 80.0  # lane width at the ROI's top row
BOTTOM_WIDTH = 300.0  # lane width at the bottom row; lanes at about -/+45 degrees


def road(center: float) -> tuple[Line, Line]:
    """Left and right lanes of a straight road whose centre at the ROI's top row is ``center``."""
    left = Line.through(center - TOP_WIDTH / 2, TOP, center - BOTTOM_WIDTH / 2, H - 1)
    right = Line.through(center + TOP_WIDTH / 2, TOP, center + BOTTOM_WIDTH / 2, H - 1)
    return left, right


def noisy(line: Line, rng: np.random.Generator, std: float = 1.5) -> Line:
    return Line.through(line.x_at(TOP) + rng.normal(0, std), TOP, line.x_at(H - 1) + rng.normal(0, std), H - 1)


def tracker(**overrides: object) -> LaneTracker:
    return LaneTracker(TrackingParams(**overrides), W, H, TOP)  # type: ignore[arg-type]


def warm_up(t: LaneTracker, center: float = 160.0, frames: int = 10) -> TrackOutput:
    out = None
    for _ in range(frames):
        out = t.update(*road(center))
    assert out is not None
    return out


def test_road_helper_is_inside_the_papers_bands() -> None:
    left, right = road(160.0)
    assert -50 <= left.angle_deg() <= -25
    assert 25 <= right.angle_deg() <= 55


def test_steady_road_is_measured_and_centred() -> None:
    out = warm_up(tracker())
    assert out.left_status == SideStatus.MEASURED and out.right_status == SideStatus.MEASURED
    assert out.position == pytest.approx(160.0, abs=0.01)
    assert out.setpoint == 160.0
    assert out.lane_width == pytest.approx(TOP_WIDTH, abs=0.01)
    assert not out.stop
    assert LaneTracker(TrackingParams(), 480, 270, 162).setpoint == 240.0


def test_kalman_rides_out_a_dropout() -> None:
    rng = np.random.default_rng(1)
    t = tracker()
    center = 150.0
    errors = []
    for k in range(60):
        center = 150.0 + 0.8 * k  # the car drifts steadily
        dropout = 30 <= k < 35
        left, right = (None, None) if dropout else (noisy(line, rng) for line in road(center))
        out = t.update(left, right)
        if dropout:
            assert out.left_status == SideStatus.PREDICTED and out.right_status == SideStatus.PREDICTED
            assert not out.stop
            errors.append(abs(out.position_kalman - center))
    # The tracks carry the drift through the gap: well within a couple of pixels, not frozen.
    frozen_error = 0.8 * 5
    assert max(errors) < 3.0
    assert max(errors) < frozen_error
    assert out.left_status == SideStatus.MEASURED and out.right_status == SideStatus.MEASURED


def test_gross_outlier_is_gated_out() -> None:
    t = tracker()
    warm_up(t)
    true_left, true_right = road(160.0)
    outlier = Line.through(true_left.x_at(TOP) + 70, TOP, true_left.x_at(H - 1) + 40, H - 1)
    out = t.update(outlier, true_right)
    assert out.left_status == SideStatus.REJECTED
    assert out.right_status == SideStatus.MEASURED
    assert out.left is not None and out.left.x_at(TOP) == pytest.approx(true_left.x_at(TOP), abs=1.0)
    assert out.position_raw == pytest.approx(160.0, abs=1.0)
    # A small, plausible change is not rejected.
    nudged = Line.through(true_left.x_at(TOP) + 2, TOP, true_left.x_at(H - 1) + 2, H - 1)
    assert t.update(nudged, true_right).left_status == SideStatus.MEASURED


def test_missing_side_beyond_budget_uses_lane_width() -> None:
    params = TrackingParams()
    t = LaneTracker(params, W, H, TOP)
    warm_up(t, center=160.0)
    statuses = []
    for k in range(20):
        center = 160.0 - 1.0 * k
        left, _ = road(center)
        out = t.update(left, None)
        statuses.append(out.right_status)
        if k >= params.max_predict_frames:
            assert out.right is None
            # Position from the left lane plus half the recent width.
            assert out.left is not None and out.lane_width is not None
            assert out.position_raw == pytest.approx(out.left.x_at(TOP) + out.lane_width / 2, abs=1e-9)
            assert out.position_raw == pytest.approx(center, abs=0.5)
        assert not out.stop
    assert statuses[: params.max_predict_frames] == [SideStatus.PREDICTED] * params.max_predict_frames
    assert statuses[params.max_predict_frames :] == [SideStatus.LOST] * (20 - params.max_predict_frames)
    assert out.lane_width == pytest.approx(TOP_WIDTH, abs=0.01)
    # The right lane comes back and is re-acquired within the re-acquisition window.
    back = [t.update(*road(140.0)).right_status for _ in range(params.reacquire_frames + 1)]
    assert back[-1] == SideStatus.MEASURED
    assert SideStatus.MEASURED in back[: params.reacquire_frames]


def test_stop_after_eight_no_lane_frames_and_resume_after_three_with_both() -> None:
    params = TrackingParams()
    t = LaneTracker(params, W, H, TOP)
    warm_up(t)
    stops = [t.update(None, None).stop for _ in range(12)]
    assert stops == [False] * 7 + [True] * 5
    # One side only keeps it stopped.
    for _ in range(6):
        assert t.update(road(160.0)[0], None).stop
    # Both sides: stopped until the third consecutive frame with both measured.
    both = 0
    for _ in range(10):
        out = t.update(*road(160.0))
        both_measured = out.left_status == SideStatus.MEASURED and out.right_status == SideStatus.MEASURED
        both = both + 1 if both_measured else 0
        assert out.stop == (both < params.resume_after_frames)
        if not out.stop:
            break
    assert not out.stop and both == params.resume_after_frames


def test_resume_count_restarts_when_a_side_drops() -> None:
    t = tracker()
    warm_up(t)
    for _ in range(8):
        t.update(None, None)
    left, right = road(160.0)
    seq = [(left, right), (left, right), (left, None), (left, right), (left, right), (left, right)]
    outs = [t.update(a, b) for a, b in seq]
    # Two frames with both, a break, then three with both: only the third of those resumes.
    assert [o.stop for o in outs] == [True, True, True, True, True, False]
    assert outs[2].right_status == SideStatus.PREDICTED
    assert t.update(left, None).stop is False, "one side missing while driving does not stop"


def test_starts_stopped_until_both_lanes_seen() -> None:
    t = tracker()
    first = t.update(*road(160.0))
    assert first.stop
    assert tracker(start_stopped=False).update(None, None).stop is False


def test_paa_is_mean_of_last_eight_or_fewer_at_start() -> None:
    rng = np.random.default_rng(2)
    t = tracker(smoothing="paa")
    raws: list[float] = []
    for k in range(20):
        out = t.update(*(noisy(line, rng, 3.0) for line in road(140.0 + 2.0 * k)))
        if out.position_raw is None:
            assert out.position_paa is None
            continue
        raws.append(out.position_raw)
        window = raws[-8:]
        assert out.position_paa == pytest.approx(sum(window) / len(window))
        assert out.position == out.position_paa
    assert len(raws) >= 12


def test_all_three_smoothings_reported_and_choice_drives() -> None:
    rng = np.random.default_rng(3)
    for smoothing in ("none", "paa", "kalman"):
        t = tracker(smoothing=smoothing)
        for k in range(15):
            out = t.update(*(noisy(line, rng, 3.0) for line in road(150.0 + k)))
        assert out.smoothing == smoothing
        assert None not in (out.position_raw, out.position_paa, out.position_kalman)
        expected = {"none": out.position_raw, "paa": out.position_paa, "kalman": out.position_kalman}
        assert out.position == expected[smoothing]
    assert TrackingParams().smoothing == "kalman"
    with pytest.raises(ValueError):
        TrackingParams(smoothing="median")


def test_kalman_position_has_no_lag_unlike_paa() -> None:
    t = tracker()
    for k in range(40):
        center = 120.0 + 2.0 * k
        out = t.update(*road(center))
    # PAA of the last 8 lags by 3.5 frames (7 px at 2 px/frame); the Kalman posterior does not.
    assert abs(out.position_paa - center) == pytest.approx(7.0, abs=1.0)
    assert abs(out.position_kalman - center) < 1.0


def test_reacquires_after_a_jump() -> None:
    params = TrackingParams()
    t = LaneTracker(params, W, H, TOP)
    warm_up(t, center=100.0)
    # The lanes jump 70 px (the filter's tracks are now far off) and keep moving 3 px a frame.
    truth = [170.0 + 3.0 * k for k in range(25)]
    outs = [t.update(*road(c)) for c in truth]
    assert outs[0].left_status == SideStatus.REJECTED and outs[0].right_status == SideStatus.REJECTED
    first_measured = next(i for i, o in enumerate(outs) if o.left_status == SideStatus.MEASURED)
    # Gated out while the detections agree with each other, then re-initialised: the filter was wrong.
    assert first_measured == params.restart_after_rejected - 1
    assert all(o.left_status == SideStatus.REJECTED for o in outs[:first_measured])
    for out, centre in zip(outs[first_measured:], truth[first_measured:], strict=True):
        assert out.left_status == SideStatus.MEASURED and out.right_status == SideStatus.MEASURED
        assert out.position_raw == pytest.approx(centre, abs=0.5), "re-initialised with the lanes' motion"
    final = outs[-1]
    assert not final.stop
    assert final.position == pytest.approx(truth[-1], abs=0.5)
    assert final.lane_width == pytest.approx(TOP_WIDTH, abs=0.5)


def test_a_lane_that_reverses_faster_than_the_filter_is_followed_not_lost() -> None:
    """An S-bend at 6 fps: the lanes sweep right, then back left ever faster. The constant-velocity
    prediction runs on to the right and gates the detections out; agreeing ones restart the tracks."""
    t = tracker()
    warm_up(t, center=160.0)
    centres = [160.0 + 6.0 * k for k in range(1, 6)]
    centres += [centres[-1] - 3.0 * k * k for k in range(1, 7)] + [49.0]
    outs = [t.update(*road(c)) for c in centres]
    rejected = [i for i, o in enumerate(outs) if o.right_status == SideStatus.REJECTED]
    assert rejected, "the reversal must outrun the gate, or this tests nothing"
    assert len(rejected) < TrackingParams().restart_after_rejected
    assert not any(o.right_status == SideStatus.LOST or o.stop for o in outs)
    for out, centre in zip(outs[-4:], centres[-4:], strict=True):
        assert out.position_raw == pytest.approx(centre, abs=3.0)


def test_a_side_predicted_too_long_gives_way_to_the_measured_one() -> None:
    """A faint left line drifts for three frames, then vanishes; its prediction runs on with that drift.
    After ``predicted_side_frames`` frames the measured right line and the lane width place the car."""
    t = tracker()
    warm_up(t, center=160.0)
    right = road(160.0)[1]
    for k in range(1, 4):
        t.update(road(160.0 + 6.0 * k)[0], right)
    outs = [t.update(None, right) for _ in range(6)]
    limit = TrackingParams().predicted_side_frames
    assert all(o.left_status == SideStatus.PREDICTED for o in outs)
    drifting = [o.position_raw for o in outs[:limit]]
    assert drifting == sorted(drifting) and drifting[-1] > drifting[0], "first the prediction, drifting on"
    for out in outs[limit:]:
        assert out.lane_width is not None
        assert out.position_raw == pytest.approx(right.x_at(TOP) - out.lane_width / 2, abs=1e-6)
    assert t.left.line is not None, "the side is still predicted and drawn, only no longer trusted"


def test_lost_side_does_not_restart_on_inconsistent_detections() -> None:
    t = tracker()
    warm_up(t)
    for _ in range(12):
        t.update(road(160.0)[0], None)
    # Right detections that jump around frame to frame never agree, so the side stays lost.
    for k in range(6):
        right = road(160.0 + (40.0 if k % 2 else -40.0))[1]
        assert t.update(road(160.0)[0], right).right_status == SideStatus.LOST


def test_deterministic() -> None:
    def run() -> list[TrackOutput]:
        rng = np.random.default_rng(4)
        t = tracker()
        return [t.update(*(noisy(line, rng) for line in road(150.0 + k))) for k in range(30)]

    assert run() == run()


def test_prediction_that_leaves_the_frame_is_dropped() -> None:
    t = tracker(max_predict_frames=100)
    for k in range(20):
        t.update(*road(160.0 + 10.0 * k))  # moving right at 10 px a frame
    statuses = [t.update(None, None).right_status for _ in range(60)]
    assert statuses[0] == SideStatus.PREDICTED
    lost_at = statuses.index(SideStatus.LOST)
    # The right lane's bottom end (x = 500 now) passes 2 * width = 640 about 14 frames on, long before 100.
    assert 10 <= lost_at <= 18
    assert all(s == SideStatus.LOST for s in statuses[lost_at:])


@pytest.mark.parametrize("keep", [1.0, 0.5])
def test_an_unmeasured_lane_slows_by_the_speed_it_keeps(keep: float) -> None:
    """A road sweeping 4 px a frame, then both sides missing for five frames: the prediction carries the
    speed on undamped (20 px more); with half of it kept it travels 4 * (1 + 1/2 + 1/4 + 1/8 + 1/16)."""
    t = tracker(predicted_speed_keep=keep, max_predict_frames=8)
    centre = 160.0
    for _ in range(25):
        centre += 4.0
        out = t.update(*road(centre))
    assert out.left_status is SideStatus.MEASURED
    for _ in range(5):
        out = t.update(None, None)
    assert out.left is not None and out.left_status is SideStatus.PREDICTED
    moved = out.left.x_at(TOP) - (centre - TOP_WIDTH / 2)
    expected = 4.0 * sum(keep ** k for k in range(5))
    assert abs(moved - expected) < 1.5, (moved, expected)
