"""Tracking stage process: averaged lanes -> tracked lanes, three smoothed positions, and a command."""

from __future__ import annotations

import logging

from lanepilot.bus.messages import SIDE_STATUSES, SMOOTHINGS, Lanes, Steering
from lanepilot.bus.node import StageNode
from lanepilot.bus.topics import LANES, STEERING
from lanepilot.config import AppConfig
from lanepilot.lifecycle import StopFlag
from lanepilot.stage_runner import run_stage
from lanepilot.stages.lanes import Line
from lanepilot.stages.tracking.core import LaneTracker

log = logging.getLogger("tracking")


def _line(slope: float | None, intercept: float | None) -> Line | None:
    return None if slope is None or intercept is None else Line(slope, intercept)


def _status(name: str) -> int:
    return SIDE_STATUSES.index(name) if name in SIDE_STATUSES else 0


def tracking_loop(config: AppConfig, node: StageNode, stop: StopFlag) -> None:
    params = config.tracking
    lanes_sub = node.subscribe(LANES)
    steering_pub = node.publisher(STEERING)
    tracker: LaneTracker | None = None
    geometry: tuple[int, int, int] | None = None
    node.ready()
    while not stop.is_set():
        item = lanes_sub.take(timeout=0.2)
        if item is None:
            continue
        lanes: Lanes = item[0]
        if geometry != (lanes.width, lanes.height, lanes.roi_top) or tracker is None:
            geometry = (lanes.width, lanes.height, lanes.roi_top)
            tracker = LaneTracker(params, lanes.width, lanes.height, lanes.roi_top)
        out = tracker.update(_line(lanes.left_slope, lanes.left_intercept),
                             _line(lanes.right_slope, lanes.right_intercept))
        node.counters["stops"] += int(out.stop)
        steering_pub.put(Steering(
            header=lanes.header.derive(), width=lanes.width, height=lanes.height, roi_top=lanes.roi_top,
            left_slope=out.left.slope if out.left else None,
            left_intercept=out.left.intercept if out.left else None,
            right_slope=out.right.slope if out.right else None,
            right_intercept=out.right.intercept if out.right else None,
            left_status=_status(out.left_status), right_status=_status(out.right_status),
            lane_width=out.lane_width, position_raw=out.position_raw, position_paa=out.position_paa,
            position_kalman=out.position_kalman, smoothing=SMOOTHINGS.index(params.smoothing),
            position=None if out.stop else out.position, stop=out.stop,
            truth_center=lanes.truth_center, truth_row=lanes.truth_row))


def main(argv: list[str] | None = None) -> int:
    return run_stage("tracking", tracking_loop, argv)


if __name__ == "__main__":
    raise SystemExit(main())
