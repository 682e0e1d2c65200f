"""Hough core: the paper's angle bands, for both transforms, and the per-side averaging."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from lanepilot.stages.hough import core
from lanepilot.stages.hough.core import (
    HoughParams,
    classify,
    detect_lanes,
    lanes_from_rho_theta,
    lanes_from_segments,
    segment_angle_deg,
    segment_angles_deg,
    theta_band_deg,
)
from lanepilot.stages.preprocess.core import PreprocessParams, preprocess, roi_top_row

METHODS = ("probabilistic", "standard")


def _edge_line(angle_deg: float, length: float = 140.0, center: tuple[int, int] = (160, 170)) -> np.ndarray:
    """A blank 320x240 edge map with one 1-px line at ``angle_deg`` (lane convention) through center."""
    edges = np.zeros((240, 320), np.uint8)
    dx = 0.5 * length * math.cos(math.radians(angle_deg))
    dy = 0.5 * length * math.sin(math.radians(angle_deg))
    cx, cy = center
    cv2.line(edges, (round(cx - dx), round(cy - dy)), (round(cx + dx), round(cy + dy)), 255, 1)
    return edges


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize(
    ("angle", "side"),
    [
        (-47.0, "left"),
        (-40.0, "left"),
        (-28.0, "left"),
        (28.0, "right"),
        (40.0, "right"),
        (52.0, "right"),
        (-60.0, None),
        (-53.0, None),
        (-22.0, None),
        (-10.0, None),
        (0.0, None),
        (22.0, None),
        (58.0, None),
        (70.0, None),
        (90.0, None),
    ],
)
def test_drawn_line_classification(method: str, angle: float, side: str | None) -> None:
    found = detect_lanes(_edge_line(angle), HoughParams(method=method))
    assert found.n_segments >= 1, "the drawn line must be found at all"
    if side == "left":
        assert found.left is not None and found.right is None
        assert found.n_left >= 1 and found.n_right == 0
        assert found.left.angle_deg() == pytest.approx(angle, abs=2.0)
    elif side == "right":
        assert found.right is not None and found.left is None
        assert found.right.angle_deg() == pytest.approx(angle, abs=2.0)
    else:
        assert found.left is None and found.right is None
        assert found.n_left == found.n_right == 0


@pytest.mark.parametrize(
    ("angle", "side"),
    [
        (-50.0, "left"),
        (-25.0, "left"),
        (-50.01, None),
        (-24.99, None),
        (25.0, "right"),
        (55.0, "right"),
        (24.99, None),
        (55.01, None),
        (0.0, None),
    ],
)
def test_band_edges_are_inclusive(angle: float, side: str | None) -> None:
    assert classify(angle, HoughParams()) == side


def test_theta_bands_derive_from_angle_bands() -> None:
    params = HoughParams()
    assert theta_band_deg(params.left_band_deg) == (40.0, 65.0)
    assert theta_band_deg(params.right_band_deg) == (115.0, 145.0)


def test_standard_theta_on_band_edge_is_inside() -> None:
    # float32 theta of exactly 40 and 145 degrees, as HoughLines returns them.
    lines = np.array([[[100.0, math.radians(40.0)]], [[-150.0, math.radians(145.0)]]], np.float32)
    found = lanes_from_rho_theta(lines, (240, 320), HoughParams())
    assert (found.n_left, found.n_right) == (1, 1)
    assert found.left is not None and found.left.angle_deg() == pytest.approx(-50.0, abs=1e-4)


def test_segment_angle_convention() -> None:
    assert segment_angle_deg(10, 100, 110, 0) == pytest.approx(-45.0)
    assert segment_angle_deg(110, 0, 10, 100) == pytest.approx(-45.0)
    assert segment_angle_deg(0, 0, 100, 100) == pytest.approx(45.0)
    assert segment_angle_deg(5, 0, 5, 50) == 90.0
    assert segment_angle_deg(5, 50, 5, 0) == 90.0
    segments = np.array([[10, 100, 110, 0], [110, 0, 10, 100], [0, 0, 100, 100], [5, 50, 5, 0], [0, 7, 9, 7]])
    expected = [segment_angle_deg(*map(float, s)) for s in segments]
    assert segment_angles_deg(segments) == pytest.approx(expected)


def test_averaging_two_left_segments_gives_mean_slope_and_intercept() -> None:
    # Slopes -1 and -0.6 (angles -45 and -31 degrees), intercepts 300 and 250.
    segments = np.array([[50, 250, 150, 150], [100, 190, 200, 130], [100, 100, 300, 100]], np.int32)
    found = lanes_from_segments(segments, HoughParams())
    assert (found.n_segments, found.n_left, found.n_right) == (3, 2, 0)
    assert found.left is not None and found.right is None
    assert found.left.slope == pytest.approx(-0.8)
    assert found.left.intercept == pytest.approx(275.0)


def test_both_lanes_on_a_drawn_road() -> None:
    image = np.full((240, 320, 3), 70, np.uint8)
    cv2.line(image, (30, 239), (140, 130), (255, 255, 255), 4)
    cv2.line(image, (290, 239), (180, 130), (255, 255, 255), 4)
    params = PreprocessParams()
    edges = preprocess(image, params)
    top = roi_top_row(240, params)
    for method in METHODS:
        found = detect_lanes(edges, HoughParams(method=method, threshold=40 if method == "standard" else 20))
        assert found.left is not None and found.right is not None, method
        assert found.left.x_at(239) < found.right.x_at(239), method
        assert found.left.x_at(239) == pytest.approx(30, abs=8), method
        assert found.right.x_at(239) == pytest.approx(290, abs=8), method
        assert 0.5 * (found.left.x_at(top) + found.right.x_at(top)) == pytest.approx(160, abs=6), method
        assert found.segments.dtype == np.int32 and found.segments.shape == (found.n_segments, 4)


def test_empty_edges_give_no_lanes() -> None:
    for method in METHODS:
        found = detect_lanes(np.zeros((240, 320), np.uint8), HoughParams(method=method))
        assert found.left is None and found.right is None
        assert found.n_segments == 0
        assert found.segments.shape == (0, 4) and found.segments.dtype == np.int32


def test_opencv5_shape_is_accepted(monkeypatch: pytest.MonkeyPatch) -> None:
    segments = np.array([[50, 250, 150, 150], [200, 150, 300, 250]], np.int32)  # OpenCV 5: (N, 4)
    monkeypatch.setattr(core.cv2, "HoughLinesP", lambda *args, **kwargs: segments)
    found = detect_lanes(np.zeros((240, 320), np.uint8))
    assert (found.n_left, found.n_right) == (1, 1)
    assert found.segments.shape == (2, 4)


def test_params_accept_toml_arrays_and_validate() -> None:
    params = HoughParams(left_band_deg=[-45, -30], right_band_deg=[30, 45])  # type: ignore[arg-type]
    assert params.left_band_deg == (-45.0, -30.0)
    with pytest.raises(ValueError):
        HoughParams(method="fancy")
    with pytest.raises(ValueError):
        HoughParams(left_band_deg=(-25.0, -50.0))
    with pytest.raises(ValueError):
        HoughParams(right_band_deg=(25.0,))  # type: ignore[arg-type]
