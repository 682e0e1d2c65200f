"""How wide a centre+edge road's lane looks at the bottom row: what calibration would measure for it.

A camera profile's ``lane_width_range`` (of the width, at the bottom row) is measured on a pair of side
tapes 0.55 m apart; a Duckietown lane is 0.26 m between the middles of its centre and edge lines, so
the pair search in ``centreedge`` rejected every true pair and the car steered by one line. For a
``centre+edge`` track the simulator measures the lane as a calibration drive on the track would:
both lines' x at the bottom row with the car at the start, on its path, heading along it; the range is
that width +-20 % (``lanepilot calibrate``'s margin). Pure geometry: nothing is rendered.
"""

from __future__ import annotations

from .labels import place
from .track import Track
from .world import World, WorldParams

__all__ = ["MARGIN", "centre_edge_lane_range"]

MARGIN = 0.2


def centre_edge_lane_range(track: Track, params: WorldParams) -> tuple[float, float] | None:
    """The lane width range (of the working width, at its bottom row) for a ``centre+edge`` track, or
    None for any other lane model (or lines not both in front of the camera)."""
    centre, edge = track.marking("centre"), track.marking("edge")
    if track.lane_model != "centre+edge" or centre is None or edge is None:
        return None
    world = World(track, params, None)
    place(world, 0.0, 0.0, 0.0)
    k = world.working
    x_centre, x_edge = world.lines_at_row(k.height - 1, (centre.offset_m, edge.offset_m))
    if x_centre is None or x_edge is None:
        return None
    lane = abs(x_edge - x_centre) / k.width
    return round(lane * (1 - MARGIN), 3), round(lane * (1 + MARGIN), 3)
