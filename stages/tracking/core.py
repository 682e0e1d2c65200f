"""Tracking core: Kalman-tracked lanes -> lane-centre position, its smoothings, and the stop decision.

The paper tracks each lane's (rho, theta) with a Kalman filter so that frames without a detection, or
with a false one, do not reach the steering; takes the midpoint of the two lanes at the ROI's top row
as the position; smooths it (Past Accumulated Average or a Kalman filter); and stops after eight
frames without a lane. This module is that, pure: explicit parameters, one ``update`` per frame, no
clock, bus or config.

Per lane (``LaneTrack``): a constant-velocity Kalman filter on (rho, theta) in OpenCV's normal form.
The origin of (rho, theta) is the image's top-left corner, far from the lanes, so a small turn of a
lane about its visible middle moves rho a lot, and by a different amount on each side (about 1 px
per degree for a left lane at 320x240, about 5 px per degree for a right one). Noises stated as
independent rho and theta variances would therefore gate the two sides differently and misjudge
rotations. Ours are stated in pixels instead, as the error of the lane's x at the ROI's top and
bottom rows, and mapped to (rho, theta) through the Jacobian at the lane's current geometry; the
innovation gate is then a chi-square test on the squared Mahalanobis distance.

Side life cycle: a detection that passes the gate updates the filter (``measured``); a side with no
detection is predicted only (``predicted``), and so is one whose detection fails the gate
(``rejected``). After ``max_predict_frames`` frames without an update the side is ``lost``: it has
no line, and the position comes from the other lane plus or minus half the recent lane width. A lost
side re-initialises from detections once ``reacquire_frames`` consecutive ones agree with each other
(within ``reacquire_tolerance_px`` at the ROI's top and bottom rows, of the last detection or of
where the last two put this one), so a track that diverged, or a lane that really jumped, is picked
up again instead of being gated out forever; the filter restarts moving as the last two detections
moved. An active side whose detections are gated out ``restart_after_rejected`` frames running while
agreeing with each other restarts at once: the filter, not the lane, is wrong (an S-bend at 6 fps
reverses a lane's motion within a few frames, and the constant-velocity prediction runs off the
other way). A prediction that leaves the frame by more than a frame's width is dropped (lost) at once.

Curved lanes (``Curve``, from the ``curve`` lane model): the (rho, theta) filter tracks the lane's
chord between the ROI's top and bottom rows, so everything above holds unchanged (the gate, the life
cycle, the position at the ROI's top row, which is the chord's); the bow, how far the curve's middle
lies off its chord, has a random-walk Kalman filter of its own beside it (``bow_process_std_px`` a
frame, measured with ``measurement_std_px``), updated whenever the chord's detection is accepted and
started with it. Straight detections give straight tracked lanes, exactly as before.

Pixel-valued parameters are given for a 320-pixel-wide frame (the paper's) and scaled by
``width / 320``.

Importing this module imports filterpy, which loads scipy (about 1 s); only this stage needs it.
"""

from __future__ import annotations

import collections
import logging
import math
from dataclasses import dataclass
from enum import StrEnum

import numpy as np
from filterpy.kalman import KalmanFilter

from lanepilot.base.schema.tracking import REFERENCE_WIDTH, TrackingParams

from ..hough.curves import Curve
from ..lanes import Line, rho_theta_through

__all__ = ["LaneTrack", "LaneTracker", "PositionFilter", "SideStatus", "TrackOutput", "TrackingParams"]

log = logging.getLogger(__name__)


# Numerical-Jacobian step in pixels; lanes are tens of pixels long, so 0.5 px is well inside linear.
_JACOBIAN_STEP_PX = 0.5
# Keep a predicted theta off 0 and pi, where a line is vertical and has no slope/intercept form.
_THETA_MARGIN = 1e-3


def _line_of(rho: float, theta: float, pivot_y: float | None = None) -> Line:
    """The Line of a filter state, with theta folded into [0, pi) and kept off the vertical.

    Kept off the vertical, the line turns about the origin, so its x moves by about y * 1e-3 px;
    with ``pivot_y`` (a centre line, which is vertical when straight under the camera) it turns
    about that row instead, keeping its x there.
    """
    if theta >= math.pi:
        rho, theta = -rho, theta - math.pi
    elif theta < 0.0:
        rho, theta = -rho, theta + math.pi
    kept = min(max(theta, _THETA_MARGIN), math.pi - _THETA_MARGIN)
    if pivot_y is not None and kept != theta:
        x = (rho - pivot_y * math.sin(theta)) / math.cos(theta)
        rho = x * math.cos(kept) + pivot_y * math.sin(kept)
    return Line.from_rho_theta(rho, kept)


class SideStatus(StrEnum):
    """Where a side's line came from this frame."""

    MEASURED = "measured"  # a detection passed the gate and updated the filter
    PREDICTED = "predicted"  # no detection; the filter's prediction stands in
    REJECTED = "rejected"  # a detection failed the gate; the filter's prediction stands in
    LOST = "lost"  # never seen, or predicted-only for longer than max_predict_frames: no line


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


def _cv_transition() -> np.ndarray:
    """Constant-velocity transition for a 2-D value and its rate, one frame per step."""
    f = np.eye(4)
    f[0, 2] = f[1, 3] = 1.0
    return f


class LaneTrack:
    """One lane's (rho, theta) Kalman filter and its measured / predicted / rejected / lost life cycle."""

    def __init__(self, params: TrackingParams, width: int, roi_top: int, bottom: int,
                 pivot_vertical: bool = False) -> None:
        """``pivot_vertical``: a (near) vertical line keeps its x at the ROI's top row, where the
        position is measured (``_line_of``)."""
        self._p = params
        self._rows = (float(roi_top), float(bottom))
        self._pivot = float(roi_top) if pivot_vertical else None
        self._x_range = (-float(width), 2.0 * width)
        scale = width / REFERENCE_WIDTH
        self._meas_var = (params.measurement_std_px * scale) ** 2
        self._accel_var = (params.process_accel_std_px * scale) ** 2
        self._vel_var = (params.initial_velocity_std_px * scale) ** 2
        self._tolerance = params.reacquire_tolerance_px * scale
        self._kf = KalmanFilter(dim_x=4, dim_z=2)
        self._kf.F = _cv_transition()
        self._kf.H = np.hstack([np.eye(2), np.zeros((2, 2))])
        self.active = False
        self.misses = 0
        self.line: Line | None = None
        self.status = SideStatus.LOST
        self._last_rows: tuple[float, float] | None = None
        self._before_last_rows: tuple[float, float] | None = None
        self._agreeing = 0
        self._rejected_run = 0
        self.restarted = False
        self._bow_process_var = (params.bow_process_std_px * scale) ** 2
        self._bow: float | None = None
        self._bow_var = 0.0

    def _rows_x(self, line: Line) -> tuple[float, float]:
        return line.x_at(self._rows[0]), line.x_at(self._rows[1])

    def _rho_theta(self, x_top: float, x_bottom: float) -> np.ndarray:
        return np.array(rho_theta_through(x_top, self._rows[0], x_bottom, self._rows[1]))

    def _pixel_cov(self, rho_theta: np.ndarray, variance: float) -> np.ndarray:
        """A (rho, theta) covariance for independent pixel errors of ``variance`` at the two rows."""
        x_top, x_bottom = self._rows_x(_line_of(float(rho_theta[0]), float(rho_theta[1]), self._pivot))
        h = _JACOBIAN_STEP_PX
        d_top = self._aligned(self._rho_theta(x_top + h, x_bottom), rho_theta) - self._aligned(
            self._rho_theta(x_top - h, x_bottom), rho_theta
        )
        d_bottom = self._aligned(self._rho_theta(x_top, x_bottom + h), rho_theta) - self._aligned(
            self._rho_theta(x_top, x_bottom - h), rho_theta
        )
        jac = np.column_stack([d_top, d_bottom]) / (2.0 * h)
        return variance * (jac @ jac.T)

    @staticmethod
    def _aligned(z: np.ndarray, ref: np.ndarray) -> np.ndarray:
        """``z`` on the branch nearest ``ref``; (rho, theta) and (-rho, theta - pi) are the same line."""
        if z[1] - ref[1] > math.pi / 2:
            return np.array([-z[0], z[1] - math.pi])
        if ref[1] - z[1] > math.pi / 2:
            return np.array([-z[0], z[1] + math.pi])
        return z

    def _state_line(self) -> Line | None:
        """The filter's line, or None once it has left the frame by more than a frame's width."""
        line = _line_of(float(self._kf.x[0, 0]), float(self._kf.x[1, 0]), self._pivot)
        low, high = self._x_range
        if not all(low <= x <= high for x in self._rows_x(line)):
            return None
        return line

    def _start(self, rows_x: tuple[float, float], previous: tuple[float, float] | None) -> None:
        """Start the filter at this detection, moving as it moved since the previous one."""
        z = self._rho_theta(*rows_x)
        velocity = np.zeros(2) if previous is None else z - self._aligned(self._rho_theta(*previous), z)
        r = self._pixel_cov(z, self._meas_var)
        self._kf.x = np.array([[z[0]], [z[1]], [velocity[0]], [velocity[1]]])
        self._kf.P = np.block([[r, np.zeros((2, 2))], [np.zeros((2, 2)), self._pixel_cov(z, self._vel_var)]])
        self.active = True
        self.misses = 0
        self._rejected_run = 0

    def _close(self, rows_x: tuple[float, float], expected: tuple[float, float]) -> bool:
        return max(abs(rows_x[0] - expected[0]), abs(rows_x[1] - expected[1])) <= self._tolerance

    def _agrees_with_last(self, rows_x: tuple[float, float]) -> bool:
        last, before = self._last_rows, self._before_last_rows
        if last is None:
            return False
        if self._close(rows_x, last):
            return True
        return before is not None and self._close(rows_x, (2 * last[0] - before[0], 2 * last[1] - before[1]))

    def _bow_of(self, detection: Line | None) -> float | None:
        """The detection's bow between this track's rows, None for a straight one."""
        if not isinstance(detection, Curve):
            return None
        return detection.reframed(*self._rows).bow

    def _step_bow(self, measured: bool, bow: float | None, started: bool) -> None:
        """The bow's random walk: start with the chord, predict every frame, update with an accepted chord."""
        if started:
            self._bow, self._bow_var = bow, self._meas_var
            return
        if self._bow is None:
            if measured and bow is not None:
                self._bow, self._bow_var = bow, self._meas_var
            return
        self._bow_var += self._bow_process_var
        if measured and bow is not None:
            gain = self._bow_var / (self._bow_var + self._meas_var)
            self._bow += gain * (bow - self._bow)
            self._bow_var *= 1.0 - gain

    def _output_line(self) -> Line | None:
        line = self._state_line()
        if line is None or self._bow is None:
            return line
        top, bottom = self._rows
        return Curve.from_rows(line.x_at(top), line.x_at(bottom), self._bow, top, bottom)

    def step(self, detection: Line | None) -> SideStatus:
        """Advance one frame with this frame's detection (None if the side was not detected)."""
        bow = self._bow_of(detection)
        rows_x = self._rows_x(detection) if detection is not None else None
        if rows_x is not None and not all(math.isfinite(v) for v in rows_x):
            rows_x = None
        if rows_x is None:
            self._agreeing = 0
        else:
            self._agreeing = self._agreeing + 1 if self._agrees_with_last(rows_x) else 1
        previous, self._last_rows = self._last_rows, rows_x
        self._before_last_rows = previous if rows_x is not None else None
        self.restarted = False

        if self.active:
            self.status = self._step_active(rows_x)
            self._step_bow(self.status is SideStatus.MEASURED, bow, started=False)
            self._rejected_run = self._rejected_run + 1 if self.status is SideStatus.REJECTED else 0
            if min(self._rejected_run, self._agreeing) >= self._p.restart_after_rejected:
                self.active = False
                log.debug("%d agreeing detections gated out: restarting the track", self._rejected_run)
        if not self.active:
            if rows_x is not None and self._agreeing >= self._p.reacquire_frames:
                self._start(rows_x, previous if self._agreeing > 1 else None)
                self._step_bow(True, bow, started=True)
                self.restarted = True
                self.status = SideStatus.MEASURED
                log.debug("track (re)started at x=%.1f, %.1f", *rows_x)
            else:
                self.status = SideStatus.LOST
        self.line = self._output_line() if self.active else None
        if self.active and self.line is None:
            self.active = False
            self.status = SideStatus.LOST
        return self.status

    def _step_active(self, rows_x: tuple[float, float] | None) -> SideStatus:
        kf = self._kf
        prior = kf.x[:2, 0].copy()
        sigma = self._pixel_cov(prior, self._accel_var)
        kf.predict(Q=np.block([[sigma / 4.0, sigma / 2.0], [sigma / 2.0, sigma]]))
        status = SideStatus.PREDICTED
        if rows_x is not None:
            z = self._aligned(self._rho_theta(*rows_x), kf.x[:2, 0])
            r = self._pixel_cov(z, self._meas_var)
            innovation = z - kf.x[:2, 0]
            s = kf.P[:2, :2] + r
            d2 = float(innovation @ np.linalg.solve(s, innovation))
            if d2 <= self._p.gate_chi2:
                kf.update(z.reshape(2, 1), R=r)
                self.misses = 0
                return SideStatus.MEASURED
            status = SideStatus.REJECTED
            log.debug("detection gated out: d2=%.1f > %.1f", d2, self._p.gate_chi2)
        self.misses += 1
        # A lane not measured this frame slows in the image (``predicted_speed_keep``): a constant
        # speed carried through a run of missed or gated-out frames sweeps the predicted lane, and the
        # position with it, ever further the way the car was turning, and the car follows it off.
        kf.x[2:] *= self._p.predicted_speed_keep
        if self.misses > self._p.max_predict_frames:
            self.active = False
            log.debug("track lost after %d predict-only frames", self.misses - 1)
        return status


class PositionFilter:
    """Constant-velocity Kalman filter on the position; reports the posterior (see ``LaneTracker``)."""

    def __init__(self, params: TrackingParams, scale: float) -> None:
        self._kf = KalmanFilter(dim_x=2, dim_z=1)
        self._kf.F = np.array([[1.0, 1.0], [0.0, 1.0]])
        self._kf.H = np.array([[1.0, 0.0]])
        self._kf.R = np.array([[(params.position_measurement_std_px * scale) ** 2]])
        accel_var = (params.position_accel_std_px * scale) ** 2
        self._kf.Q = accel_var * np.array([[0.25, 0.5], [0.5, 1.0]])
        self._init_p = np.diag([self._kf.R[0, 0], (params.initial_velocity_std_px * scale) ** 2])
        self.active = False

    def reset(self) -> None:
        self.active = False

    def step(self, measurement: float) -> float:
        """Fold in this frame's position and return the posterior."""
        if not self.active:
            self._kf.x = np.array([[measurement], [0.0]])
            self._kf.P = self._init_p.copy()
            self.active = True
            return measurement
        self._kf.predict()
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

    def update(self, left: Line | None, right: Line | None) -> TrackOutput:
        """Advance one frame with this frame's detected lanes (None for a side not detected)."""
        left_status = self.left.step(left)
        right_status = self.right.step(right)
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
            kalman = self._kalman.step(raw)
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
