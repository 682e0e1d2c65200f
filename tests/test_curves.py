"""Curved lanes: the Curve's geometry, growing one from pixels, the message that carries it, and tracking it."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from lanepilot.base.codec import DecodeError
from lanepilot.base.messages import EARLIER_LAYOUTS, Edges, Lanes, _LanesV1
from lanepilot.base.schema.hough import HoughParams
from lanepilot.base.schema.tracking import TrackingParams
from lanepilot.launch.recording import from_record, to_record
from lanepilot.stages.hough.core import detect_lanes
from lanepilot.stages.hough.curves import Curve, fit_curve, grow_curve
from lanepilot.stages.hough.step import HoughStep
from lanepilot.stages.lanes import Line
from lanepilot.stages.tracking.core import LaneTracker
from lanepilot.stages.tracking.step import TrackingStep

ROWS = (120.0, 239.0)


def _parabola(x0: float, x1: float, bow: float, ys: np.ndarray) -> np.ndarray:
    s = (ys - ROWS[0]) / (ROWS[1] - ROWS[0])
    return (1 - s) * x0 + s * x1 + 4 * bow * s * (1 - s)


def test_curve_is_its_chord_at_the_rows_and_bows_between() -> None:
    curve = Curve.from_rows(100.0, 20.0, 12.0, *ROWS)
    assert curve.x_at(ROWS[0]) == pytest.approx(100.0) and curve.x_at(ROWS[1]) == pytest.approx(20.0)
    assert Line.x_at(curve, ROWS[0]) == pytest.approx(100.0), "the Line a reader sees is the chord"
    mid = 0.5 * sum(ROWS)
    assert curve.x_at(mid) == pytest.approx(60.0 + 12.0)
    ys = np.linspace(100, 239, 9)
    assert np.allclose(curve.xs_at(ys), _parabola(100.0, 20.0, 12.0, ys))
    other = curve.reframed(150.0, 230.0)
    assert np.allclose([other.x_at(y) for y in ys], [curve.x_at(y) for y in ys]), "the same quadratic"
    assert Curve.of(Line(-1.0, 300.0), *ROWS).bow == 0.0


def test_fit_keeps_the_bow_inside_its_bound() -> None:
    ys = np.arange(120.0, 240.0)
    xs = _parabola(100.0, 20.0, 30.0, ys)
    free = fit_curve(xs, ys, np.ones_like(ys), *ROWS, bow_std=50.0, max_bow=100.0)
    assert free == pytest.approx((100.0, 20.0, 30.0), abs=0.5)
    bounded = fit_curve(xs, ys, np.ones_like(ys), *ROWS, bow_std=50.0, max_bow=10.0)
    assert bounded[2] == pytest.approx(10.0)


def _pixels(xs: np.ndarray, ys: np.ndarray, rng: np.random.Generator, clutter: int = 0) -> tuple[np.ndarray, ...]:
    noisy = xs + rng.normal(0.0, 0.7, xs.size)
    cx = rng.uniform(0, 320, clutter)
    cy = rng.uniform(ROWS[0], ROWS[1], clutter)
    all_x, all_y = np.concatenate([noisy, cx]), np.concatenate([ys, cy])
    order = np.argsort(all_y, kind="stable")
    return all_x[order], all_y[order]


def test_grow_follows_a_bending_tape_from_a_straight_start_through_clutter() -> None:
    rng = np.random.default_rng(3)
    ys = np.arange(120.0, 240.0)
    truth = _parabola(180.0, 20.0, -25.0, ys)
    xs, yy = _pixels(truth, ys, rng, clutter=150)
    near_car = Line.through(truth[-1], 239.0, truth[-40], ys[-40])  # the straight pair's line, fitted near the car
    curve = grow_curve(xs, yy, near_car, ROWS, horizon=40.0, reach=16.0, max_bow=64.0, bow_std=32.0)
    assert curve is not None
    assert np.max(np.abs(curve.xs_at(ys) - truth)) < 2.0
    assert abs(near_car.x_at(120.0) - truth[0]) > 10.0, "the straight line alone misses the far rows"


def test_a_straight_tape_stays_straight() -> None:
    rng = np.random.default_rng(5)
    ys = np.arange(120.0, 240.0)
    truth = _parabola(180.0, 20.0, 0.0, ys)
    xs, yy = _pixels(truth, ys, rng, clutter=60)
    line = Line.through(180.0, 120.0, 20.0, 239.0)
    assert grow_curve(xs, yy, line, ROWS, horizon=40.0, reach=16.0, max_bow=64.0, bow_std=32.0) is None, (
        "noise does not earn a bow: the voted line stands")


def _drawn(points_left: np.ndarray, points_right: np.ndarray) -> np.ndarray:
    edges = np.zeros((240, 320), np.uint8)
    for pts in (points_left, points_right):
        cv2.polylines(edges, [pts.astype(np.int32).reshape(-1, 1, 2)], False, 255, 1)
    edges[:120] = 0
    return edges


def test_detector_returns_curves_only_with_the_curve_model() -> None:
    ys = np.arange(60.0, 240.0)
    left = np.column_stack([_parabola(120.0, -20.0, -20.0, ys), ys])
    right = np.column_stack([_parabola(200.0, 330.0, -20.0, ys), ys])
    edges = _drawn(left, right)
    base = dict(selection="vp", horizon_fraction=0.2, vp_range=(-0.5, 1.5), vp_tolerance=1.0,
                lane_width_range=(0.8, 1.5), left_band_deg=(-85.0, -15.0), right_band_deg=(15.0, 85.0),
                straddle=True, min_support=0.02)
    straight = detect_lanes(edges, HoughParams(**base), roi_top=120)
    curved = detect_lanes(edges, HoughParams(**base, lane_model="curve", curve_max_bow=0.2), roi_top=120)
    assert not isinstance(straight.left, Curve) and isinstance(curved.left, Curve)
    rows = np.arange(125.0, 235.0, 10.0)
    for side, truth in (("left", left), ("right", right)):
        want = np.interp(rows, truth[:, 1], truth[:, 0])
        got_curved = np.array([getattr(curved, side).x_at(y) for y in rows])
        got_straight = np.array([getattr(straight, side).x_at(y) for y in rows])
        assert np.max(np.abs(got_curved - want)) < 2.0
        assert np.max(np.abs(got_straight - want)) > np.max(np.abs(got_curved - want))


def test_lanes_message_carries_the_bow_and_reads_version_1() -> None:
    curve = Curve.from_rows(100.0, 20.0, 12.0, *ROWS)
    edges = Edges.pack(np.zeros((240, 320), np.uint8), 0, roi_top=120)
    step = HoughStep(HoughParams())
    msg = step(edges)
    assert msg.left_bow is None and msg.right_bow is None
    lanes = Lanes(width=320, height=240, roi_top=120, left_slope=curve.slope, left_intercept=curve.intercept,
                  left_bow=curve.bow)
    back = Lanes.decode(lanes.encode())
    assert back.left_bow == pytest.approx(12.0) and back.right_bow is None
    old = _LanesV1(width=320, height=240, roi_top=120, left_slope=-1.0, left_intercept=250.0,
                   segments=np.arange(8, dtype=np.int16).tobytes())
    read = Lanes.decode(old.encode())
    assert read.left_slope == -1.0 and read.left_bow is None
    assert np.array_equal(np.frombuffer(read.segments, np.int16), np.arange(8))
    # A recording of version 1 (the blob's length inserted after the fixed fields) reads back the same.
    recorded = to_record(_LanesV1.SPEC, old.encode())
    assert from_record(Lanes.SPEC, recorded) == old.encode()
    assert EARLIER_LAYOUTS[(3, 1)] is _LanesV1.SPEC
    wrong = bytearray(lanes.encode())
    wrong[3] = 9
    with pytest.raises(DecodeError, match="version"):
        Lanes.decode(bytes(wrong))


def test_tracking_follows_a_curve_and_its_bow() -> None:
    params = TrackingParams(start_stopped=False)
    tracker = LaneTracker(params, 320, 240, 120)
    out = None
    for k in range(12):
        bow = 5.0 + 2.0 * k  # the bend grows as the car enters a turn
        left = Curve.from_rows(110.0, -10.0, bow, *ROWS)
        right = Curve.from_rows(210.0, 330.0, bow, *ROWS)
        out = tracker.update(left, right)
    assert out is not None and isinstance(out.left, Curve) and isinstance(out.right, Curve)
    assert out.left.reframed(*ROWS).bow == pytest.approx(27.0, abs=4.0)
    assert out.position_raw == pytest.approx(160.0, abs=0.5), "the position is the chords' at the ROI's top row"
    straight = LaneTracker(params, 320, 240, 120)
    for _ in range(4):
        plain = straight.update(Line.through(110.0, 120.0, -10.0, 239.0), Line.through(210.0, 120.0, 330.0, 239.0))
    assert not isinstance(plain.left, Curve), "straight detections track as straight lines"


def test_tracking_step_reads_the_bow_from_the_message() -> None:
    step = TrackingStep(TrackingParams(start_stopped=False))
    curve = Curve.from_rows(110.0, -10.0, 15.0, *ROWS)
    other = Curve.from_rows(210.0, 330.0, 15.0, *ROWS)
    for _ in range(4):
        lanes = Lanes(width=320, height=240, roi_top=120, left_slope=curve.slope, left_intercept=curve.intercept,
                      left_bow=curve.bow, right_slope=other.slope, right_intercept=other.intercept,
                      right_bow=other.bow)
        steering = step(lanes)
    assert steering.position == pytest.approx(160.0, abs=0.5)
    assert math.isfinite(steering.left_slope or math.nan)
