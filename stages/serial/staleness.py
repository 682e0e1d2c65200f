"""When tracking's output is stale: a number of input periods, the period being the slower of the
configured frame rate and the one measured on the steering messages themselves.

A fixed timeout taken from a nominal 30 Hz stops a 6 fps car between every pair of frames (its frames
are 167 ms apart, as long as the timeout), and a 1 s timeout lets a 30 fps car run blind for thirty
frames. So the timeout follows the rate the pipeline really runs at. The measured period is the median
of the last few gaps between messages, so one stall (a single long gap) does not stretch the timeout
that must end it. Floor and ceiling come from the config. Pure: times are passed in.
"""

from __future__ import annotations

import statistics
from collections import deque
from dataclasses import dataclass, field

GAPS_KEPT = 15
"""Gaps in the median; fifteen frames is half a second at 30 fps, 2.5 s at 6 fps."""
MIN_GAPS = 3
"""Below this many measured gaps, an unknown rate gives the ceiling (the safe side of a stop that is
late, at start-up only, rather than stops between every frame)."""


@dataclass
class StaleRule:
    periods: float
    min_ns: int
    max_ns: int
    configured_period_ns: int | None = None
    """1/fps when the config fixes the frame rate; None when the source paces itself."""
    _gaps: deque[int] = field(default_factory=lambda: deque(maxlen=GAPS_KEPT), repr=False)
    _last_ns: int | None = field(default=None, repr=False)
    _timeout_ns: int = field(default=0, repr=False)
    """Worked out once per message: the serial stage asks for it on every decision and wait."""

    def __post_init__(self) -> None:
        if self.min_ns > self.max_ns:
            raise ValueError(f"stale floor {self.min_ns} ns is above its ceiling {self.max_ns} ns")
        self._timeout_ns = self._compute_timeout_ns()

    @classmethod
    def fixed(cls, timeout_ns: int) -> StaleRule:
        """A timeout that never moves (tests, replays of old runs)."""
        return cls(periods=1.0, min_ns=timeout_ns, max_ns=timeout_ns)

    @classmethod
    def from_config(cls, periods: float, min_ms: float, max_ms: float, fps: float) -> StaleRule:
        return cls(periods=periods, min_ns=int(min_ms * 1e6), max_ns=int(max_ms * 1e6),
                   configured_period_ns=int(1e9 / fps) if fps > 0 else None)

    def observe(self, now_ns: int) -> None:
        """A steering message arrived."""
        if self._last_ns is not None and now_ns > self._last_ns:
            self._gaps.append(now_ns - self._last_ns)
        self._last_ns = now_ns
        self._timeout_ns = self._compute_timeout_ns()

    def period_ns(self) -> int | None:
        """The input period in force: the slower of configured and measured, None while unknown."""
        measured = int(statistics.median(self._gaps)) if len(self._gaps) >= MIN_GAPS else None
        known = [p for p in (self.configured_period_ns, measured) if p is not None]
        return max(known) if known else None

    def timeout_ns(self) -> int:
        return self._timeout_ns

    def _compute_timeout_ns(self) -> int:
        period = self.period_ns()
        if period is None:
            return self.max_ns
        return min(self.max_ns, max(self.min_ns, int(self.periods * period)))
