"""Gray frames on the bus: the capture stage sends luma only when preprocessing needs no colour.

The paper's chain turns every frame to gray as its first step, so a BGR frame on the bus carries two
bytes in three that nothing reads. Converting in the capture process instead moves the same
``cvtColor`` from one stage to the other (identical edges) and cuts the frame from 230 KB to 77 KB,
which Zenoh's shared memory path moves for less: measured on two cores at 30 fps (perf/README.md).
Colour is kept when a preprocess option reads it (the ``color`` features, the yellow lift, ridges of
the yellow channel), or when ``[bus] gray_frames = false`` asks for it (a viewer that wants colour).
"""

from __future__ import annotations

import numpy as np

from lanepilot.base.config import AppConfig
from lanepilot.base.schema.preprocess import PreprocessParams


def colour_needed(params: PreprocessParams) -> bool:
    """True when a preprocess option reads more than luma."""
    yellow_ridges = params.yellow_ridge and params.features in ("ridge", "ridge+canny")
    return params.features == "color" or params.yellow_weight > 0 or yellow_ridges


def gray_on_bus(config: AppConfig) -> bool:
    return config.bus.gray_frames and not colour_needed(config.preprocess)


def to_gray(image: np.ndarray) -> np.ndarray:
    """The frame's luma, exactly as the preprocess stage would compute it from BGR."""
    import cv2

    if image.ndim == 2:
        return image
    return cv2.cvtColor(image, cv2.COLOR_BGR2GRAY if image.shape[2] == 3 else cv2.COLOR_BGRA2GRAY)
