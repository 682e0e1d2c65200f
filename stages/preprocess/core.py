"""Preprocess core: grayscale -> Gaussian blur -> Canny -> ROI mask, the paper's chain, and ours beside it.

With ``features = "canny"`` and no CLAHE or yellow lift the chain is the paper's, call for call. The
other feature maps (``ridge``, ``color``, ``ridge+canny``; see ``PreprocessParams``) are computed on
the ROI's rows only, since nothing above them is kept, and thinned to line centres.

Pure: numpy in, numpy out, explicit parameters, no bus, clock or config. It runs once per frame, so a
``Preprocessor`` keeps its scratch buffers and the ROI mask between calls and only rebuilds them when
the frame shape changes. Masking after Canny (not before) keeps the ROI's border from showing up as an
edge.
"""

from __future__ import annotations

import functools
import logging
import math
from dataclasses import replace

import cv2
import numpy as np

from lanepilot.base.schema.preprocess import PreprocessParams
from lanepilot.stages.preprocess.contrast import context_rows, contrast_lines

from ..pixels import set_pixels

__all__ = [
    "PreprocessParams",
    "Preprocessor",
    "centreline_pixels",
    "color_mask",
    "preprocess",
    "ridge_mask",
    "roi_mask",
    "roi_top_row",
    "run_centres",
]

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
    bottom = math.floor(height * params.roi_bottom_fraction + 0.5)
    inside = (np.abs(cols - 0.5 * (width - 1)) <= half) & (rows >= top) & (rows < bottom)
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


@functools.lru_cache(maxsize=4)
def _clahe(clip: float, tiles: int) -> cv2.CLAHE:
    return cv2.createCLAHE(clipLimit=clip, tileGridSize=(tiles, tiles))


def run_centres(mask: np.ndarray, min_width: int, max_width: int, *, drop_cut: bool = False) -> np.ndarray:
    """A uint8 map (255) of the centre pixel of every horizontal run of ``mask`` min..max pixels wide.

    Vectorised over the whole map: runs start where a padded row steps 0 -> 1 and end where it steps
    1 -> 0; in row-major order starts and ends pair up one to one. With ``drop_cut``, runs that touch
    the map's left or right edge are left out: the frame cut them, so their centre is not the line's.
    """
    height, width = mask.shape
    padded = np.zeros((height, width + 2), np.int8)
    padded[:, 1:-1] = mask != 0
    steps = np.diff(padded, axis=1)
    start_rows, start_cols = set_pixels(steps == 1)
    _, end_cols = set_pixels(steps == -1)
    run = end_cols - start_cols
    keep = (run >= min_width) & (run <= max_width)
    if drop_cut:
        keep &= (start_cols > 0) & (end_cols < width)
    out = np.zeros((height, width), np.uint8)
    out[start_rows[keep], (start_cols[keep] + end_cols[keep] - 1) // 2] = 255
    return out


def centreline_pixels(mask: np.ndarray, min_width: int, max_width: int) -> np.ndarray:
    """Centres of a band's cross-sections along rows and along columns, runs cut by the frame left out.

    A row crosses a steep tape in a short run and a shallow tape (a curve, or tape seen from low down)
    in one too long to keep; a column does the opposite. Both centres of a straight band lie on its
    centreline, so the union follows a tape at any angle. A run the frame (or the ROI's top and
    bottom rows) cuts off has its centre off the tape's, near the frame's corners where tapes leave it.
    """
    across_rows = run_centres(mask, min_width, max_width, drop_cut=True)
    across_columns = run_centres(mask.T, min_width, max_width, drop_cut=True).T
    return np.bitwise_or(across_rows, across_columns)


def ridge_mask(gray: np.ndarray, params: PreprocessParams) -> np.ndarray:
    """Boolean map of thin lines brighter (or darker) than the road on both sides, brightness-normalised.

    A pixel is on a line when the pixels ``d = line_max_width_px // 2 + 1`` columns to its left and
    to its right are both darker (brighter, for dark lines) than it by ``ridge_min_delta`` grey levels
    and by ``ridge_contrast`` of the brighter of the two. Asking both sides is what rejects a step
    (a shadow's edge, a kerb, a car's side, a ramp of light), which a one-sided edge detector keeps.
    """
    d = params.line_max_width_px // 2 + 1
    g = gray.astype(np.int16)
    if params.ridge_polarity == "dark":
        g = 255 - g
    rise, background = _rise(g, d, axis=1)
    line = (rise >= np.maximum(params.ridge_min_delta, params.ridge_contrast * background)) & (rise > 0)
    if params.dot_contrast > 0:
        line |= _dots(g, rise, background, params)
    return line


def _rise(g: np.ndarray, d: int, axis: int) -> tuple[np.ndarray, np.ndarray]:
    """How far each pixel stands above both its neighbours ``d`` away along ``axis``, and the brighter one."""
    pad = ((0, 0), (d, d)) if axis == 1 else ((d, d), (0, 0))
    padded = np.pad(g, pad, mode="edge")
    before = padded[:, : -2 * d] if axis == 1 else padded[: -2 * d]
    after = padded[:, 2 * d :] if axis == 1 else padded[2 * d :]
    return np.minimum(g - before, g - after), np.maximum(before, after)


def _dots(g: np.ndarray, rise: np.ndarray, background: np.ndarray, params: PreprocessParams) -> np.ndarray:
    """Small spots (raised markers) standing out by ``dot_contrast`` across the row and along the column."""
    need, d = params.dot_contrast, params.dot_max_px // 2 + 1
    rise_h, background_h = _rise(g, d, axis=1)
    rise_v, background_v = _rise(g, d, axis=0)
    across = (rise_h >= np.maximum(params.ridge_min_delta, need * background_h)) & (rise_h > 0)
    return across & (rise_v >= np.maximum(params.ridge_min_delta, need * background_v)) & (rise_v > 0)


def _median_u8(channel: np.ndarray) -> int:
    """Median of a uint8 array by histogram, far cheaper than a sort for a frame's worth of pixels."""
    counts = np.bincount(channel.ravel(), minlength=256)
    return int(np.searchsorted(np.cumsum(counts), (channel.size + 1) // 2))


def color_mask(bgr: np.ndarray, params: PreprocessParams) -> np.ndarray:
    """Boolean map of pixels whose chroma differs from the floor's (the median over ``bgr``) enough.

    Lab's a and b carry the colour apart from its lightness, so the floor's shading does not matter;
    with ``color_darker`` the pixel must also be darker than the floor by that much.
    """
    lab = cv2.cvtColor(bgr, cv2.COLOR_BGR2LAB)
    a = lab[:, :, 1].astype(np.int32) - _median_u8(lab[:, :, 1])
    b = lab[:, :, 2].astype(np.int32) - _median_u8(lab[:, :, 2])
    mask = a * a + b * b >= params.color_min_distance**2
    if params.color_darker > 0:
        lightness = lab[:, :, 0]
        mask &= lightness.astype(np.int32) <= _median_u8(lightness) - params.color_darker
    return mask


def _gray(image: np.ndarray, params: PreprocessParams) -> np.ndarray:
    """Grey, with the optional yellow lift and CLAHE."""
    if image.ndim == 3:
        code = cv2.COLOR_BGR2GRAY if image.shape[2] == 3 else cv2.COLOR_BGRA2GRAY
        gray = cv2.cvtColor(image, code)
        if params.yellow_weight > 0:
            blue, green, red = image[:, :, 0], image[:, :, 1], image[:, :, 2]
            yellow = cv2.subtract(cv2.min(red, green), blue)
            gray = cv2.max(gray, cv2.convertScaleAbs(yellow, alpha=params.yellow_weight))
    else:
        gray = image
    if params.clahe_clip > 0:
        gray = _clahe(params.clahe_clip, params.clahe_tiles).apply(gray)
    return gray


def _yellow_ridges(bgr: np.ndarray, params: PreprocessParams) -> np.ndarray:
    """Ridges of the yellow channel min(R, G) - B itself, in which grey road of any brightness is dark.

    Yellow paint on pale concrete is hardly brighter than the concrete in grey, but stands far out
    of it in this channel; lifting the grey by it (``yellow_weight``) cannot show that.
    """
    blue, green, red = bgr[:, :, 0], bgr[:, :, 1], bgr[:, :, 2]
    yellow = cv2.subtract(cv2.min(red, green), blue)
    if params.blur_kernel > 1:
        yellow = cv2.GaussianBlur(yellow, (params.blur_kernel, params.blur_kernel), params.blur_sigma)
    return ridge_mask(yellow, replace(params, ridge_polarity="bright", dot_contrast=0.0))


def _features(image: np.ndarray, params: PreprocessParams, out: np.ndarray | None) -> np.ndarray:
    """Our feature maps, on the ROI's rows only; the rows above stay 0."""
    height, width = image.shape[:2]
    top = roi_top_row(height, params)
    band = image[top:]
    edges = out if out is not None else np.empty((height, width), np.uint8)
    edges[:top] = 0
    if params.features == "contrast":
        context = context_rows(top, height, params)
        edges[top:] = contrast_lines(image[top - context:], top, height, params, context)
    elif params.features == "color":
        colour = band if band.ndim == 3 else cv2.cvtColor(band, cv2.COLOR_GRAY2BGR)
        mask = color_mask(colour[:, :, :3], params)
        edges[top:] = centreline_pixels(mask, params.line_min_width_px, params.line_max_width_px)
    else:
        gray = _gray(band, params)
        if params.blur_kernel > 1:
            gray = cv2.GaussianBlur(gray, (params.blur_kernel, params.blur_kernel), params.blur_sigma)
        ridges = ridge_mask(gray, params)
        if params.yellow_ridge and band.ndim == 3:
            ridges |= _yellow_ridges(band, params)
        lines = run_centres(ridges, params.line_min_width_px, params.line_max_width_px)
        if params.features == "ridge+canny":
            cv2.bitwise_or(lines, cv2.Canny(gray, params.canny_low, params.canny_high), dst=lines)
        edges[top:] = lines
    return edges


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
    if params.features != "canny" or params.clahe_clip > 0 or params.yellow_weight > 0:
        if params.features == "canny":
            edges = _canny_ours(image, params, out)
        else:
            edges = _features(image, params, out)
        mask = _cached_mask(height, width, params)
        if mask is not None:
            cv2.bitwise_and(edges, mask, dst=edges)
        return edges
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


def _canny_ours(image: np.ndarray, params: PreprocessParams, out: np.ndarray | None) -> np.ndarray:
    """Canny after our grey (yellow lift, CLAHE): the paper's edges on a better-lit image."""
    gray = _gray(image, params)
    if params.blur_kernel > 1:
        gray = cv2.GaussianBlur(gray, (params.blur_kernel, params.blur_kernel), params.blur_sigma)
    edges = cv2.Canny(gray, params.canny_low, params.canny_high, edges=out)
    edges[: roi_top_row(image.shape[0], params)] = 0
    return edges


LAB_FEATURES = ("color", "contrast")
"""The feature maps that convert to Lab."""


@functools.cache
def _build_lab_tables() -> None:
    """Convert one pixel to Lab, once per process, so the first frame does not pay for it.

    OpenCV builds its 8-bit Lab tables on the first conversion, which took 70-90 ms here: the stage's
    first frame was that late, and at 90 fps the next six to eight frames were overwritten in its
    inbox before it took another (every drop of the perf suite's 90 fps runs). Built while the stage
    starts, before it reports ready, the cost delays no frame.
    """
    cv2.cvtColor(np.zeros((1, 1, 3), np.uint8), cv2.COLOR_BGR2LAB)


class Preprocessor:
    """Per-frame preprocessor that keeps its gray and blur scratch buffers between calls.

    The process shell holds one; buffers are rebuilt only when the frame shape changes.
    """

    def __init__(self, params: PreprocessParams | None = None) -> None:
        self.params = params if params is not None else PreprocessParams()
        self._shape: tuple[int, int] | None = None
        self._gray = np.empty((0, 0), np.uint8)
        self._blurred = np.empty((0, 0), np.uint8)
        if self.params.features in LAB_FEATURES:
            _build_lab_tables()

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
