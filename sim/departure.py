"""When a car has left its lane: the pair tracks' wheel rule and the centre-line tracks' distance rule.

Apart from ``world`` (which calls it every 10 ms) because the rule depends on what the track is painted
for. On a pair track a departure is a wheel crossing a lane line: the outer edge of a wheel's contact
patch beyond the middle of the tape. On a centre-line track (``track.lane_model`` other than ``pair``)
the track's centre line is the path the car should drive (over the line, or the middle of the lane
between a centre and an edge line), and a departure is the car's centre more than the track's
``departure_m`` off it: a 32 cm car on a 21 cm Duckietown lane has a wheel over a line all the time.
"""

from __future__ import annotations

import math

from .centreline import Centreline
from .track import Track
from .vehicle import Vehicle, VehicleParams


def departure_limit(track: Track, params: VehicleParams) -> float:
    """How far the car's centre may be off the centre line on a straight before a departure (m)."""
    if track.lane_model != "pair":
        return track.departure_m
    return track.line_offset_m - 0.5 * params.track_width_m - 0.5 * params.wheel_width_m


def departure_excess(track: Track, line: Centreline, vehicle: Vehicle, lateral: float, index: int) -> float:
    """How far past a departure the car is (m; > 0 is one): a pair track's worse wheel past the middle
    of its tape, a centre-line track's car centre past ``departure_m`` from the path."""
    if track.lane_model != "pair":
        return abs(lateral) - track.departure_m
    excess = -math.inf
    for wx, wy in vehicle.wheel_points():
        wheel = line.locate(wx, wy, index)
        excess = max(excess, abs(wheel.lateral) + 0.5 * vehicle.p.wheel_width_m - track.line_offset_m)
    return excess
