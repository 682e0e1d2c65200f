"""Tracking as one step, lanes in, steering out: shared by the process shell and the in-process runner."""

from __future__ import annotations

from dataclasses import fields

from lanepilot.base.messages import SIDE_STATUSES, SMOOTHINGS, Lanes, Steering
from lanepilot.base.schema.lanes import LANE_MODELS
from lanepilot.base.schema.tracking import TrackingParams
from lanepilot.stages.hough.curves import Curve
from lanepilot.stages.lanes import Line
from lanepilot.stages.tracking.centre import CentreTracker, make_tracker
from lanepilot.stages.tracking.core import LaneTracker
from lanepilot.stages.tracking.interval import FrameInterval


def _line(lanes: Lanes, side: str) -> Line | None:
    """A side of the Lanes message: its line, or the curve its bow makes of that chord."""
    slope, intercept = getattr(lanes, f"{side}_slope"), getattr(lanes, f"{side}_intercept")
    if slope is None or intercept is None:
        return None
    bow = getattr(lanes, f"{side}_bow")
    if bow is None or lanes.roi_top >= lanes.height - 1:
        return Line(slope, intercept)
    return Curve(slope, intercept, bow, float(lanes.roi_top), float(lanes.height - 1))


def _status(name: str) -> int:
    return SIDE_STATUSES.index(name) if name in SIDE_STATUSES else 0


LIVE_TRACKING_KEYS = frozenset({"smoothing", "stop_after_frames", "resume_after_frames", "lane_width_alpha"})
"""Read by the tracker on every update, so they change without a restart."""


class TrackingStep:
    """Holds the tracker; a new one starts whenever the frame geometry or the lane model changes.

    The lane model tracked is the one hough says it looked for (the Lanes message's ``model``), so
    the two stages never disagree; ``centre_offset`` is the ``[lanes]`` section's (of the width).
    ``frame_rate`` is ``capture.fps``: the rate the camera is held to, or 0 when it sets its own
    (``interval``: each frame's time since the last, which the tracker's noises are scaled to).
    """

    def __init__(self, params: TrackingParams, centre_offset: float = 0.0, frame_rate: float = 0.0) -> None:
        self.params = params
        self.centre_offset = centre_offset
        self.frame_rate = frame_rate
        self._interval = FrameInterval(params.noise_reference_fps, frame_rate)
        self.stops = 0
        self._tracker: LaneTracker | CentreTracker | None = None
        self._geometry: tuple[int, int, int, int] | None = None

    def retune(self, params: TrackingParams) -> None:
        """Live parameters (``lanepilot param set``). Smoothing and the stop/resume counts apply to the
        running tracker; anything its filters were built from (noises, windows) restarts it, and the
        car then holds still until both lanes are seen again (``resume_after_frames``)."""
        changed = {f.name for f in fields(params) if getattr(params, f.name) != getattr(self.params, f.name)}
        if self._tracker is not None and changed <= LIVE_TRACKING_KEYS:
            self._tracker.params = params
        else:
            self._tracker = None
        if params.noise_reference_fps != self.params.noise_reference_fps:
            self._interval = FrameInterval(params.noise_reference_fps, self.frame_rate)
        self.params = params

    def stats(self) -> dict[str, int]:
        """For the stage's 1 Hz report: how many frames it told the car to stop."""
        return {"stops": self.stops}

    def __call__(self, lanes: Lanes) -> Steering:
        geometry = (lanes.width, lanes.height, lanes.roi_top, lanes.model)
        if self._tracker is None or geometry != self._geometry:
            self._geometry = geometry
            self._tracker = make_tracker(LANE_MODELS[lanes.model], self.params, lanes.width, lanes.height,
                                         lanes.roi_top, self.centre_offset)
        interval = self._interval(lanes.header)
        if isinstance(self._tracker, CentreTracker):
            out = self._tracker.update(_line(lanes, "centre"), interval)
        else:
            out = self._tracker.update(_line(lanes, "left"), _line(lanes, "right"), interval)
        self.stops += int(out.stop)
        return Steering(
            header=lanes.header.derive(), width=lanes.width, height=lanes.height, roi_top=lanes.roi_top,
            left_slope=out.left.slope if out.left else None,
            left_intercept=out.left.intercept if out.left else None,
            right_slope=out.right.slope if out.right else None,
            right_intercept=out.right.intercept if out.right else None,
            left_status=_status(out.left_status), right_status=_status(out.right_status),
            lane_width=out.lane_width, position_raw=out.position_raw, position_paa=out.position_paa,
            position_kalman=out.position_kalman, smoothing=SMOOTHINGS.index(self.params.smoothing),
            position=None if out.stop else out.position, stop=out.stop,
            truth_center=lanes.truth_center, truth_row=lanes.truth_row, model=lanes.model,
            centre_slope=out.centre.slope if out.centre else None,
            centre_intercept=out.centre.intercept if out.centre else None,
            centre_status=_status(out.centre_status), centre_offset=out.centre_offset)
