"""What a simulator run is asked to do: clock, frame rate, latency, faults, outputs. Plain data."""

from __future__ import annotations

from dataclasses import dataclass, field

from .world import WorldParams

CLOCKS = ("lockstep", "realtime")
BASE_PWM = 100
"""The firmware's base PWM (LP_BASE_PWM, the paper's 100): sets the run's nominal speed and time limit."""
LOCKSTEP_KEEPALIVE_MS = 20
"""The serial stage's wall-clock keepalive during lockstep (see loop.py: the car's own interval is kept
in simulated time by the world; this only makes waiting for a keepalive short)."""


@dataclass(frozen=True)
class SimOptions:
    fps: float = 30.0
    clock: str = "lockstep"
    latency_frames: int = 0
    """Lockstep: the bytes for frame k reach the firmware at frame k + this many's time."""
    no_steer: bool = False
    """Feed the firmware a constant straight-ahead value every frame instead of the pipeline's."""
    laps: int | None = None
    """Override a loop's number of laps (quick runs, tuning)."""
    world: WorldParams = field(default_factory=WorldParams)
    pid: tuple[float, float, float] | None = None
    """Start the firmware with these gains (Kp, Ki, Kd) instead of its built-in defaults."""
    decision_timeout_s: float = 2.0
    """Lockstep: how long (wall clock) to wait for a frame's decision before counting it lost."""
    keepalive_wait_s: float = 0.5
    video: bool = True
    stall_serial_at_s: float | None = None
    """Fault: freeze the serial stage (SIGSTOP) at this simulated time, so the UART goes quiet."""
    time_limit_factor: float = 3.0
    """Give up after this many times the track's length at the nominal speed."""
    stopped_limit_s: float = 6.0
    """Give up when the car has stood still this long (simulated) after it started."""
    startup_timeout_s: float = 60.0

    def __post_init__(self) -> None:
        if self.clock not in CLOCKS:
            raise ValueError(f"clock must be one of {', '.join(CLOCKS)}, got {self.clock!r}")
        if not 0.5 <= self.fps <= 120:
            raise ValueError(f"fps must be in 0.5..120, got {self.fps}")
        if self.latency_frames < 0:
            raise ValueError(f"latency_frames must be >= 0, got {self.latency_frames}")
        if self.latency_frames and self.clock != "lockstep":
            raise ValueError("latency_frames applies to the lockstep clock (in real time the latency is real)")
        if self.laps is not None and self.laps < 1:
            raise ValueError(f"laps must be >= 1, got {self.laps}")
