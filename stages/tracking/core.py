"""Tracking core: Kalman-tracked lanes -> lane-centre position, its smoothings, and the stop decision.

The paper tracks each lane's (rho, theta) with a Kalman filter so that frames without a detection, or
with a false one, do not reach the steering; takes the midpoint of the two lanes at the ROI's top row
as the position; smooths it (Past Accumulated Average or a Kalman filter); and stops after eight
frames without a lane. This module is that, pure: explicit parameters, one ``update`` per frame, no
clock, bus or config.

Per lane: ``lanetrack.LaneTrack`` (the Kalman filter, the gate, the life cycle and the bow).

Pixel-valued parameters are given for a 320-pixel-wide frame (the paper's) and scaled by
``width / 320``.

Importing this module imports filterpy, which loads scipy (about 1 s); only this stage needs it.
"""

from __future__ import annotations

import collections
import logging
import math
from dataclasses import dataclass

import numpy as np
from filterpy.kalman import KalmanFilter

from lanepilot.base.schema.tracking import REFERENCE_WIDTH, TrackingParams

from ..lanes import Line
from .lanetrack import LaneTrack, SideStatus, cv_process_noise, cv_transition

__all__ = ["LaneTrack", "LaneTracker", "PositionFilter", "SideStatus", "TrackOutput", "TrackingParams"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class TrackOutput:
    """One frame's tracking result.

    ``position`` is the smoothing named by ``smoothing``; the other two are carried so that they can
    be compared. Positions are x in pixels at the ROI's top row, None when no lane gives one.
    ``stop`` is True while the car must not drive; ``position`` is still reported then.
    """

    position: float | None
    position_raw: float | None
    position_paa: float | None
    position_kalman: float | None
    smoothing: str
    setpoint: float
    left: Line | None
    right: Line | None
    left_status: SideStatus
    right_status: SideStatus
    lane_width: float | None
    stop: bool
    no_lane_frames: int
    model: str = "pair"
    """The lane model tracked (``[lanes] model``); the fields below are the one-line models'."""
    centre: Line | None = None
    centre_status: SideStatus = SideStatus.LOST
    centre_offset: float | None = None
    """px right of the image centre the ``centre`` model keeps its line (the positions are the line's
    x less this); None for the other models."""


class PositionFilter:
    """Constant-velocity Kalman filter on the position; reports the posterior (see ``LaneTracker``).

    Its noises are per frame at ``noise_reference_fps``, and each step is given the time since the
    last in such frames, as ``LaneTrack``'s are."""

    def __init__(self, params: TrackingParams, scale: float) -> None:
        self._kf = KalmanFilter(dim_x=2, dim_z=1)
        self._kf.H = np.array([[1.0, 0.0]])
        self._kf.R = np.array([[(params.position_measurement_std_px * scale) ** 2]])
        self._accel_var = np.array([[(params.position_accel_std_px * scale) ** 2]])
        self._init_p = np.diag([self._kf.R[0, 0], (params.initial_velocity_std_px * scale) ** 2])
        self.active = False

    def reset(self) -> None:
        self.active = False

    def step(self, measurement: float, interval: float = 1.0) -> float:
        """Fold in this frame's position, ``interval`` reference frames after the last, and return the posterior."""
        if not self.active:
            self._kf.x = np.array([[measurement], [0.0]])
            self._kf.P = self._init_p.copy()
            self.active = True
            return measurement
        self._kf.predict(F=cv_transition(1, interval), Q=cv_process_noise(self._accel_var, interval))
        self._kf.update(np.array([[measurement]]))
        return float(self._kf.x[0, 0])


class LaneTracker:
    """Per-frame tracker: two ``LaneTrack``s, the position and its smoothings, and the stop latch.

    The Kalman-smoothed position is the filter's posterior, x(k|k): the estimate after this frame's
    midpoint has been folded in. The prior x(k|k-1) would ignore the newest frame and so answer every
    change one frame late; the posterior of a constant-velocity filter follows a steadily moving
    position with no lag, which is the behaviour the paper reports for its "Kalman filter prediction"
    (no frame lag, unlike PAA's window).

    Gaps and start-up: while a side is only predicted, its predicted line still gives a midpoint, so
    the smoothers see no gap; but once it has gone unmeasured for more than ``predicted_side_frames``
    frames while the other side is measured, the measured side places the midpoint (plus or minus
    half the recent lane width) instead. A prediction carries the velocity of the lane's last
    measurements, and at 6 fps a few frames of it run far off in a curve, or after one false detection
    of a faint line, while the other lane is in plain view.

    A frame with no midpoint at all (both sides lost, or one lost before any lane width was seen)
    empties the PAA window and resets the position filter, so a value from before a stop never steers
    after it; all three positions are None on such a frame. A side that (re)starts resets them too: its
    old estimate was wrong, and the position filter would overshoot the step that re-acquisition makes.
    With ``start_stopped`` the tracker starts stopped and drives once both sides have been measured for
    ``resume_after_frames`` frames, as after a stop.
    """

    def __init__(self, params: TrackingParams, width: int, height: int, roi_top: int) -> None:
        if width < 2 or height < 2 or not 0 <= roi_top < height - 1:
            raise ValueError(f"bad frame geometry: width={width}, height={height}, roi_top={roi_top}")
        self.params = params
        self.width = width
        self.height = height
        self.roi_top = roi_top
        self.setpoint = width / 2.0
        scale = width / REFERENCE_WIDTH
        self.left = LaneTrack(params, width, roi_top, height - 1)
        self.right = LaneTrack(params, width, roi_top, height - 1)
        self._paa: collections.deque[float] = collections.deque(maxlen=params.paa_window)
        self._kalman = PositionFilter(params, scale)
        self.lane_width: float | None = None
        self._no_lane = 0
        self._both = 0
        self.stopped = params.start_stopped

    def _raw_position(self) -> float | None:
        top = self.roi_top
        left = self.left.line.x_at(top) if self.left.line is not None else None
        right = self.right.line.x_at(top) if self.right.line is not None else None
        if left is not None and right is not None and self.lane_width is not None:
            limit = self.params.predicted_side_frames
            if self.left.misses > limit and self.right.misses == 0:
                left = None
            elif self.right.misses > limit and self.left.misses == 0:
                right = None
        if left is not None and right is not None:
            return 0.5 * (left + right)
        if self.lane_width is None:
            return None
        if left is not None:
            return left + 0.5 * self.lane_width
        if right is not None:
            return right - 0.5 * self.lane_width
        return None

    def _keeps_lane_width(self, detection: Line, other: LaneTrack, is_left: bool, interval: float) -> bool:
        """A detection gives, with the other side's prediction for this frame, a lane width at the ROI's
        top within ``lane_width_tolerance`` of the recent one (a factor either way).

        A wrong detection (a line across the floor, a reflection, the far tape of a turn) that passes
        its own lane's gate at 6 fps, where the gate is wide, narrows or widens the lane beside a lane
        still in place, and the car steers at the false lane's middle. It is checked against the other
        side's prediction, not its detection, so that of a pair only the side that jumped is gated out.
        Only beside a side that would be predicted for at most ``predicted_side_frames`` frames with
        this one: on the real tape video, whose wide lens bends the lane's width in turns, checking
        beside older predictions lost 5 of 28 tracked frames, and checking track restarts too lost 1.
        Before a width is known nothing is checked.
        """
        tolerance = self.params.lane_width_tolerance
        if tolerance <= 0 or self.lane_width is None or other.misses + 1 > self.params.predicted_side_frames:
            return True
        predicted = other.predicted_line(interval)
        if predicted is None:
            return True
        x, x_other = detection.x_at(self.roi_top), predicted.x_at(self.roi_top)
        implied = (x_other - x) if is_left else (x - x_other)
        ratio = implied / self.lane_width
        return math.isfinite(ratio) and 1.0 / (1.0 + tolerance) <= ratio <= 1.0 + tolerance

    def _update_lane_width(self) -> None:
        if self.left.line is None or self.right.line is None:
            return
        width = self.right.line.x_at(self.roi_top) - self.left.line.x_at(self.roi_top)
        if width <= 0:
            return
        if self.lane_width is None:
            self.lane_width = width
        else:
            self.lane_width += self.params.lane_width_alpha * (width - self.lane_width)

    def _update_stop(self, left_measured: bool, right_measured: bool) -> None:
        self._no_lane = 0 if (left_measured or right_measured) else self._no_lane + 1
        self._both = self._both + 1 if (left_measured and right_measured) else 0
        if not self.stopped and self._no_lane >= self.params.stop_after_frames:
            self.stopped = True
            log.info("stop: no lane for %d frames", self._no_lane)
        elif self.stopped and self._both >= self.params.resume_after_frames:
            self.stopped = False
            log.info("resume: both lanes measured for %d frames", self._both)

    def update(self, left: Line | None, right: Line | None, interval: float = 1.0) -> TrackOutput:
        """Advance one frame with this frame's detected lanes (None for a side not detected);
        ``interval``: the time since the last frame, in frames at ``noise_reference_fps``."""
        # Both sides are checked against the other's prediction before either side steps.
        left_vetoed = left is not None and not self._keeps_lane_width(left, self.right, True, interval)
        right_vetoed = right is not None and not self._keeps_lane_width(right, self.left, False, interval)
        left_status = self.left.step(left, interval, vetoed=left_vetoed)
        right_status = self.right.step(right, interval, vetoed=right_vetoed)
        left_measured = left_status is SideStatus.MEASURED
        right_measured = right_status is SideStatus.MEASURED
        if left_measured and right_measured:
            self._update_lane_width()

        raw = self._raw_position()
        if raw is None or self.left.restarted or self.right.restarted:
            self._paa.clear()
            self._kalman.reset()
        if raw is None:
            paa = kalman = None
        else:
            self._paa.append(raw)
            paa = sum(self._paa) / len(self._paa)
            kalman = self._kalman.step(raw, interval)
        self._update_stop(left_measured, right_measured)

        chosen = {"none": raw, "paa": paa, "kalman": kalman}[self.params.smoothing]
        return TrackOutput(
            position=chosen,
            position_raw=raw,
            position_paa=paa,
            position_kalman=kalman,
            smoothing=self.params.smoothing,
            setpoint=self.setpoint,
            left=self.left.line,
            right=self.right.line,
            left_status=left_status,
            right_status=right_status,
            lane_width=self.lane_width,
            stop=self.stopped,
            no_lane_frames=self._no_lane,
        )
