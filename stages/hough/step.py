"""Hough as one step, edges in, lanes out: shared by the process shell and the in-process runner."""

from __future__ import annotations

import cv2
import numpy as np

from lanepilot.base.messages import Edges, Lanes
from lanepilot.base.schema.hough import HoughParams
from lanepilot.base.schema.lanes import LANE_MODELS
from lanepilot.stages.hough.core import detect_lanes
from lanepilot.stages.hough.curves import Curve
from lanepilot.stages.lanes import Line
from lanepilot.stages.threads import limit_opencv_threads

WARM_UP_SIZE = (240, 320)
"""(height, width) of the warm-up map: the paper's working size; the first calls' costs do not depend on it."""


def lane_fields(line: Line | None, side: str, roi_top: int, height: int) -> dict[str, float | None]:
    """A lane as the Lanes message carries it: the chord from ``roi_top`` to the bottom row, and its bow."""
    if line is None:
        return {f"{side}_slope": None, f"{side}_intercept": None, f"{side}_bow": None}
    bow = None
    if isinstance(line, Curve):
        line = line.reframed(float(roi_top), float(height - 1))
        bow = line.bow
    return {f"{side}_slope": line.slope, f"{side}_intercept": line.intercept, f"{side}_bow": bow}


def _warm_up(params: HoughParams, lane_model: str) -> None:
    """Detect once on a drawn lane pair, so that the first frame does not pay the first calls' costs.

    The first detection in a process took twice a frame's time (6.8 against 3.0 ms: OpenCV's filter
    kernels, numpy's first sorts and solves); in the stage that made the first frame late by more than
    a frame at 90 fps, and the next one was overwritten in the inbox. The step is stateless, so a
    detection on a made-up map changes nothing but the time the stage takes to start.
    """
    height, width = WARM_UP_SIZE
    edges = np.zeros((height, width), np.uint8)
    cv2.line(edges, (width // 5, height - 1), (width // 2 - 10, height // 2), 255)
    cv2.line(edges, (width - width // 5, height - 1), (width // 2 + 10, height // 2), 255)
    detect_lanes(edges, params, height // 2, lane_model, width / 2)


class HoughStep:
    """``lane_model`` and ``centre_offset`` are the ``[lanes]`` section's: what to look for, and (for
    ``centre``) where, as a fraction of the width right of the image centre, the car keeps its line."""

    def __init__(self, params: HoughParams, lane_model: str = "pair", centre_offset: float = 0.0) -> None:
        limit_opencv_threads()
        self.params = params
        self.lane_model = lane_model
        self.model_index = LANE_MODELS.index(lane_model)
        self.centre_offset = centre_offset
        _warm_up(params, lane_model)

    def retune(self, params: HoughParams) -> None:
        """Live parameters (``lanepilot param set``): the next edge map uses them."""
        self.params = params

    def __call__(self, edges: Edges) -> Lanes:
        expected = (0.5 + self.centre_offset) * edges.width
        found = detect_lanes(edges.image(), self.params, edges.roi_top, self.lane_model, expected)
        centre = lane_fields(found.centre, "centre", edges.roi_top, edges.height)
        return Lanes(
            header=edges.header.derive(), width=edges.width, height=edges.height, roi_top=edges.roi_top,
            **lane_fields(found.left, "left", edges.roi_top, edges.height),
            **lane_fields(found.right, "right", edges.roi_top, edges.height),
            n_segments=min(found.n_segments, 65535), n_left=min(found.n_left, 65535),
            n_right=min(found.n_right, 65535), truth_center=edges.truth_center, truth_row=edges.truth_row,
            model=self.model_index, **centre, n_centre=min(found.n_centre, 65535),
            segments=np.asarray(found.segments, dtype=np.int16).reshape(-1, 4))
