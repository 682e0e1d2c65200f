"""How often both tapes can be seen at all: the ceiling of the closed loop's "both lanes measured".

A camera low on a small car sees one tape only in a tight turn: the inner tape leaves the field of
view, whatever the detector does. So beside the measured rate the bench gives the share of an ideal
lap (the car on the centre line, heading along it, a pose every ``STEP_M``) in which both tapes'
centres lie inside the frame on some row of the ROI, from the world's geometry (``sim.labels``).
The grand tour at the Pi Camera's mount and the default ROI: 87%; hairpins 80%.
"""

from __future__ import annotations

import numpy as np

from lanepilot.base.config import AppConfig
from lanepilot.sim.labels import Labeller, place
from lanepilot.sim.track import Track
from lanepilot.sim.world import World, WorldParams

__all__ = ["both_in_view_pct"]

STEP_M = 0.1
ROW_STEP_PX = 8
"""ROI rows looked at: every eighth, from the ROI's top to the bottom row."""


def both_in_view_pct(track: Track, world: WorldParams, config: AppConfig, step_m: float = STEP_M) -> float | None:
    """% of an ideal lap's poses with both tapes' centres in the frame on a row of the ROI (None: the
    track has no pair of tapes)."""
    if track.lane_model != "pair":
        return None
    sim = World(track, world, None)
    height = config.capture.height
    top = int(config.preprocess.roi_top_fraction * height)
    labeller = Labeller(sim, [row / height for row in range(top, height, ROW_STEP_PX)])
    both = poses = 0
    for s in np.arange(0.0, track.lap_length_m, step_m):
        place(sim, float(s), 0.0, 0.0)
        seen = {side: False for side in ("left", "right")}
        for row in labeller.rows:
            for side, tape in labeller.tapes_at(row).items():
                seen[side] = seen[side] or (tape.visible and tape.inside)
        both += all(seen.values())
        poses += 1
    return 100.0 * both / poses if poses else 0.0
