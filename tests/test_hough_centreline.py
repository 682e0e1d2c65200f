"""The one-line lane models' finders (issue 17) on drawn frames, through the real preprocess stage.

Each frame is painted (tests/centreline_scenes.py) and turned into the default preset's feature map
(``contrast``: a band of any colour), so the finder sees what it sees on the car.
"""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np
import pytest

from lanepilot.base.messages import Edges, Lanes
from lanepilot.base.schema.lanes import LANE_MODELS
from lanepilot.stages.hough.core import detect_lanes
from lanepilot.stages.hough.curves import Curve
from lanepilot.stages.hough.step import HoughStep
from tests.centreline_scenes import BLUE, GREEN, WHITE, YELLOW, H, Painted, config, draw, features, horizon

CFG = config()
TOL_PX = 2.0


def _x(line: object, y: float) -> float:
    return float(line.x_at(y))  # type: ignore[attr-defined]


def _found(line: object, truth: Painted, top: int) -> None:
    assert line is not None
    for y in (top, (top + H - 1) / 2, H - 1):
        assert _x(line, y) == pytest.approx(truth.x_at(y, horizon(CFG)), abs=TOL_PX), y


def test_a_solid_line_under_the_camera_is_the_centre_line() -> None:
    truth = Painted(160, 160, WHITE)
    edges, top = features(draw([truth], CFG), CFG)
    found = detect_lanes(edges, CFG.hough, top, "centre")
    _found(found.centre, truth, top)
    assert found.left is None and found.right is None and found.n_centre > 0


def test_a_dashed_line_is_found_from_its_dashes() -> None:
    truth = Painted(160, 160, YELLOW, dash=(0.12, 0.12))
    edges, top = features(draw([truth], CFG), CFG)
    painted_rows = edges[top:, 150:171].any(axis=1)
    assert (~painted_rows).sum() > 0.3 * (H - top)  # the gaps are really there in the feature map
    _found(detect_lanes(edges, CFG.hough, top, "centre").centre, truth, top)


@pytest.mark.parametrize("truth", [
    Painted(220, 175, GREEN),
    Painted(140, 165, BLUE),
    Painted(110, 150, YELLOW, width_px=14),
], ids=["green, right and leaning", "blue, leaning left", "wide yellow, off centre"])
def test_lines_of_other_colours_and_places(truth: Painted) -> None:
    edges, top = features(draw([truth], CFG), CFG)
    _found(detect_lanes(edges, CFG.hough, top, "centre").centre, truth, top)


def test_the_line_nearest_the_centre_wins_over_a_brighter_edge_beside_it() -> None:
    centre, edge = Painted(160, 160, YELLOW, width_px=6), Painted(300, 160, WHITE, width_px=12)
    edges, top = features(draw([centre, edge], CFG), CFG)
    _found(detect_lanes(edges, CFG.hough, top, "centre").centre, centre, top)


@pytest.mark.parametrize(("offset", "chosen"), [(-0.025, 0), (0.025, 1), (0.0, None)])
def test_the_offset_picks_the_line_the_car_keeps_beside_it(offset: float, chosen: int | None) -> None:
    lines = [Painted(60, 160, WHITE), Painted(260, 160, WHITE)]
    image = draw(lines, CFG)
    edges, top = features(image, CFG)
    step = HoughStep(CFG.hough, "centre", offset)
    msg = step(Edges.pack(edges, 0, roi_top=top))
    if chosen is None:
        # Both lines are as far from the image centre: either may be chosen, but one of them is.
        assert msg.centre_slope is not None
        return
    truth = lines[chosen]
    x_top = (top - msg.centre_intercept) / msg.centre_slope  # type: ignore[operator]
    assert x_top == pytest.approx(truth.x_at(top, horizon(CFG)), abs=TOL_PX)


def test_an_empty_floor_has_no_centre_line() -> None:
    edges, top = features(draw([], CFG), CFG)
    for model in ("centre", "centre+edge"):
        found = detect_lanes(edges, CFG.hough, top, model)
        assert found.centre is None and found.left is None and found.right is None


def test_centre_and_edge_make_the_lane_between_them() -> None:
    centre = Painted(40, 160, YELLOW, dash=(0.12, 0.12))
    edge = Painted(300, 160, WHITE)
    far_edge = Painted(-200, 160, WHITE)  # the other lane's edge, beyond the centre line
    edges, top = features(draw([far_edge, centre, edge], CFG), CFG)
    found = detect_lanes(edges, CFG.hough, top, "centre+edge")
    _found(found.left, centre, top)
    _found(found.right, edge, top)
    assert found.centre is found.left


def test_the_lanes_message_carries_the_model_and_the_line() -> None:
    truth = Painted(170, 160, GREEN)
    edges, top = features(draw([truth], CFG), CFG)
    msg = HoughStep(CFG.hough, "centre")(Edges.pack(edges, 0, roi_top=top))
    back = Lanes.decode(msg.encode())
    assert LANE_MODELS[back.model] == "centre" and back.n_centre == msg.n_centre > 0
    assert back.left_slope is None and back.right_slope is None
    x_bottom = (H - 1 - back.centre_intercept) / back.centre_slope  # type: ignore[operator]
    assert x_bottom == pytest.approx(170, abs=TOL_PX)
    assert len(np.frombuffer(back.segments, np.int16)) > 0  # the line is drawn for viewers


def test_the_pair_model_is_unchanged() -> None:
    lines = [Painted(20, 160, WHITE), Painted(300, 160, WHITE)]
    edges, top = features(draw(lines, CFG), CFG)
    msg = HoughStep(CFG.hough)(Edges.pack(edges, 0, roi_top=top))
    found = detect_lanes(edges, CFG.hough, top)
    assert msg.model == 0 and msg.centre_slope is None and found.centre is None
    assert found.left is not None and found.right is not None
    # The message carries each curve's chord from the ROI's top row: the same lane, to rounding.
    for side, line in (("left", found.left), ("right", found.right)):
        slope, intercept = getattr(msg, f"{side}_slope"), getattr(msg, f"{side}_intercept")
        for y in (top, H - 1):
            assert (y - intercept) / slope == pytest.approx(line.x_at(y), abs=1e-6)


def test_one_line_stays_straight_unless_its_model_is_curve() -> None:
    """The pair's lanes bend (``lane_model = "curve"``); one line's do only with ``centre_lane_model``."""
    image = draw([], CFG)
    rows = np.arange(int(horizon(CFG)) + 20, H)
    bend = 160 + 60 * ((H - 1 - rows) / (H - 1 - rows[0])) ** 2  # a line bending right towards the far end
    points = np.column_stack([bend, rows]).round().astype(np.int32)
    cv2.polylines(image, [points], False, WHITE, 8)
    edges, top = features(image, CFG)
    assert CFG.hough.lane_model == "curve" and CFG.hough.centre_lane_model == "line"
    straight = detect_lanes(edges, CFG.hough, top, "centre").centre
    bent = detect_lanes(edges, dataclasses.replace(CFG.hough, centre_lane_model="curve"), top, "centre").centre
    assert straight is not None and not isinstance(straight, Curve)
    assert isinstance(bent, Curve) and abs(bent.bow) > 2.0
