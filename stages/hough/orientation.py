"""Which way each feature pixel's line runs, so that a pixel votes only for lines it lies along.

The lane pair's vanishing-point vote (``vanishing``) lets every pixel vote for the line through it
and each vanishing point, whatever the pixel's own neighbourhood looks like. A glossy floor's
mirrored ceiling light leaves a short streak down its middle in the feature map, and that streak
votes for a lane through every vanishing point; so does a patch of wood grain. A tape's pixels lie
along the tape, and the tape points at its vanishing point. So each pixel's local direction is
measured (the structure tensor of the map, a few pixels around it), and its vote for a line counts
only where the line runs within a tolerance of that direction. Pixels whose neighbourhood has no
clear direction (a lone dot, a junction, a dot of a dotted line) keep their votes: letting them vote
for nothing lost TuSimple's dotted lanes (10 -> 5 of 10 dev frames).

Directions are carried as doubled angles (cos 2a, sin 2a), so that a line and its reverse agree and
no trigonometry runs per vote: the agreement of two directions is cos 2(a - b), a dot product.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

__all__ = ["lies_along", "local_directions", "vote_weights"]

# The structure tensor is summed over this square window (pixels): long enough to see a stub of tape
# as a line, short enough that a curve's bend within it is small.
_WINDOW = 9
# Below this coherence (0 no direction, 1 a perfect line) a pixel's neighbourhood has no direction.
MIN_COHERENCE = 0.5


def local_directions(edges: np.ndarray, ys: np.ndarray, xs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(cos 2a, sin 2a, coherent) of the line through each pixel (``ys``, ``xs``) of the map ``edges``.

    ``a`` is the line's angle in image coordinates (x right, y down). ``coherent`` is False where the
    neighbourhood has no clear direction.
    """
    # Only the rows with pixels (and a window's reach around them) are filtered: the ROI's.
    pad = _WINDOW // 2 + 2
    top, bottom = max(0, int(ys.min()) - pad), min(edges.shape[0], int(ys.max()) + pad + 1)
    # A 5-tap Sobel smooths as it differentiates: a one-pixel centreline gets a gradient on both flanks.
    crop = edges[top:bottom]
    gx = cv2.Sobel(crop, cv2.CV_32F, 1, 0, ksize=5, scale=1.0 / 255.0)
    gy = cv2.Sobel(crop, cv2.CV_32F, 0, 1, ksize=5, scale=1.0 / 255.0)
    # The tensor summed over a square window around each pixel, the three products in one filter.
    tensor = cv2.boxFilter(cv2.merge((gx * gx, gy * gy, gx * gy)), -1, (_WINDOW, _WINDOW), normalize=False,
                           borderType=cv2.BORDER_CONSTANT)
    at = tensor[ys.astype(np.intp) - top, xs.astype(np.intp)].astype(np.float64)
    dxx, dyy, dxy = at[:, 0], at[:, 1], at[:, 2]
    # The gradient's doubled angle is (dxx - dyy, 2 dxy); the line runs across the gradient, which
    # turns the doubled angle by 180 degrees: a sign.
    c, s = dyy - dxx, -2.0 * dxy
    norm = np.hypot(c, s)
    energy = dxx + dyy
    coherent = norm > MIN_COHERENCE * np.maximum(energy, 1e-12)
    safe = np.maximum(norm, 1e-12)
    return c / safe, s / safe, coherent


def lies_along(cos2: np.ndarray, sin2: np.ndarray, dx: np.ndarray, dy: np.ndarray, degrees: float) -> np.ndarray:
    """Whether lines of direction (``dx``, ``dy``) run within ``degrees`` of the pixels' directions
    (``cos2``, ``sin2``, shape (N, 1)): cos 2(a - b) >= cos 2(degrees), without a division."""
    xx, yy = dx * dx, dy * dy
    return cos2 * (xx - yy) + sin2 * (2.0 * dx * dy) >= math.cos(math.radians(2.0 * degrees)) * (xx + yy)


def vote_weights(
    edges: np.ndarray, xs: np.ndarray, ys: np.ndarray, vps: np.ndarray, y_h: float, dy: float, tolerance_deg: float
) -> np.ndarray:
    """(pixels, vanishing points) weights of the votes of pixels (``xs``, ``ys``) for the lines through
    each vanishing point ``vps`` on row ``y_h``: its depth below the horizon (of ``dy``), and with a
    ``tolerance_deg`` > 0, nothing for a line that crosses the pixel's own direction.

    Depth: near rows are where lines are wide apart and clutter is sparse, while every line passes
    through the crowded rows by the vanishing point.
    """
    depth = np.broadcast_to(((ys - y_h) / dy)[:, None], (ys.size, vps.size))
    if tolerance_deg <= 0:
        return depth
    cos2, sin2, coherent = local_directions(edges, ys, xs)
    along = lies_along(cos2[:, None], sin2[:, None], xs[:, None] - vps[None, :], (ys - y_h)[:, None], tolerance_deg)
    return depth * (along | ~coherent[:, None])
