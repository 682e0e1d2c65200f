"""Why the motors were off in a closed-loop run: each stretch after the start gets one cause.

Stale stops in real time are read from the run's frame records, since the world counts only the
lockstep ones it drops: a stretch of frames with the motors off after the car started, with no stop
from tracking in or just before it (``PIPELINE_STOP_WINDOW``) and no firmware watchdog trip, is the
serial stage's stale-input stop (the only other way a stop value reaches an armed car in the sim),
unless the world itself was late with a frame just before it (a loaded machine).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

__all__ = ["PIPELINE_STOP_WINDOW", "SIM_STALL_PERIODS", "Stops", "classify_stops", "sim_stalls"]

PIPELINE_STOP_WINDOW = 5
"""Frames before a motors-off stretch in which a stop from tracking explains it (the pipeline's latency)."""
SIM_STALL_PERIODS = 3.0
"""Frames further apart than this many periods: the world was late (the serial stage's stale rule)."""


@dataclass(frozen=True)
class Stops:
    """The motors-off stretches of a run after the car started, by cause."""

    tracking: int = 0
    """Tracking's own stop (lanes lost): a stop value decided for a frame in or just before it."""
    watchdog: int = 0
    """The firmware's watchdog: a trip during the stretch."""
    after_sim_stall: int = 0
    """Unexplained, right after the world itself was late with a frame (a loaded machine)."""
    stale: int = 0
    """Unexplained otherwise: the serial stage's stale-input stop while the camera delivered."""

    def as_dict(self) -> dict[str, int]:
        return dataclasses.asdict(self)


def classify_stops(records: Sequence[dict[str, Any]], period_s: float,
                   window: int = PIPELINE_STOP_WINDOW) -> Stops:
    """Count the motors-off stretches after the start by cause (``Stops``).

    The world is late when two frames are more than ``SIM_STALL_PERIODS`` frame periods apart (the
    serial stage's own staleness rule), within ``window`` frames before the stretch: its input then
    went stale because the simulated camera stopped, not because the pipeline did."""
    started = next((i for i, r in enumerate(records) if r.get("motors_on")), None)
    counts = {"tracking": 0, "watchdog": 0, "after_sim_stall": 0, "stale": 0}
    i = len(records) if started is None else started
    while i < len(records):
        if records[i].get("motors_on"):
            i += 1
            continue
        end = i
        while end < len(records) and not records[end].get("motors_on"):
            end += 1
        first = max(1, i - window)
        if any(r.get("stop") or r.get("value") == 0 for r in records[first - 1:end]):
            counts["tracking"] += 1
        elif records[end - 1].get("watchdog_trips", 0) > records[i - 1].get("watchdog_trips", 0):
            counts["watchdog"] += 1
        elif any(records[j]["t_s"] - records[j - 1]["t_s"] > SIM_STALL_PERIODS * period_s for j in range(first, i + 1)):
            counts["after_sim_stall"] += 1
        else:
            counts["stale"] += 1
        i = end
    return Stops(**counts)


def sim_stalls(records: Sequence[dict[str, Any]], period_s: float) -> int:
    """Frames the world rendered more than ``SIM_STALL_PERIODS`` periods after the one before."""
    return sum(1 for a, b in zip(records, records[1:], strict=False)
               if b["t_s"] - a["t_s"] > SIM_STALL_PERIODS * period_s)
