"""Preprocess core: the ROI mask holds, input formats agree, and the output is a uint8 edge map."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from lanepilot.stages.preprocess.core import (
    Preprocessor,
    PreprocessParams,
    preprocess,
    roi_mask,
    roi_top_row,
)


def _busy_gray(height: int = 240, width: int = 320) -> np.ndarray:
    """A checkerboard of 10-px squares: strong edges on every row band of the frame."""
    yy, xx = np.mgrid[0:height, 0:width]
    return np.where(((yy // 10) + (xx // 10)) % 2 == 0, 230, 20).astype(np.uint8)


def test_roi_top_row_is_the_papers_half() -> None:
    assert roi_top_row(240, PreprocessParams()) == 120
    assert roi_top_row(270, PreprocessParams(roi_top_fraction=0.6)) == 162
    assert roi_top_row(240, PreprocessParams(roi_top_fraction=0.0)) == 0


def test_no_edges_above_roi_and_edges_below() -> None:
    edges = preprocess(_busy_gray(), PreprocessParams())
    assert edges.dtype == np.uint8
    assert edges.shape == (240, 320)
    assert set(np.unique(edges)) <= {0, 255}
    assert not edges[:120].any()
    assert edges[120:].any()
    # The unmasked edge map really had edges up there, so the mask did the work.
    unmasked = preprocess(_busy_gray(), PreprocessParams(roi_top_fraction=0.0))
    assert unmasked[:120].any()


def test_gray_bgr_bgra_and_single_channel_agree() -> None:
    gray = _busy_gray()
    bgr = cv2.cvtColor(gray, cv2.COLOR_GRAY2BGR)
    bgra = cv2.cvtColor(gray, cv2.COLOR_GRAY2BGRA)
    reference = preprocess(gray)
    assert np.array_equal(preprocess(bgr), reference)
    assert np.array_equal(preprocess(bgra), reference)
    assert np.array_equal(preprocess(gray[:, :, None]), reference)


def test_rejects_non_uint8_and_odd_shapes() -> None:
    with pytest.raises(ValueError):
        preprocess(np.zeros((240, 320), np.float32))
    with pytest.raises(ValueError):
        preprocess(np.zeros((240, 320, 2), np.uint8))


def test_trapezoid_masks_outside_corners() -> None:
    params = PreprocessParams(roi_top_fraction=0.6, roi_top_width_fraction=0.2)
    edges = preprocess(_busy_gray(270, 480), params)
    top = roi_top_row(270, params)
    assert not edges[:top].any()
    # At the top row only the middle 20 % (96 px) is kept; at the bottom the full width is.
    assert not edges[top : top + 5, :150].any()
    assert not edges[top : top + 5, 330:].any()
    assert edges[top:, 190:290].any()
    assert edges[-5:, :40].any()
    assert edges[-5:, -40:].any()


def test_full_width_mask_is_the_rectangle() -> None:
    mask = roi_mask(240, 320, PreprocessParams())
    expected = np.zeros((240, 320), np.uint8)
    expected[120:] = 255
    assert np.array_equal(mask, expected)


def test_preprocessor_reuses_buffers_and_matches_function() -> None:
    params = PreprocessParams(roi_top_width_fraction=0.5)
    pre = Preprocessor(params)
    small, big = _busy_gray(), _busy_gray(270, 480)
    first = pre(small)
    second = pre(small)
    assert first is not second, "each call returns its own array unless out is given"
    assert np.array_equal(first, preprocess(small, params))
    assert np.array_equal(pre(big), preprocess(big, params))
    assert np.array_equal(pre(small), first)
    out = np.full((240, 320), 7, np.uint8)
    assert pre(small, out=out) is out
    assert np.array_equal(out, first)


@pytest.mark.parametrize(
    "bad",
    [
        {"blur_kernel": 4},
        {"canny_low": 200, "canny_high": 100},
        {"roi_top_fraction": 1.0},
        {"roi_top_width_fraction": 0.0},
    ],
)
def test_params_validation(bad: dict[str, float]) -> None:
    with pytest.raises(ValueError):
        PreprocessParams(**bad)
