"""Preprocess core: grayscale -> Gaussian blur -> Canny -> ROI mask, the paper's chain.

Pure: numpy in, numpy out, explicit parameters, no bus, clock or config. It runs once per frame, so a
``Preprocessor`` keeps its scratch buffers and the ROI mask between calls and only rebuilds them when
the frame shape changes. Masking after Canny (not before) keeps the ROI's border from showing up as an
edge.
"""

from __future__ import annotations

import functools
import logging
import math

import cv2
import numpy as np

from .params import PreprocessParams

__all__ = ["PreprocessParams", "Preprocessor", "preprocess", "roi_mask", "roi_top_row"]

log = logging.getLogger(__name__)


def roi_top_row(height: int, params: PreprocessParams) -> int:
    """The first row inside the ROI; everything above it is masked (120 for 240 rows in the paper)."""
    return min(height - 1, max(0, math.floor(height * params.roi_top_fraction + 0.5)))


def roi_mask(height: int, width: int, params: PreprocessParams) -> np.ndarray:
    """The ROI as a uint8 mask (255 inside, 0 outside) of shape (height, width)."""
    top = roi_top_row(height, params)
    rows = np.arange(height, dtype=np.float64)[:, None]
    span = max(1, height - 1 - top)
    t = np.clip((rows - top) / span, 0.0, 1.0)
    half = (
        0.5
        * width
        * (params.roi_top_width_fraction + (params.roi_bottom_width_fraction - params.roi_top_width_fraction) * t)
    )
    cols = np.arange(width, dtype=np.float64)[None, :]
    inside = (np.abs(cols - 0.5 * (width - 1)) <= half) & (rows >= top)
    return np.where(inside, np.uint8(255), np.uint8(0))


@functools.lru_cache(maxsize=16)
def _cached_mask(height: int, width: int, params: PreprocessParams) -> np.ndarray | None:
    """The trapezoid mask, read-only and shared; None for the paper's rectangle, which needs none."""
    if params.is_rectangle:
        return None
    mask = roi_mask(height, width, params)
    mask.flags.writeable = False
    return mask


def _check_image(image: np.ndarray) -> np.ndarray:
    """The frame as (H, W) gray or (H, W, 3|4) colour uint8; ValueError for anything else."""
    if image.dtype != np.uint8:
        raise ValueError(f"preprocess expects a uint8 image, got {image.dtype}")
    if image.ndim == 3 and image.shape[2] == 1:
        image = image[:, :, 0]
    if image.ndim not in (2, 3) or (image.ndim == 3 and image.shape[2] not in (3, 4)):
        raise ValueError(f"preprocess expects a gray (H, W) or BGR/BGRA (H, W, 3|4) image, got {image.shape}")
    return image


def _edges(
    image: np.ndarray,
    params: PreprocessParams,
    gray_buf: np.ndarray | None,
    blur_buf: np.ndarray | None,
    out: np.ndarray | None,
) -> np.ndarray:
    """The chain itself; buffers, when given, are reused instead of allocating."""
    height, width = image.shape[:2]
    if out is not None and (out.shape != (height, width) or out.dtype != np.uint8):
        raise ValueError(f"out must be uint8 of shape {(height, width)}, got {out.dtype} {out.shape}")
    if image.ndim == 3:
        code = cv2.COLOR_BGR2GRAY if image.shape[2] == 3 else cv2.COLOR_BGRA2GRAY
        gray = cv2.cvtColor(image, code, dst=gray_buf)
    else:
        gray = image
    if params.blur_kernel > 1:
        gray = cv2.GaussianBlur(gray, (params.blur_kernel, params.blur_kernel), params.blur_sigma, dst=blur_buf)
    edges = cv2.Canny(gray, params.canny_low, params.canny_high, edges=out)
    edges[: roi_top_row(height, params)] = 0
    mask = _cached_mask(height, width, params)
    if mask is not None:
        cv2.bitwise_and(edges, mask, dst=edges)
    return edges


class Preprocessor:
    """Per-frame preprocessor that keeps its gray and blur scratch buffers between calls.

    The process shell holds one; buffers are rebuilt only when the frame shape changes.
    """

    def __init__(self, params: PreprocessParams | None = None) -> None:
        self.params = params if params is not None else PreprocessParams()
        self._shape: tuple[int, int] | None = None
        self._gray = np.empty((0, 0), np.uint8)
        self._blurred = np.empty((0, 0), np.uint8)

    def roi_top(self, height: int) -> int:
        """The ROI's top row for frames of this height."""
        return roi_top_row(height, self.params)

    def __call__(self, image: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """The masked uint8 edge map (0 or 255) of a BGR, BGRA or gray uint8 frame.

        The result is a new array unless ``out`` (uint8, the frame's height and width) is given.
        """
        image = _check_image(image)
        shape = (image.shape[0], image.shape[1])
        if self._shape != shape:
            self._shape = shape
            self._gray = np.empty(shape, np.uint8)
            self._blurred = np.empty(shape, np.uint8)
            log.debug("preprocess buffers for %dx%d", shape[1], shape[0])
        return _edges(image, self.params, self._gray, self._blurred, out)


def preprocess(image: np.ndarray, params: PreprocessParams | None = None) -> np.ndarray:
    """The masked uint8 edge map of one frame; the process shell should keep a ``Preprocessor`` instead."""
    return _edges(_check_image(image), params if params is not None else PreprocessParams(), None, None, None)
