"""Tracking settings, apart from the core so that loading a config does not import filterpy/scipy."""

from __future__ import annotations

from dataclasses import dataclass

SMOOTHINGS = ("none", "paa", "kalman")
REFERENCE_WIDTH = 320  # pixel-valued parameters are for a frame this wide (the paper's)


@dataclass(frozen=True)
class TrackingParams:
    """Tracking settings: the paper's values where it gives them, ours (marked) elsewhere."""

    smoothing: str = "kalman"  # the paper's choice of the two; "none" and "paa" are selectable
    paa_window: int = 8  # the paper: n = 8
    stop_after_frames: int = 8  # the paper: stops when no lane is detected for eight frames
    resume_after_frames: int = 3  # the issue: both sides measured for 3 consecutive frames
    max_predict_frames: int = 8  # the issue: predict-only for at most 8 frames
    predicted_side_frames: int = 2  # ours: frames a predicted side still places the position beside a measured one
    start_stopped: bool = True  # ours: hold still until both lanes have been seen, like a resume
    measurement_std_px: float = 3.0  # ours: detection noise of a lane's x at the ROI top and bottom rows
    process_accel_std_px: float = 1.0  # ours: lane x acceleration per frame^2, same two rows
    initial_velocity_std_px: float = 4.0  # ours: lane x speed per frame when a track starts
    gate_chi2: float = 13.8  # ours: chi-square, 2 dof, 99.9 %
    reacquire_frames: int = 2  # ours: agreeing detections needed to (re)start a lost side
    reacquire_tolerance_px: float = 16.0  # ours: how far apart consecutive detections may be to agree
    restart_after_rejected: int = 3  # ours: agreeing detections gated out in a row that restart a track
    lane_width_alpha: float = 0.2  # ours: weight of the newest width in the recent lane width (EMA)
    lane_width_tolerance: float = 0.0  # ours: share a detection may change the lane width by (0: off)
    position_measurement_std_px: float = 4.0  # ours: position filter's measurement noise
    position_accel_std_px: float = 1.0  # ours: position filter's acceleration noise per frame^2
    bow_process_std_px: float = 8.0  # ours: how much a curved lane's bow may change a frame (random walk)
    predicted_speed_keep: float = 1.0  # ours: share of a lane's image speed kept each frame it is only predicted
    noise_reference_fps: float = 6.0  # ours: the per-frame noises and speed keep above are stated at this rate

    def __post_init__(self) -> None:
        if self.smoothing not in SMOOTHINGS:
            raise ValueError(f"smoothing must be one of {', '.join(SMOOTHINGS)}, got {self.smoothing!r}")
        for name in ("paa_window", "stop_after_frames", "resume_after_frames", "reacquire_frames",
                     "restart_after_rejected"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        for name in ("max_predict_frames", "predicted_side_frames"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")
        for name in (
            "measurement_std_px",
            "process_accel_std_px",
            "initial_velocity_std_px",
            "gate_chi2",
            "reacquire_tolerance_px",
            "position_measurement_std_px",
            "position_accel_std_px",
            "bow_process_std_px",
            "noise_reference_fps",
        ):
            if getattr(self, name) <= 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        if not 0.0 <= self.predicted_speed_keep <= 1.0:
            raise ValueError(f"predicted_speed_keep must be in [0, 1], got {self.predicted_speed_keep}")
        if self.lane_width_tolerance < 0.0:
            raise ValueError(f"lane_width_tolerance must be >= 0 (0: off), got {self.lane_width_tolerance}")
        if not 0.0 < self.lane_width_alpha <= 1.0:
            raise ValueError(f"lane_width_alpha must be in (0, 1], got {self.lane_width_alpha}")
