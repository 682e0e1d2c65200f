"""The detector under test: one config's preprocess and Hough, at the camera profile's working size.

Eval runs the stage cores in process, exactly as the stage processes run them, so what is scored is
what the car would steer by. Lines come back in working-frame pixels; ``x_at`` maps a row of the
original image to its x in the original image, which is where labels live.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from lanepilot.base.config import AppConfig
from lanepilot.stages.capture.source import resize_to
from lanepilot.stages.hough.core import LaneDetection, detect_lanes
from lanepilot.stages.hough.curves import Curve
from lanepilot.stages.lanes import Line
from lanepilot.stages.preprocess.core import Preprocessor

__all__ = ["Detection", "Detector"]


@dataclass(frozen=True)
class Detection:
    """One frame's lanes in working pixels, the scale back to the image, and the detector's time."""

    left: Line | None
    right: Line | None
    work_size: tuple[int, int]
    image_size: tuple[int, int]
    ms: float
    raw: LaneDetection
    roi_top: int = 0
    centre: Line | None = None
    """The centre line of the ``centre`` and ``centre+edge`` lane models; None with ``pair``."""

    def line(self, side: str) -> Line | None:
        """``left``, ``right`` or ``centre``."""
        return {"left": self.left, "right": self.right, "centre": self.centre}[side]

    def x_at(self, side: str, y_image: float) -> float | None:
        """x in image pixels where this side's lane crosses image row ``y_image``; None if no lane."""
        line = self.line(side)
        if line is None:
            return None
        sx = self.image_size[0] / self.work_size[0]
        sy = self.image_size[1] / self.work_size[1]
        x = line.x_at(y_image / sy)
        return float(x * sx) if np.isfinite(x) else None

    def roi_top_in_image(self) -> float:
        """The ROI's top row in image pixels."""
        return self.roi_top * self.image_size[1] / self.work_size[1]

    def line_in_image(self, side: str) -> Line | None:
        """This side's lane in image pixels (a curve stays a curve)."""
        line = self.line(side)
        if line is None:
            return None
        sx = self.image_size[0] / self.work_size[0]
        sy = self.image_size[1] / self.work_size[1]
        if isinstance(line, Curve):
            return Curve(line.slope * sy / sx, line.intercept * sy, line.bow * sx, line.y0 * sy, line.y1 * sy)
        return Line(line.slope * sy / sx, line.intercept * sy)


class Detector:
    """Preprocess + Hough of one config; times the two cores only (not decoding or resizing)."""

    def __init__(self, config: AppConfig) -> None:
        self.config = config
        self.size = (config.capture.width, config.capture.height)
        self._pre = Preprocessor(config.preprocess)
        self._edges = np.empty((self.size[1], self.size[0]), np.uint8)
        self._warm = False

    def roi_top(self) -> int:
        """The ROI's top row at the working size."""
        return self._pre.roi_top(self.size[1])

    def _detect(self, edges: np.ndarray, roi_top: int) -> LaneDetection:
        """The Hough stage's call, with the ``[lanes]`` model and where the car keeps its line."""
        lanes = self.config.lanes
        expected = (0.5 + lanes.centre_offset) * self.size[0]
        return detect_lanes(edges, self.config.hough, roi_top, lanes.model, expected)

    def __call__(self, image: np.ndarray) -> Detection:
        frame = resize_to(image, *self.size)
        if not self._warm:
            # OpenCV builds some tables on its first call (Lab conversion: about 50 ms here), once per
            # process, which a car pays at start-up; one untimed run keeps it out of ms per frame.
            self._detect(self._pre(frame, out=self._edges), self.roi_top())
            self._warm = True
        roi_top = self.roi_top()
        start = time.perf_counter()
        edges = self._pre(frame, out=self._edges)
        found = self._detect(edges, roi_top)
        ms = 1e3 * (time.perf_counter() - start)
        return Detection(
            left=found.left,
            right=found.right,
            work_size=self.size,
            image_size=(image.shape[1], image.shape[0]),
            ms=ms,
            raw=found,
            roi_top=roi_top,
            centre=found.centre,
        )

    def edges(self, image: np.ndarray) -> np.ndarray:
        """The feature map the Hough stage saw for this image (a copy), for debug views."""
        return self._pre(resize_to(image, *self.size)).copy()
