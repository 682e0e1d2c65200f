"""A track file's lane model and markings: the ``lane_model``, ``departure_m`` and ``[[markings]]`` keys.

Apart from ``trackfile`` (the rest of a track's keys) so that each stays one job: this is what a
centre-line track adds. A pair track (the default, and the ten tracks of before) carries none of these
keys and is drawn and judged exactly as before. Errors name the file and the key.

::

    lane_model = "centre"              # "pair" (default), "centre", "centre+edge": what the detector needs
    departure_m = 0.15                 # a departure: the car's centre this far off the path it should drive

    [[markings]]
    role = "centre"                    # centre | edge | line (paint that is not labelled: a far lane's edge)
    offset_m = 0.0                     # left of the path the car drives (+ left)
    width_m = 0.05
    colour = "yellow"                  # yellow | white | green | [B, G, R] | omitted: the world's tape colour
    dash_m = 0.30                      # 0 or omitted: solid
    gap_m = 0.30
    phase_m = 0.0                      # where the first dash starts along the lap
    wear = 0.3                         # share rubbed off in patches (0..<1)
"""

from __future__ import annotations

import math
from typing import Any

from .track import LANE_MODELS, MARKING_ROLES, Marking

NAMED_COLOURS: dict[str, tuple[float, float, float]] = {
    "yellow": (30.0, 185.0, 225.0),
    "white": (222.0, 228.0, 230.0),
    "green": (60.0, 150.0, 45.0),
}
"""Paint and tape colours by name, BGR: a road-marking yellow (HSV about 47 degrees, 87 %, 88 %), a white
like the worlds' white tape, and a mid green (electrical tape, a race track's line)."""
DEFAULT_DEPARTURE_M = 0.15
"""Half of a typical 30 cm lane: a centre-line car this far off its line has left it."""
KEYS = ("lane_model", "departure_m", "markings")
_MARKING_KEYS = ("role", "offset_m", "width_m", "colour", "dash_m", "gap_m", "phase_m", "wear")


def _number(where: str, value: Any, low: float = -math.inf, high: float = math.inf) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ValueError(f"{where} = {value!r}: expected a number")
    if not low <= value <= high:
        raise ValueError(f"{where} = {value!r}: expected a number in {low:g}..{high:g}")
    return float(value)


def _colour(where: str, value: Any) -> tuple[float, float, float]:
    if isinstance(value, str):
        if value not in NAMED_COLOURS:
            raise ValueError(f"{where} = {value!r}: expected one of {', '.join(NAMED_COLOURS)} or [B, G, R]")
        return NAMED_COLOURS[value]
    if not isinstance(value, list) or len(value) != 3:
        raise ValueError(f"{where} = {value!r}: expected a colour name or [B, G, R]")
    b, g, r = (_number(where, v, 0, 255) for v in value)
    return b, g, r


def parse_marking(where: str, raw: Any) -> Marking:
    """One ``[[markings]]`` table into a ``Marking``."""
    if not isinstance(raw, dict):
        raise ValueError(f"{where}: expected a table, got {raw!r}")
    for key in raw:
        if key not in _MARKING_KEYS:
            raise ValueError(f"{where}: unknown key {key!r}; valid keys: {', '.join(_MARKING_KEYS)}")
    role = raw.get("role")
    if role not in MARKING_ROLES:
        raise ValueError(f"{where} role = {role!r}: expected one of {', '.join(MARKING_ROLES)}")
    dash = _number(f"{where} dash_m", raw.get("dash_m", 0.0), 0.0)
    gap = _number(f"{where} gap_m", raw.get("gap_m", 0.0), 0.0)
    if (dash > 0) != (gap > 0):
        raise ValueError(f"{where}: dash_m and gap_m go together (both > 0 for a dashed line, neither for solid)")
    return Marking(role=role, offset_m=_number(f"{where} offset_m", raw.get("offset_m", 0.0)),
                   width_m=_number(f"{where} width_m", raw.get("width_m", 0.05), 0.005, 0.5),
                   colour=_colour(f"{where} colour", raw["colour"]) if "colour" in raw else None,
                   dash_m=dash, gap_m=gap, phase_m=_number(f"{where} phase_m", raw.get("phase_m", 0.0)),
                   wear=_number(f"{where} wear", raw.get("wear", 0.0), 0.0, 0.95))


def parse_lane(data: dict[str, Any], origin: str) -> dict[str, Any]:
    """The lane model, markings and departure distance of a track's data, as ``Track`` fields.

    A ``centre`` track needs a centre marking, a ``centre+edge`` one a centre and an edge marking;
    a pair track may have neither markings nor ``departure_m`` (its departures are the wheels').
    """
    model = data.get("lane_model", "pair")
    if model not in LANE_MODELS:
        raise ValueError(f"{origin}: lane_model = {model!r}: expected one of {', '.join(LANE_MODELS)}")
    raw = data.get("markings", [])
    if not isinstance(raw, list):
        raise ValueError(f"{origin}: markings: expected an array of tables ([[markings]])")
    markings = tuple(parse_marking(f"{origin}: markings[{i}]", m) for i, m in enumerate(raw))
    if model == "pair":
        if markings or "departure_m" in data:
            raise ValueError(f"{origin}: markings and departure_m belong to a centre-line track (lane_model = "
                             f"\"centre\" or \"centre+edge\"); a pair track's lines are lane_width_m and tape_width_m")
        return {}
    roles = {m.role for m in markings}
    needed = ("centre",) if model == "centre" else ("centre", "edge")
    for role in needed:
        if role not in roles:
            raise ValueError(f"{origin}: lane_model = {model!r} needs a [[markings]] table with role = {role!r}")
    if "departure_m" in data:
        departure = _number(f"{origin}: departure_m", data["departure_m"], 0.01, 2.0)
    elif model == "centre":
        departure = DEFAULT_DEPARTURE_M
    else:
        departure = min(abs(m.offset_m) for m in markings if m.role in needed)
    return {"lane_model": model, "markings": markings, "departure_m": departure}
