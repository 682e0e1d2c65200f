"""Tracking one line (issue 17): the pair's Kalman, PAA, stop-after-8 and resume rules, dash gaps
bridged from history up to ``max_predict_frames`` and the line lost after that bound."""

from __future__ import annotations

import numpy as np
import pytest

from lanepilot.base.layouts import SteeringV1
from lanepilot.base.messages import SIDE_STATUSES, Lanes, Steering
from lanepilot.base.protocol import position_to_value
from lanepilot.base.schema.lanes import LANE_MODELS
from lanepilot.stages.lanes import Line
from lanepilot.stages.tracking.centre import CentreEdgeTracker, CentreTracker, make_tracker
from lanepilot.stages.tracking.core import LaneTracker, SideStatus, TrackingParams
from lanepilot.stages.tracking.step import TrackingStep

W, H, TOP = 320, 240, 120


def line(x_top: float, x_bottom: float | None = None) -> Line:
    """A centre line through x_top at the ROI's top row and x_bottom (default: the same x) at the bottom."""
    x_bottom = x_top if x_bottom is None else x_bottom
    if x_bottom == x_top:
        x_bottom += 1e-3  # nearly vertical: y = m*x + b holds no vertical line
    return Line.through(x_top, TOP, x_bottom, H - 1)


def tracker(offset: float = 0.0, **overrides: object) -> CentreTracker:
    return CentreTracker(TrackingParams(**overrides), W, H, TOP, offset)  # type: ignore[arg-type]


def test_a_steady_line_resumes_after_three_frames_and_steers_to_it() -> None:
    t = tracker()
    outs = [t.update(line(150.0)) for _ in range(10)]
    # start_stopped; the track starts on the 2nd agreeing detection; 3 measured frames resume.
    assert [o.stop for o in outs[:5]] == [True, True, True, False, False]
    assert outs[0].centre_status is SideStatus.LOST
    last = outs[-1]
    assert last.centre_status is SideStatus.MEASURED and last.model == "centre"
    assert last.position == pytest.approx(150.0, abs=0.01) and last.setpoint == 160.0
    assert last.left is None and last.right is None


def test_the_offset_shifts_the_position_so_the_image_centre_is_on_target() -> None:
    t = tracker(offset=-0.1)  # the line kept 32 px left of the image centre
    out = [t.update(line(128.0)) for _ in range(5)][-1]
    assert out.position == pytest.approx(160.0, abs=0.01) and out.centre_offset == pytest.approx(-32.0)
    assert position_to_value(out.position, W) == 50


def test_dash_gaps_are_bridged_from_history() -> None:
    """Three frames of a dash, then four with none, over and over, while the line drifts right."""
    t = tracker()
    rng = np.random.default_rng(3)
    statuses, errors, stops = [], [], []
    for k in range(70):
        truth = 140.0 + 0.5 * k
        seen = k % 7 < 3
        out = t.update(line(truth + rng.normal(0, 0.5)) if seen else None)
        statuses.append(out.centre_status)
        if k >= 10:
            stops.append(out.stop)
            assert out.position is not None and out.centre is not None
            errors.append(abs(out.position - truth))
    assert SideStatus.PREDICTED in statuses and SideStatus.LOST not in statuses[3:]
    assert not any(stops)
    assert max(errors) < 3.0


def test_the_line_is_lost_after_the_bound_and_the_car_stops() -> None:
    t = tracker(max_predict_frames=5, stop_after_frames=8)
    for _ in range(6):
        t.update(line(160.0))
    outs = [t.update(None) for _ in range(10)]
    assert [o.centre_status for o in outs[:5]] == [SideStatus.PREDICTED] * 5
    assert outs[5].centre_status is SideStatus.LOST and outs[5].centre is None and outs[5].position is None
    assert [o.stop for o in outs].index(True) == 7  # the 8th frame without a measured line
    assert outs[-1].position_paa is None and outs[-1].position_kalman is None
    back = [t.update(line(170.0)) for _ in range(6)]
    assert [o.stop for o in back].index(False) == 3  # reacquired (2 agreeing), then 3 measured to resume
    assert back[-1].position == pytest.approx(170.0, abs=0.5)


def test_paa_is_the_mean_of_the_last_eight_positions() -> None:
    t = tracker(smoothing="paa", start_stopped=False)
    xs = [150.0 + 2 * k for k in range(12)]
    outs = [t.update(line(x)) for x in xs]
    assert outs[-1].position == pytest.approx(np.mean(xs[-8:]), abs=0.05)
    assert outs[-1].position_raw == pytest.approx(xs[-1], abs=0.05)


def test_a_false_detection_is_gated_out() -> None:
    t = tracker(start_stopped=False)
    for _ in range(10):
        t.update(line(160.0))
    out = t.update(line(260.0, 300.0))
    assert out.centre_status is SideStatus.REJECTED and out.position == pytest.approx(160.0, abs=1.0)


def test_the_factory_picks_each_models_tracker() -> None:
    params = TrackingParams()
    assert isinstance(make_tracker("centre", params, W, H, TOP), CentreTracker)
    assert isinstance(make_tracker("centre+edge", params, W, H, TOP), CentreEdgeTracker)
    assert type(make_tracker("pair", params, W, H, TOP)) is LaneTracker
    with pytest.raises(ValueError, match="lane model"):
        make_tracker("triple", params, W, H, TOP)


def _lanes(model: str, centre: Line | None = None, left: Line | None = None, right: Line | None = None) -> Lanes:
    def parts(name: str, value: Line | None) -> dict[str, float | None]:
        if value is None:
            return {f"{name}_slope": None, f"{name}_intercept": None}
        return {f"{name}_slope": value.slope, f"{name}_intercept": value.intercept}
    return Lanes(width=W, height=H, roi_top=TOP, model=LANE_MODELS.index(model),
                 **parts("centre", centre), **parts("left", left), **parts("right", right))


def test_the_step_tracks_the_model_the_lanes_message_names() -> None:
    step = TrackingStep(TrackingParams(), centre_offset=0.05)
    msgs = [Steering.decode(step(Lanes.decode(_lanes("centre", centre=line(176.0)).encode())).encode())
            for _ in range(5)]
    last = msgs[-1]
    assert LANE_MODELS[last.model] == "centre" and SIDE_STATUSES[last.centre_status] == "measured"
    assert last.position == pytest.approx(160.0, abs=0.01) and not last.stop
    assert last.centre_offset == pytest.approx(16.0) and last.left_slope is None
    assert (TOP - last.centre_intercept) / last.centre_slope == pytest.approx(176.0, abs=0.01)  # type: ignore[operator]


def test_centre_and_edge_steer_between_them_and_report_the_centre_line() -> None:
    step = TrackingStep(TrackingParams())
    centre, edge = Line.through(120.0, TOP, 0.0, H - 1), Line.through(220.0, TOP, 330.0, H - 1)
    last = [step(_lanes("centre+edge", centre=centre, left=centre, right=edge)) for _ in range(5)][-1]
    assert LANE_MODELS[last.model] == "centre+edge" and not last.stop
    assert last.position == pytest.approx(170.0, abs=0.01)
    assert (last.centre_slope, last.centre_intercept) == (last.left_slope, last.left_intercept)
    assert SIDE_STATUSES[last.centre_status] == "measured" and last.centre_offset is None


def test_a_version_1_steering_message_still_decodes_as_a_pair() -> None:
    old = SteeringV1(width=W, height=H, roi_top=TOP, left_slope=-1.0, left_intercept=300.0, position=150.0,
                     stop=False, left_status=1)
    back = Steering.decode(old.encode())
    assert back.position == 150.0 and back.left_slope == -1.0 and back.stop is False
    assert back.model == 0 and back.centre_slope is None and back.centre_status == 0
    new = Steering(width=W, height=H, model=1, centre_slope=50.0, centre_intercept=-7000.0, centre_status=1,
                   centre_offset=-8.0)
    again = Steering.decode(new.encode())
    assert (again.model, again.centre_slope, again.centre_offset) == (1, 50.0, -8.0)
