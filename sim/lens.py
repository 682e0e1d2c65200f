"""Rendering through a distorted lens (``distortion.py``: OpenCV's radial k1, k2 model).

The floor is drawn by a homography, which only a pinhole camera has. A distorted camera is therefore
rendered in two steps: a pinhole image at ``Lens.render_intrinsics()`` (the same focal length, wide
enough to hold everything the distorted frame sees), then ``Lens.remap`` resamples it into the
distorted frame with ``cv2.remap`` maps computed once. The maps and ``View.project`` use the same
functions (``distortion.py``), so a label projected through the camera model lands where the
rendered pixel is.
"""

from __future__ import annotations

import math
from dataclasses import replace

import cv2
import numpy as np

from .camera import Intrinsics
from .distortion import undistort, valid_radius

MAX_RENDER_SCALE = 6.0
"""A pinhole render wider than this many times the frame (a lens near 180 degrees) is refused."""


def _frame_border(width: int, height: int, step: float = 1.0) -> np.ndarray:
    """Pixel coordinates along the outer edge of a frame (pixel centres are integers)."""
    xs = np.arange(-0.5, width - 0.5 + step, step)
    ys = np.arange(-0.5, height - 0.5 + step, step)
    return np.concatenate([np.column_stack([xs, np.full_like(xs, -0.5)]),
                           np.column_stack([xs, np.full_like(xs, height - 0.5)]),
                           np.column_stack([np.full_like(ys, -0.5), ys]),
                           np.column_stack([np.full_like(ys, width - 0.5), ys])])


class Lens:
    """Renders a distorted camera: the pinhole image to draw, and the remap into the distorted frame.

    ``render_scale`` scales the pinhole render's focal length (1.0 keeps the centre's resolution;
    less renders fewer pixels and softens the centre). For an undistorted camera the render
    intrinsics are the camera's own and ``remap`` returns its input.
    """

    def __init__(self, intrinsics: Intrinsics, render_scale: float = 1.0, margin_px: int = 2) -> None:
        if render_scale <= 0:
            raise ValueError(f"render_scale = {render_scale}: expected > 0")
        self.intrinsics = intrinsics
        self.render_scale = render_scale
        k = intrinsics
        if not k.distorted and render_scale == 1.0:
            self._render = k
            self._maps: tuple[np.ndarray, np.ndarray] | None = None
            return
        border = (_frame_border(k.width, k.height) - [k.cx, k.cy]) / k.f
        flat = undistort(border, k.k1, k.k2)
        if not np.all(np.isfinite(flat)):
            raise ValueError(f"k1 = {k.k1}, k2 = {k.k2}: the frame's corners lie beyond the lens model's valid "
                             f"field (it folds back at radius {valid_radius(k.k1, k.k2):.3f})")
        f_r = k.f * render_scale
        x0, y0 = flat.min(axis=0) * f_r
        x1, y1 = flat.max(axis=0) * f_r
        width = int(math.ceil(x1 - x0)) + 2 * margin_px
        height = int(math.ceil(y1 - y0)) + 2 * margin_px
        if width > MAX_RENDER_SCALE * k.width or height > MAX_RENDER_SCALE * k.height:
            raise ValueError(f"k1 = {k.k1}, k2 = {k.k2}: the pinhole render would be {width}x{height}, too wide "
                             f"for a frame of {k.width}x{k.height} (a lens near 180 degrees)")
        self._render = replace(k, f=f_r, cx=float(margin_px - 0.5 - x0), cy=float(margin_px - 0.5 - y0), width=width,
                               height=height, k1=0.0, k2=0.0)
        uu, vv = np.meshgrid(np.arange(k.width, dtype=np.float64), np.arange(k.height, dtype=np.float64))
        pts = np.stack([(uu - k.cx) / k.f, (vv - k.cy) / k.f], axis=-1).reshape(-1, 2)
        src = undistort(pts, k.k1, k.k2) * f_r + [self._render.cx, self._render.cy]
        map_x = src[:, 0].reshape(k.height, k.width).astype(np.float32)
        map_y = src[:, 1].reshape(k.height, k.width).astype(np.float32)
        self._maps = cv2.convertMaps(map_x, map_y, cv2.CV_16SC2)

    @property
    def distorted(self) -> bool:
        return self._maps is not None

    def render_intrinsics(self) -> Intrinsics:
        """The pinhole camera to draw the scene with before ``remap``."""
        return self._render

    def remap(self, image: np.ndarray) -> np.ndarray:
        """A pinhole image drawn at ``render_intrinsics()`` as the distorted camera sees it."""
        if self._maps is None:
            return image
        expected = (self._render.height, self._render.width)
        if image.shape[:2] != expected:
            raise ValueError(f"image is {image.shape[1]}x{image.shape[0]}, expected the render size "
                             f"{expected[1]}x{expected[0]}")
        return cv2.remap(image, self._maps[0], self._maps[1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
