"""Tracking the one-line lane models (issue 17): the same Kalman, PAA, stop and resume rules as a pair.

``centre``: one ``LaneTrack`` (the pair's per-lane (rho, theta) Kalman filter, gate and life cycle)
follows the line. A dashed line is voted from its dashes in every frame, so a frame without a line
is rare: a dash that has just left the ROI and the next not yet in it, a worn patch, glare. Such a
frame is bridged from the line's history, the filter's prediction standing in (``predicted``), for
at most ``max_predict_frames`` frames running; after that bound the line is ``lost`` and gives no
position. The position is the line's x at the ROI's top row less ``centre_offset`` (px right of the
image centre where the car keeps the line), so it is the image centre when the line is where it
should be, and the serial stage maps it to 1..99 exactly as a lane centre. PAA and the position's
Kalman filter smooth it as for a pair, and are emptied when the line is lost or its track restarts.
The car stops after ``stop_after_frames`` frames without a measured line and drives again once the
line has been measured ``resume_after_frames`` frames running (and starts so with
``start_stopped``): the pair's "both sides" is the one line here.

``centre+edge``: the centre line and the edge line bound the lane the car keeps to, so they are
tracked as a pair (left and right), unchanged; the centre line is reported as well, as ``centre``.
"""

from __future__ import annotations

import collections
import dataclasses
import logging

from lanepilot.base.schema.tracking import REFERENCE_WIDTH, TrackingParams

from ..lanes import Line
from .core import LaneTracker, PositionFilter, TrackOutput
from .lanetrack import LaneTrack, SideStatus

__all__ = ["CentreEdgeTracker", "CentreTracker", "make_tracker"]

log = logging.getLogger(__name__)


class CentreTracker:
    """Per-frame tracker of one line: its ``LaneTrack``, the position and its smoothings, the stop latch."""

    def __init__(self, params: TrackingParams, width: int, height: int, roi_top: int,
                 centre_offset: float = 0.0) -> None:
        if width < 2 or height < 2 or not 0 <= roi_top < height - 1:
            raise ValueError(f"bad frame geometry: width={width}, height={height}, roi_top={roi_top}")
        self.params = params
        self.width = width
        self.roi_top = roi_top
        self.setpoint = width / 2.0
        self.offset_px = centre_offset * width
        self.track = LaneTrack(params, width, roi_top, height - 1, pivot_vertical=True)
        self._paa: collections.deque[float] = collections.deque(maxlen=params.paa_window)
        self._kalman = PositionFilter(params, width / REFERENCE_WIDTH)
        self._no_line = 0
        self._seen = 0
        self.stopped = params.start_stopped

    def _update_stop(self, measured: bool) -> None:
        self._no_line = 0 if measured else self._no_line + 1
        self._seen = self._seen + 1 if measured else 0
        if not self.stopped and self._no_line >= self.params.stop_after_frames:
            self.stopped = True
            log.info("stop: no line for %d frames", self._no_line)
        elif self.stopped and self._seen >= self.params.resume_after_frames:
            self.stopped = False
            log.info("resume: the line measured for %d frames", self._seen)

    def update(self, centre: Line | None, interval: float = 1.0) -> TrackOutput:
        """Advance one frame with this frame's detected line (None when none was found), ``interval``
        frames at ``noise_reference_fps`` after the last."""
        status = self.track.step(centre, interval)
        line = self.track.line
        raw = None if line is None else line.x_at(self.roi_top) - self.offset_px
        if raw is None or self.track.restarted:
            self._paa.clear()
            self._kalman.reset()
        if raw is None:
            paa = kalman = None
        else:
            self._paa.append(raw)
            paa = sum(self._paa) / len(self._paa)
            kalman = self._kalman.step(raw, interval)
        self._update_stop(status is SideStatus.MEASURED)
        chosen = {"none": raw, "paa": paa, "kalman": kalman}[self.params.smoothing]
        return TrackOutput(
            position=chosen, position_raw=raw, position_paa=paa, position_kalman=kalman,
            smoothing=self.params.smoothing, setpoint=self.setpoint, left=None, right=None,
            left_status=SideStatus.LOST, right_status=SideStatus.LOST, lane_width=None, stop=self.stopped,
            no_lane_frames=self._no_line, model="centre", centre=line, centre_status=status,
            centre_offset=self.offset_px,
        )


class CentreEdgeTracker(LaneTracker):
    """The ``centre+edge`` model: the pair tracker over (centre line, edge line), the centre reported too."""

    def update(self, left: Line | None, right: Line | None, interval: float = 1.0) -> TrackOutput:
        out = super().update(left, right, interval)
        return dataclasses.replace(out, model="centre+edge", centre=out.left, centre_status=out.left_status)


def make_tracker(model: str, params: TrackingParams, width: int, height: int, roi_top: int,
                 centre_offset: float = 0.0) -> LaneTracker | CentreTracker:
    """The tracker of a lane model; ``centre_offset`` (of the width) is the ``centre`` model's."""
    if model == "centre":
        return CentreTracker(params, width, height, roi_top, centre_offset)
    if model == "centre+edge":
        return CentreEdgeTracker(params, width, height, roi_top)
    if model == "pair":
        return LaneTracker(params, width, height, roi_top)
    raise ValueError(f"unknown lane model {model!r}")
