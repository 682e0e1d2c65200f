"""Our detector options in the stage cores, on synthetic frames: ridge and colour features, the pair
and vanishing-point searches, and their validation. The paper's defaults are covered by
tests/test_hough_core.py and tests/test_preprocess_core.py; here we check the new options do what
their docstrings say, and that leaving them at their defaults changes nothing."""

from __future__ import annotations

import math
from dataclasses import replace

import cv2
import numpy as np
import pytest

from lanepilot.base.config import load_config
from lanepilot.stages.hough.core import HoughParams, detect_lanes, lanes_from_segments
from lanepilot.stages.preprocess.core import (
    PreprocessParams,
    centreline_pixels,
    color_mask,
    preprocess,
    ridge_mask,
    run_centres,
)

W, H = 320, 240


def _road(vp: tuple[float, float] = (160.0, 100.0), bottom: tuple[float, float] = (40.0, 290.0)) -> np.ndarray:
    """A grey road with two bright 3-px lane lines meeting at ``vp``, and a dark shadow step."""
    image = np.full((H, W, 3), 90, np.uint8)
    image[:, 250:] = 40  # a shadow's edge: a step, not a line
    for xb in bottom:
        cv2.line(image, (int(vp[0]), int(vp[1])), (int(xb), H - 1), (230, 230, 230), 3, cv2.LINE_AA)
    return image


def test_paper_defaults_are_unchanged() -> None:
    pre, hough = PreprocessParams(), HoughParams()
    assert (pre.features, pre.clahe_clip, pre.yellow_weight, pre.roi_bottom_fraction) == ("canny", 0.0, 0.0, 1.0)
    assert hough.selection == "average"
    paper = load_config(None, preset="paper", camera="paper")
    assert paper.preprocess == PreprocessParams(**{**paper.preprocess.__dict__})
    assert paper.preprocess.features == "canny" and paper.hough.selection == "average"


def test_run_centres_keeps_runs_in_the_width_range() -> None:
    mask = np.zeros((3, 20), bool)
    mask[0, 2:5] = True  # width 3: centre 3
    mask[1, 0:12] = True  # width 12: too wide
    mask[2, 18:20] = True  # width 2 at the edge: centre 18
    out = run_centres(mask, 2, 6)
    assert np.argwhere(out).tolist() == [[0, 3], [2, 18]]


def test_run_centres_can_drop_runs_the_frame_cuts() -> None:
    mask = np.zeros((2, 20), bool)
    mask[0, 0:4] = True  # cut by the left edge
    mask[1, 8:11] = True
    assert np.argwhere(run_centres(mask, 2, 6, drop_cut=True)).tolist() == [[1, 9]]


def _band(slope: float, intercept: float, thickness: float) -> np.ndarray:
    """A straight tape ``y = slope * x + intercept`` of a vertical ``thickness`` on a 120x160 mask."""
    ys, xs = np.mgrid[0:120, 0:160]
    return np.abs(ys - (slope * xs + intercept)) <= thickness / 2


def test_centreline_follows_a_shallow_tape_that_rows_cannot_cut() -> None:
    mask = _band(0.2, 60.0, 12.0)  # 11 degrees: each row's run is about 60 px, far too wide
    assert not run_centres(mask, 1, 40, drop_cut=True).any()
    ys, xs = np.nonzero(centreline_pixels(mask, 1, 40))
    assert xs.size > 100
    assert np.abs(ys - (0.2 * xs + 60.0)).max() <= 1.0


def test_centreline_near_the_frame_edge_is_not_pulled_inwards() -> None:
    # A steep tape leaving through the left edge: rows at its exit are cut short and left out, so
    # the centres stay on the centreline instead of on the middle of the visible part.
    mask = _band(-2.0, 100.0, 30.0)
    ys, xs = np.nonzero(centreline_pixels(mask, 1, 40))
    assert xs.size > 40
    assert np.abs(ys - (-2.0 * xs + 100.0)).max() <= 1.5


def test_ridge_finds_lines_not_steps() -> None:
    gray = cv2.cvtColor(_road(), cv2.COLOR_BGR2GRAY)
    mask = ridge_mask(gray, PreprocessParams(features="ridge"))
    row = H - 20
    cols = np.flatnonzero(mask[row])
    assert cols.size > 0
    assert not np.any((cols > 245) & (cols < 255)), "the shadow's edge is a step and must not pass"
    dark = ridge_mask(255 - gray, PreprocessParams(features="ridge", ridge_polarity="dark"))
    assert np.array_equal(dark, mask)


def test_dots_pass_fainter_than_lines_but_streaks_do_not() -> None:
    gray = np.full((40, 60), 140, np.uint8)
    gray[10:13, 10:13] = 163  # a raised marker: 16 % above the road, 3 px square
    gray[:, 40:43] = 163  # a long streak as faint: a line, but below ridge_contrast
    lines = PreprocessParams(features="ridge", ridge_contrast=0.2)
    assert not ridge_mask(gray, lines).any()
    with_dots = ridge_mask(gray, PreprocessParams(features="ridge", ridge_contrast=0.2, dot_contrast=0.14))
    assert with_dots[11, 11] and not with_dots[:, 35:].any()


def test_yellow_ridge_finds_yellow_paint_on_pale_concrete() -> None:
    image = np.full((H, W, 3), (165, 175, 180), np.uint8)  # pale concrete, BGR
    image[:, 100:104] = (60, 190, 215)  # yellow paint: about as bright as the concrete in grey
    grey_only = PreprocessParams(features="ridge", ridge_contrast=0.2, yellow_weight=1.0)
    assert not preprocess(image, grey_only)[:, 95:110].any()
    assert preprocess(image, replace(grey_only, yellow_ridge=True))[H - 1, 95:110].any()


def test_color_mask_finds_tape_on_a_wooden_floor() -> None:
    floor = np.zeros((60, 80, 3), np.uint8)
    floor[:] = (40, 120, 220)  # orange wood (BGR)
    floor[:, 30:40] = (110, 110, 90)  # grey-teal tape
    mask = color_mask(floor, PreprocessParams(features="color"))
    assert mask[:, 30:40].all() and not mask[:, :30].any() and not mask[:, 40:].any()
    darker = color_mask(floor, PreprocessParams(features="color", color_darker=200.0))
    assert not darker.any()


def test_roi_bottom_masks_the_bonnet() -> None:
    edges = preprocess(_road(), PreprocessParams(features="ridge", roi_bottom_fraction=0.9))
    assert edges[int(0.9 * H) + 1 :].max() == 0
    assert edges[int(0.6 * H) : int(0.9 * H)].max() == 255


@pytest.mark.parametrize("selection", ["pair", "vp"])
def test_searches_find_the_lane_pair(selection: str) -> None:
    pre = PreprocessParams(features="ridge", roi_top_fraction=0.5, blur_kernel=3)
    hough = HoughParams(
        selection=selection, horizon_fraction=100 / (H - 1), left_band_deg=(-75.0, -15.0),
        right_band_deg=(15.0, 75.0), lane_width_range=(0.5, 1.2), threshold=10, min_line_length=10,
        max_line_gap=20, vp_tolerance=0.05, straddle=True,
    )
    found = detect_lanes(preprocess(_road(), pre), hough)
    assert found.left is not None and found.right is not None
    assert found.left.x_at(H - 1) == pytest.approx(40.0, abs=3.0)
    assert found.right.x_at(H - 1) == pytest.approx(290.0, abs=3.0)


@pytest.mark.parametrize("selection", ["pair", "vp"])
def test_lane_width_check_rejects_a_pair(selection: str) -> None:
    pre = PreprocessParams(features="ridge", roi_top_fraction=0.5)
    hough = HoughParams(
        selection=selection, horizon_fraction=100 / (H - 1), left_band_deg=(-75.0, -15.0),
        right_band_deg=(15.0, 75.0), lane_width_range=(0.1, 0.3), threshold=10, min_line_length=10,
        single_side=False,
    )
    found = detect_lanes(preprocess(_road(), pre), hough)
    assert found.left is None and found.right is None


def test_pair_leaves_out_an_outlier_that_averaging_takes_in() -> None:
    lane = [[40, 239, 130, 139]]  # the left lane
    stray = [[0, 200, 60, 160]]  # a stray in-band line far from it (a car's edge)
    right = [[290, 239, 190, 139]]
    segments = np.array(lane * 5 + stray + right, np.int32)
    paired = lanes_from_segments(segments, HoughParams(selection="pair", lane_width_range=(0.3, 1.2)), (H, W))
    averaged = lanes_from_segments(segments, HoughParams())
    assert paired.left is not None and averaged.left is not None
    assert paired.left.x_at(H - 1) == pytest.approx(40.0, abs=0.5)
    assert abs(averaged.left.x_at(H - 1) - 40.0) > 5.0


def test_straddle_demands_the_lane_under_the_camera() -> None:
    # A lane left of the camera: its lines meet the bottom row at -100 and 140, both left of the
    # centre column (160). It is a valid pair by angle and width, but not the lane the car is in.
    edges = np.zeros((H, W), np.uint8)
    for xb in (-100, 140):
        cv2.line(edges, (100, 100), (xb, H - 1), 255, 1)
    edges[:120] = 0
    common = dict(selection="vp", horizon_fraction=100 / (H - 1), left_band_deg=(-75.0, -10.0),
                  right_band_deg=(10.0, 85.0), lane_width_range=(0.2, 1.0), min_support=0.05,
                  single_side=False)
    loose = detect_lanes(edges, HoughParams(**common, straddle=False))
    assert loose.left is not None and loose.right is not None
    assert loose.right.x_at(H - 1) == pytest.approx(140.0, abs=3.0)
    strict = detect_lanes(edges, HoughParams(**common, straddle=True))
    assert strict.left is None and strict.right is None


@pytest.mark.parametrize(
    "kwargs",
    [
        {"selection": "best"},
        {"lane_width_range": (0.8, 0.2)},
        {"vp_range": (0.5, -0.1)},
        {"vp_range": (float("nan"), 0.5)},
        {"cluster_tolerance": 0.0},
        {"max_candidates": 0},
        {"horizon_fraction": 1.0},
    ],
)
def test_hough_validation(kwargs: dict) -> None:
    with pytest.raises(ValueError):
        HoughParams(**kwargs)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"features": "sobel"},
        {"ridge_polarity": "grey"},
        {"line_min_width_px": 5, "line_max_width_px": 4},
        {"clahe_clip": -1.0},
        {"roi_bottom_fraction": 0.4},
        {"color_min_distance": -1.0},
        {"dot_contrast": -0.1},
        {"dot_max_px": 0},
    ],
)
def test_preprocess_validation(kwargs: dict) -> None:
    with pytest.raises(ValueError):
        PreprocessParams(**kwargs)


def test_clahe_and_yellow_lift_run() -> None:
    image = _road()
    image[200:, 60:66] = (0, 200, 230)  # a yellow stripe, darker than white in grey
    plain = preprocess(image, PreprocessParams(features="ridge"))
    lifted = preprocess(image, PreprocessParams(features="ridge", yellow_weight=1.5, clahe_clip=2.0))
    assert lifted.dtype == np.uint8 and lifted.shape == plain.shape
    assert lifted[200:, 55:70].any()


def test_vp_grid_is_finer_than_the_scoring_tolerance() -> None:
    # The vanishing-point grid step is cluster_tolerance of the width; the refit must land well
    # inside the 3 % scoring tolerance even when the true point sits between two grid points.
    edges = np.zeros((H, W), np.uint8)
    vp = (163.7, 100.0)
    for xb in (35.0, 301.0):
        cv2.line(edges, (round(vp[0]), round(vp[1])), (round(xb), H - 1), 255, 1)
    edges[:110] = 0
    found = detect_lanes(edges, HoughParams(selection="vp", horizon_fraction=100 / (H - 1),
                                            left_band_deg=(-75.0, -10.0), right_band_deg=(10.0, 75.0)))
    assert found.left is not None and found.right is not None
    for line, xb in ((found.left, 35.0), (found.right, 301.0)):
        assert math.isclose(line.x_at(H - 1), xb, abs_tol=0.01 * W)


def test_vanishing_point_beside_the_frame_is_searched_when_asked() -> None:
    edges = np.zeros((H, W), np.uint8)
    cv2.line(edges, (-80, 60), (250, H - 1), 255, 1)  # a curve's near tape: it points left of the frame
    bands = {"left_band_deg": (-85.0, -15.0), "right_band_deg": (15.0, 85.0), "horizon_fraction": 0.3}
    beside = detect_lanes(edges, HoughParams(selection="vp", vp_range=(-0.5, 1.5), **bands))
    assert beside.right is not None and abs(beside.right.x_at(H - 1) - 250) < 3
