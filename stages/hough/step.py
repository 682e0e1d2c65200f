"""Hough as one step, edges in, lanes out: shared by the process shell and the in-process runner."""

from __future__ import annotations

import numpy as np

from lanepilot.base.messages import Edges, Lanes
from lanepilot.base.schema.hough import HoughParams
from lanepilot.stages.hough.core import detect_lanes
from lanepilot.stages.threads import limit_opencv_threads


class HoughStep:
    def __init__(self, params: HoughParams) -> None:
        limit_opencv_threads()
        self.params = params

    def retune(self, params: HoughParams) -> None:
        """Live parameters (``lanepilot param set``): the next edge map uses them."""
        self.params = params

    def __call__(self, edges: Edges) -> Lanes:
        found = detect_lanes(edges.image(), self.params)
        left, right = found.left, found.right
        return Lanes(
            header=edges.header.derive(), width=edges.width, height=edges.height, roi_top=edges.roi_top,
            left_slope=left.slope if left else None, left_intercept=left.intercept if left else None,
            right_slope=right.slope if right else None, right_intercept=right.intercept if right else None,
            n_segments=min(found.n_segments, 65535), n_left=min(found.n_left, 65535),
            n_right=min(found.n_right, 65535), truth_center=edges.truth_center, truth_row=edges.truth_row,
            segments=np.asarray(found.segments, dtype=np.int16).reshape(-1, 4))
