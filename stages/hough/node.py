"""Hough stage process: edge maps -> one averaged left and one right lane, with segment counts."""

from __future__ import annotations

import logging

import numpy as np

from lanepilot.bus.messages import Edges, Lanes
from lanepilot.bus.node import StageNode
from lanepilot.bus.topics import EDGES, LANES
from lanepilot.config import AppConfig
from lanepilot.lifecycle import StopFlag
from lanepilot.stage_runner import run_stage
from lanepilot.stages.hough.core import detect_lanes

log = logging.getLogger("hough")


def hough_loop(config: AppConfig, node: StageNode, stop: StopFlag) -> None:
    params = config.hough
    edges_sub = node.subscribe(EDGES)
    lanes_pub = node.publisher(LANES)
    node.ready()
    while not stop.is_set():
        item = edges_sub.take(timeout=0.2)
        if item is None:
            continue
        edges: Edges = item[0]
        found = detect_lanes(edges.image(), params)
        left, right = found.left, found.right
        lanes_pub.put(Lanes(
            header=edges.header.derive(), width=edges.width, height=edges.height, roi_top=edges.roi_top,
            left_slope=left.slope if left else None, left_intercept=left.intercept if left else None,
            right_slope=right.slope if right else None, right_intercept=right.intercept if right else None,
            n_segments=found.n_segments, n_left=found.n_left, n_right=found.n_right,
            truth_center=edges.truth_center, truth_row=edges.truth_row,
            segments=np.asarray(found.segments, dtype=np.int16).reshape(-1, 4)))


def main(argv: list[str] | None = None) -> int:
    return run_stage("hough", hough_loop, argv)


if __name__ == "__main__":
    raise SystemExit(main())
