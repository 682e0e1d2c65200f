"""One lane's track: a Kalman filter on its (rho, theta), its gate, its life cycle and its bow.

Per lane (``LaneTrack``): a constant-velocity Kalman filter on (rho, theta) in OpenCV's normal form.
The origin of (rho, theta) is the image's top-left corner, far from the lanes, so a small turn of a
lane about its visible middle moves rho a lot, and by a different amount on each side (about 1 px
per degree for a left lane at 320x240, about 5 px per degree for a right one). Noises stated as
independent rho and theta variances would therefore gate the two sides differently and misjudge
rotations. Ours are stated in pixels instead, as the error of the lane's x at the ROI's top and
bottom rows, and mapped to (rho, theta) through the Jacobian at the lane's current geometry; the
innovation gate is then a chi-square test on the squared Mahalanobis distance. A measurement's noise
is stated at the two ends of the part of the lane inside the frame (``_seen_rows``) rather than at
the ROI's rows: a lane that leaves the frame's side high was seen only down to there, and its x at
the bottom row is an extrapolation that swings with the angle. Taken as measured, that swing gated out
a lane whose top, where the position is read, had hardly moved (nine in ten of the detections gated
out in a 30 fps grand tour lay within 10 px of the true lane at the top row).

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
Each frame a side is not measured it keeps only ``predicted_speed_keep`` of its speed in the image,
so a run of gated-out frames in a turn cannot sweep the prediction, and the car, ever further.

Curved lanes (``Curve``, from the ``curve`` lane model): the (rho, theta) filter tracks the lane's
chord between the ROI's top and bottom rows, so everything above holds unchanged (the gate, the life
cycle, the position at the ROI's top row, which is the chord's); the bow, how far the curve's middle
lies off its chord, has a random-walk Kalman filter of its own beside it (``bow_process_std_px`` a
frame, measured with ``measurement_std_px``), updated whenever the chord's detection is accepted and
started with it. Straight detections give straight tracked lanes, exactly as before.

Frame rate: the noises, the initial speed and ``predicted_speed_keep`` are stated per frame at
``noise_reference_fps`` (6 fps, where they were tuned), and each step is given the time since the
last as ``interval``, in frames of that rate. Speeds are kept in pixels per reference frame; the
velocity's random walk grows its variance in proportion to the time, the bow's too, and a
prediction keeps ``predicted_speed_keep ** interval`` of its speed. So a lane's motion is allowed
the same spread a second at 30 fps as at 6, instead of 25 times as much a second (the per-frame
noises tuned at 6 fps let a 30 fps track accept a detection 55 px off after a few predicted frames
and run off with it); at the reference rate every step is exactly as before.

Pixel-valued parameters are given for a 320-pixel-wide frame (the paper's) and scaled by
``width / 320``.
"""

from __future__ import annotations

import logging
import math
from enum import StrEnum

import numpy as np
from filterpy.kalman import KalmanFilter

from lanepilot.base.schema.tracking import REFERENCE_WIDTH, TrackingParams

from ..hough.curves import Curve
from ..lanes import Line, rho_theta_through

__all__ = ["LaneTrack", "SideStatus"]

log = logging.getLogger(__name__)


# Numerical-Jacobian step in pixels; lanes are tens of pixels long, so 0.5 px is well inside linear.
_JACOBIAN_STEP_PX = 0.5
# A measurement's seen span is at least this share of the ROI's height (a lane clipped to a corner).
_MIN_SEEN_SHARE = 0.25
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


def cv_transition(dims: int, interval: float) -> np.ndarray:
    """Constant-velocity transition of a ``dims``-D value and its rate over ``interval`` time units."""
    f = np.eye(2 * dims)
    f[:dims, dims:] = interval * np.eye(dims)
    return f


def cv_process_noise(sigma: np.ndarray, interval: float) -> np.ndarray:
    """Process noise of a constant-velocity state over ``interval``: a rate random walk of covariance
    ``sigma`` per unit of time, and the value it carries; at ``interval = 1`` the classic per-step
    white-acceleration noise, [[sigma/4, sigma/2], [sigma/2, sigma]]."""
    t = interval
    return np.block([[sigma * t**3 / 4.0, sigma * t**2 / 2.0], [sigma * t**2 / 2.0, sigma * t]])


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
        self._width = float(width)
        scale = width / REFERENCE_WIDTH
        self._meas_var = (params.measurement_std_px * scale) ** 2
        self._accel_var = (params.process_accel_std_px * scale) ** 2
        self._vel_var = (params.initial_velocity_std_px * scale) ** 2
        self._tolerance = params.reacquire_tolerance_px * scale
        self._kf = KalmanFilter(dim_x=4, dim_z=2)
        self._kf.F = cv_transition(2, 1.0)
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

    def _rho_theta(self, x_top: float, x_bottom: float, rows: tuple[float, float] | None = None) -> np.ndarray:
        top, bottom = rows or self._rows
        return np.array(rho_theta_through(x_top, top, x_bottom, bottom))

    def _seen_rows(self, line: Line) -> tuple[float, float]:
        """The rows between which ``line`` lies inside the frame: where a lane can have been seen.

        A lane that leaves the frame's side above the bottom row was seen only down to that row, and
        its x at the bottom row is an extrapolation; so is its x at the top row when it enters the
        frame lower. The span is kept to at least ``_MIN_SEEN_SHARE`` of the ROI's height."""
        top, bottom = self._rows
        rows = [top, bottom]
        if line.slope != 0.0:
            edges = sorted(line.y_at(x) for x in (0.0, self._width - 1.0))
            rows = [min(max(top, edges[0]), bottom), max(min(bottom, edges[1]), top)]
        least = _MIN_SEEN_SHARE * (bottom - top)
        if rows[1] - rows[0] < least:
            middle = min(max(0.5 * (rows[0] + rows[1]), top + least / 2), bottom - least / 2)
            rows = [middle - least / 2, middle + least / 2]
        return rows[0], rows[1]

    def _pixel_cov(self, rho_theta: np.ndarray, variance: float, seen: bool = False) -> np.ndarray:
        """A (rho, theta) covariance for independent pixel errors of ``variance`` at the two rows, or,
        with ``seen``, at the two ends of the part of the line inside the frame (a measurement's)."""
        line = _line_of(float(rho_theta[0]), float(rho_theta[1]), self._pivot)
        rows = self._seen_rows(line) if seen else self._rows
        x_top, x_bottom = line.x_at(rows[0]), line.x_at(rows[1])
        h = _JACOBIAN_STEP_PX
        d_top = self._aligned(self._rho_theta(x_top + h, x_bottom, rows), rho_theta) - self._aligned(
            self._rho_theta(x_top - h, x_bottom, rows), rho_theta
        )
        d_bottom = self._aligned(self._rho_theta(x_top, x_bottom + h, rows), rho_theta) - self._aligned(
            self._rho_theta(x_top, x_bottom - h, rows), rho_theta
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

    def predicted_line(self, interval: float = 1.0) -> Line | None:
        """Where this frame's prediction puts the lane, ``interval`` after the last frame, without
        stepping the filter (None while the track is not active); the chord, without the bow."""
        if not self.active:
            return None
        state = cv_transition(2, interval) @ self._kf.x[:, 0]
        return _line_of(float(state[0]), float(state[1]), self._pivot)

    def _state_line(self) -> Line | None:
        """The filter's line, or None once it has left the frame by more than a frame's width."""
        line = _line_of(float(self._kf.x[0, 0]), float(self._kf.x[1, 0]), self._pivot)
        low, high = self._x_range
        if not all(low <= x <= high for x in self._rows_x(line)):
            return None
        return line

    def _start(self, rows_x: tuple[float, float], previous: tuple[float, float] | None, interval: float) -> None:
        """Start the filter at this detection, moving as it moved since the previous one, ``interval`` ago."""
        z = self._rho_theta(*rows_x)
        velocity = (np.zeros(2) if previous is None
                    else (z - self._aligned(self._rho_theta(*previous), z)) / interval)
        r = self._pixel_cov(z, self._meas_var, seen=True)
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

    def _step_bow(self, measured: bool, bow: float | None, started: bool, interval: float = 1.0) -> None:
        """The bow's random walk: start with the chord, predict every frame, update with an accepted chord."""
        if started:
            self._bow, self._bow_var = bow, self._meas_var
            return
        if self._bow is None:
            if measured and bow is not None:
                self._bow, self._bow_var = bow, self._meas_var
            return
        self._bow_var += self._bow_process_var * interval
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

    def step(self, detection: Line | None, interval: float = 1.0, vetoed: bool = False) -> SideStatus:
        """Advance one frame with this frame's detection (None if the side was not detected);
        ``interval``: the time since the last frame, in frames at ``noise_reference_fps``; ``vetoed``:
        the detection failed a check beyond this lane's own gate (the lane width), and is gated out."""
        if not interval > 0.0:
            raise ValueError(f"interval must be > 0, got {interval}")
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
            self.status = self._step_active(None if vetoed else rows_x, interval)
            if vetoed and rows_x is not None and self.status is SideStatus.PREDICTED:
                self.status = SideStatus.REJECTED
            self._step_bow(self.status is SideStatus.MEASURED, bow, started=False, interval=interval)
            self._rejected_run = self._rejected_run + 1 if self.status is SideStatus.REJECTED else 0
            if min(self._rejected_run, self._agreeing) >= self._p.restart_after_rejected:
                self.active = False
                log.debug("%d agreeing detections gated out: restarting the track", self._rejected_run)
        if not self.active:
            if rows_x is not None and self._agreeing >= self._p.reacquire_frames:
                self._start(rows_x, previous if self._agreeing > 1 else None, interval)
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

    def _step_active(self, rows_x: tuple[float, float] | None, interval: float) -> SideStatus:
        kf = self._kf
        prior = kf.x[:2, 0].copy()
        sigma = self._pixel_cov(prior, self._accel_var)
        kf.predict(F=cv_transition(2, interval), Q=cv_process_noise(sigma, interval))
        status = SideStatus.PREDICTED
        if rows_x is not None:
            z = self._aligned(self._rho_theta(*rows_x), kf.x[:2, 0])
            r = self._pixel_cov(z, self._meas_var, seen=True)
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
        kf.x[2:] *= self._p.predicted_speed_keep ** interval
        if self.misses > self._p.max_predict_frames:
            self.active = False
            log.debug("track lost after %d predict-only frames", self.misses - 1)
        return status
