"""Calibration for a centre-line car: where its line is in the image while the car is centred on it.

With ``[lanes] model = "centre"`` the car keeps its one line ``centre_offset`` of the width right of
the image centre, measured at the ROI's top row (where tracking steers). A camera mounted off the
car's axis, or turned a little, sees the line the car is centred on elsewhere than the middle; a
clip of a straight driven centred on the line says where. The median over its frames of the line's
x at that row, less the middle, is the camera profile's ``centre_offset``. One line has no vanishing
point, so the horizon and the bands stay the profile's (or the pair calibration's).
"""

from __future__ import annotations

import dataclasses
import statistics
from dataclasses import dataclass

import numpy as np

from lanepilot.base.config import AppConfig
from lanepilot.tools.evaluation.detector import Detector

MIN_FOUND = 0.5
"""The line must be found in at least this share of the frames for the offset to be trusted."""


@dataclass(frozen=True)
class CentreFit:
    centre_offset: float
    """Of the width, right of the image centre: the value for ``[lanes] centre_offset``."""
    frames: int
    frames_used: int
    spread: float
    """The 10th to 90th percentile range of the line's x over the frames, of the width: how steadily
    the clip was driven (a wide spread means the car wandered, and the median is less sure)."""


def fit_centre(config: AppConfig, images: list[np.ndarray]) -> CentreFit | None:
    """The offset measured on ``images`` (working size or any); None when the line is found too rarely."""
    detector = Detector(dataclasses.replace(config, lanes=dataclasses.replace(config.lanes, centre_offset=0.0)))
    shares: list[float] = []
    for image in images:
        found = detector(image)
        row = found.roi_top * found.image_size[1] / found.work_size[1]
        x = found.x_at("centre", row) if found.centre is not None else None
        if x is not None:
            shares.append(x / found.image_size[0] - 0.5)
    if not images or len(shares) < MIN_FOUND * len(images):
        return None
    deciles = statistics.quantiles(shares, n=10) if len(shares) > 1 else [shares[0]] * 9
    return CentreFit(round(statistics.median(shares), 3), len(images), len(shares), deciles[-1] - deciles[0])
