"""The lane models other than ``pair`` (issue 17): which finder each runs and what it reports.

``centre`` reports its one line as the centre line and no lanes; ``centre+edge`` reports the lane's
bounds as the left (the centre line) and right (the edge line) lanes, so tracking steers between
them as between a pair, and its centre line as the centre line too.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lanepilot.base.schema.hough import HoughParams

from ..lanes import Line
from .centreedge import find_centre_edge
from .centreline import find_centre

__all__ = ["OneLineLanes", "one_line_lanes"]


@dataclass(frozen=True)
class OneLineLanes:
    """What a one-line model found (None: not found) and each line's support."""

    left: Line | None
    right: Line | None
    centre: Line | None
    n_left: int
    n_right: int
    n_centre: int

    def drawn(self) -> tuple[Line | None, ...]:
        """The lines a viewer draws: the lane's bounds, or the one line."""
        return (self.left, self.right) if self.left is not None or self.right is not None else (self.centre,)


def one_line_lanes(
    edges: np.ndarray, params: HoughParams, roi_top: int | None, model: str, expected_x: float | None
) -> OneLineLanes:
    """Run the finder of ``model`` (``centre`` or ``centre+edge``) on a binary feature map."""
    if model == "centre":
        centre, votes = find_centre(edges, params, roi_top, expected_x)
        return OneLineLanes(None, None, centre, 0, 0, votes)
    if model == "centre+edge":
        left, right, n_left, n_right = find_centre_edge(edges, params, roi_top)
        return OneLineLanes(left, right, left, n_left, n_right, n_left)
    raise ValueError(f"unknown lane model {model!r}")
