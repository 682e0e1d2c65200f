"""Where a mask is set, as ``np.nonzero`` gives it, at OpenCV's speed.

Every frame's stages look up the set pixels of a few masks the size of the ROI: the feature map the
Hough vote reads, the run starts and ends of the contrast and ridge maps. ``np.nonzero`` took 0.3 ms
a call on such a mask on the project's machine, ``cv2.findNonZero`` a quarter of that, in the same
row-major order.
"""

from __future__ import annotations

import cv2
import numpy as np

__all__ = ["set_pixels"]

_EMPTY = np.empty(0, np.intp)


def set_pixels(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(rows, columns) of the non-zero pixels of a 2-D uint8 or bool ``mask``, row by row."""
    image = mask.view(np.uint8) if mask.dtype == np.bool_ else mask
    found = cv2.findNonZero(np.ascontiguousarray(image))
    if found is None:
        return _EMPTY, _EMPTY
    points = found.reshape(-1, 2)
    return points[:, 1].astype(np.intp), points[:, 0].astype(np.intp)
