"""Where the lane lines land in the image for a camera mounting: the check behind the default mount.

The ``paper`` preset's detector keeps lines whose angle a = degrees(atan2(y2 - y1, x2 - x1)) (y down,
x2 >= x1) lies in [-50, -25] (left) or [25, 55] (right), in the lower half of a 320x240 frame. This
projects a straight lane's two tape lines (their middles) through the camera model and measures
them there, so a mounting can be checked without rendering. Pure.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .camera import Intrinsics, Mount, Pose, View


@dataclass(frozen=True)
class LineInImage:
    """One tape line in the lower half of the frame: its angle and over how many rows it is visible."""

    angle_deg: float | None
    rows: int


def lane_lines_in_image(mount: Mount, line_offset_m: float, lateral_m: float = 0.0, heading_deg: float = 0.0,
                        size: tuple[int, int] = (320, 240)) -> tuple[LineInImage, LineInImage]:
    """(left, right) for a car ``lateral_m`` left of the lane centre, heading ``heading_deg`` off it."""
    k = Intrinsics.pi_camera_v1(*size)
    view = View.of(Pose(0.0, lateral_m, math.radians(heading_deg)), mount, k)
    ahead = np.linspace(0.05, 8.0, 800)
    out = []
    for side in (line_offset_m, -line_offset_m):
        uv, depth = view.project_floor(np.column_stack([ahead, np.full_like(ahead, side)]))
        w, h = size
        inside = (depth > 0) & (uv[:, 1] >= h / 2) & (uv[:, 1] <= h - 1) & (uv[:, 0] >= 0) & (uv[:, 0] <= w - 1)
        pts = uv[inside]
        if len(pts) < 2:
            out.append(LineInImage(None, 0))
            continue
        a, b = (pts[0], pts[-1]) if pts[-1, 0] >= pts[0, 0] else (pts[-1], pts[0])
        angle = math.degrees(math.atan2(b[1] - a[1], b[0] - a[0]))
        out.append(LineInImage(angle, int(round(pts[:, 1].max() - pts[:, 1].min()))))
    return out[0], out[1]
