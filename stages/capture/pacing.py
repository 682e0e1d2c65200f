"""The capture stage's clock: a fixed-rate schedule that never drifts and never bursts."""

from __future__ import annotations

import math


class Pacer:
    """A fixed-rate schedule that never drifts: tick k is due at t0 + k / rate_hz, t0 being the first call.

    Call `wait_s(now)` before emitting each frame and sleep for what it returns. Policy when late:
    - late by less than a period: emit at once, and the next tick stays on the grid (it comes sooner), so
      small delays are made up and the long-run rate is exact;
    - late by a whole period or more (a stall): the missed ticks are skipped and counted in `skipped`, one
      frame goes out at once, and the schedule resumes on the original grid. A stall therefore never
      causes a burst: at most one extra frame in any period.
    `rate_hz=None` means as fast as possible (`wait_s` is always 0).
    """

    def __init__(self, rate_hz: float | None) -> None:
        if rate_hz is not None and not (math.isfinite(rate_hz) and rate_hz > 0):
            raise ValueError(f"pacing rate must be a positive number of Hz, got {rate_hz}")
        self.rate_hz = rate_hz
        self.period_s = 1.0 / rate_hz if rate_hz else 0.0
        self.skipped = 0
        self._t0: float | None = None
        self._tick = 0

    def reset(self) -> None:
        """Start a fresh schedule at the next call (e.g. after a source restart)."""
        self._t0 = None
        self._tick = 0

    def wait_s(self, now_s: float) -> float:
        """Seconds to sleep before the next tick, given the current time; 0 when it is already due."""
        if self.period_s == 0.0:
            return 0.0
        if self._t0 is None:
            self._t0 = now_s
            self._tick = 1
            return 0.0
        due = self._t0 + self._tick * self.period_s
        if now_s <= due:
            self._tick += 1
            return due - now_s
        missed = math.floor((now_s - due) / self.period_s)
        if missed > 0:
            self.skipped += missed
            self._tick += missed
        self._tick += 1
        return 0.0
