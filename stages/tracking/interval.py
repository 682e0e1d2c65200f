"""The time between the frames tracking sees, in frames of the rate its noises are stated at.

The tracker's noises are tuned per frame at ``noise_reference_fps`` and scaled to the real frame
interval (``lanetrack``), so the tracking stage has to know that interval:

- when the config fixes the camera's rate (``capture.fps``, as the simulator and a paced video do), it
  is the frame ids' step at that rate. Frames tracking never saw (dropped on the way) widen it, and it
  is exact in the simulator's lockstep, where the capture stamps are wall time, not the scene's.
- when the source sets its own pace (``capture.fps = 0``: a camera at its native rate), it is the
  capture stamps' step.

Either way it is bounded, so a stamp that jumps (a clock step, a paused source) cannot stretch one
prediction over seconds.
"""

from __future__ import annotations

from lanepilot.base.codec import Header

__all__ = ["FrameInterval", "MAX_INTERVAL_S", "MIN_INTERVAL_S"]

MIN_INTERVAL_S = 1.0 / 240.0
"""Shorter steps are read as this: no camera here runs faster, and a zero step would freeze the filter."""
MAX_INTERVAL_S = 1.0
"""Longer steps are read as this: the stop rule, counted in frames, governs a source that stalls."""


class FrameInterval:
    """Each frame's interval since the last one, in reference frames (``reference_fps``)."""

    def __init__(self, reference_fps: float, frame_rate: float = 0.0) -> None:
        """``frame_rate``: the rate the config fixes, or 0 when the source paces itself."""
        if reference_fps <= 0.0 or frame_rate < 0.0:
            raise ValueError(f"bad rates: reference {reference_fps}, frame {frame_rate}")
        self.reference_fps = reference_fps
        self.frame_rate = frame_rate
        self._last: Header | None = None

    def _frames(self, header: Header, last: Header) -> float | None:
        """The step in reference frames, computed so that the reference rate gives exactly 1."""
        if self.frame_rate > 0.0:
            frames = header.frame_id - last.frame_id
            return frames * self.reference_fps / self.frame_rate if frames > 0 else None
        step_ns = header.capture_ns - last.capture_ns
        return step_ns * 1e-9 * self.reference_fps if step_ns > 0 else None

    def __call__(self, header: Header) -> float:
        """This frame's interval. The first frame, and one whose id or stamp did not advance, gets the
        nominal interval (the configured rate's, else the reference's)."""
        last, self._last = self._last, header
        frames = None if last is None else self._frames(header, last)
        if frames is None:
            frames = self.reference_fps / self.frame_rate if self.frame_rate > 0.0 else 1.0
        return min(max(frames, MIN_INTERVAL_S * self.reference_fps), MAX_INTERVAL_S * self.reference_fps)
