"""Track files: the TOML (or JSON) format, its checks, and the built-in tracks.

Apart from the track types (``track``) because this is the user-facing side: every key is checked and
errors name the file and the key, as the config loader's do, so a typo in a user's track reads as a
sentence rather than a traceback. A centre-line track's ``lane_model`` and ``[[markings]]`` are
read by ``markingfile``. The built-in tracks are in ``sim/tracks``; a user's file is
loaded by path. Lengths are metres, angles degrees; ``from``, ``to`` and ``at`` are distances along
the centre line of one lap, from the start.

::

    name = "oval"                      # what --track takes; defaults to the file name
    title = "Wide oval"
    description = "..."
    closed = true                      # a loop (checked to close) driven `laps` times; false: start to end
    laps = 5
    lane_width_m = 0.50                # between the inner edges of the two tape lines
    tape_width_m = 0.05
    seed = 1                           # floor texture, wear patterns
    world = "wood"                     # optional: the world it is drawn in (sim/worlds, or a .toml path)
    start = { x = 0.0, y = 0.0, heading_deg = 0.0 }
    segments = [ { straight = 12.0 }, { arc = 180.0, radius = 3.0 }, ... ]   # arc > 0 turns left

    [floor]                            # optional look: brightness 0..255, grain and blotch contrast
    brightness = 105
    [tape]
    brightness = 225

    [[hazards]]                        # see HAZARD_KEYS for every kind and its keys
    type = "gap"
    side = "left"
    from = 5.0
    to = 6.5
"""

from __future__ import annotations

import json
import math
import re
import tomllib
from pathlib import Path
from typing import Any

from .markingfile import KEYS as LANE_KEYS
from .markingfile import parse_lane
from .track import HAZARD_TYPES, Exposure, Faint, Hazard, Light, Look, Segment, Track
from .worldfile import WorldError
from .worldfile import load as load_world

TRACKS_DIR = Path(__file__).resolve().parent / "tracks"
CLOSE_TOLERANCE_M = 0.02
CLOSE_TOLERANCE_DEG = 0.5
SIDES = ("left", "right", "both")


class TrackError(ValueError):
    """A track file problem, phrased for the user: file, key, what was expected."""


HAZARD_KEYS: dict[str, dict[str, str]] = {
    "gap": {"side": "side", "from": "start_m", "to": "end_m"},
    "faint": {"side": "side", "from": "start_m", "to": "end_m", "contrast": "contrast", "wear": "wear"},
    "bump": {"at": "at_m", "pitch_deg": "pitch_deg", "roll_deg": "roll_deg", "yaw_kick_deg": "yaw_kick_deg",
             "height_m": "height_m"},
    "light": {"from": "start_m", "to": "end_m", "gain": "gain", "offset_m": "offset_m", "width_m": "width_m",
              "softness_m": "softness_m", "stripe_m": "stripe_m"},
    "glare": {"at": "at_m", "offset_m": "offset_m", "height_m": "height_m", "strength": "strength",
              "radius_px": "radius_px"},
    "exposure": {"from": "start_m", "to": "end_m", "gain": "gain"},
}
REQUIRED_KEYS: dict[str, tuple[str, ...]] = {
    "gap": ("side", "from", "to"), "faint": ("side", "from", "to"), "bump": ("at",),
    "light": ("from", "to", "gain"), "glare": ("at",), "exposure": ("from", "to", "gain"),
}

_TOP_KEYS = {"name", "title", "description", "closed", "laps", "lane_width_m", "tape_width_m", "seed", "start",
             "segments", "floor", "tape", "hazards", "world", *LANE_KEYS}


def _number(where: str, value: Any, *, positive: bool = False, minimum: float | None = None) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise TrackError(f"{where} = {value!r}: expected a number")
    if positive and value <= 0:
        raise TrackError(f"{where} = {value!r}: expected a number > 0")
    if minimum is not None and value < minimum:
        raise TrackError(f"{where} = {value!r}: expected a number >= {minimum:g}")
    return float(value)


def _table(where: str, value: Any) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise TrackError(f"{where}: expected a table, got {value!r}")
    return value


def _segment(where: str, raw: Any) -> Segment:
    data = _table(where, raw)
    if set(data) == {"straight"}:
        return Segment(_number(f"{where} straight", data["straight"], positive=True))
    if set(data) == {"arc", "radius"}:
        angle = _number(f"{where} arc", data["arc"])
        radius = _number(f"{where} radius", data["radius"], positive=True)
        if angle == 0:
            raise TrackError(f"{where} arc = 0: an arc must turn (use straight)")
        return Segment(abs(math.radians(angle)) * radius, angle, radius)
    raise TrackError(f"{where} = {data!r}: expected {{ straight = LENGTH }} or {{ arc = DEGREES, radius = R }}")


def _hazard(where: str, raw: Any, lap_length: float) -> Hazard:
    data = dict(_table(where, raw))
    kind = data.pop("type", None)
    if kind not in HAZARD_TYPES:
        raise TrackError(f"{where} type = {kind!r}: expected one of {', '.join(HAZARD_TYPES)}")
    keys = HAZARD_KEYS[kind]
    for key in data:
        if key not in keys:
            raise TrackError(f"{where} ({kind}): unknown key {key!r}; valid keys: type, {', '.join(keys)}")
    for key in REQUIRED_KEYS[kind]:
        if key not in data:
            raise TrackError(f"{where} ({kind}): missing key {key!r}")
    kwargs: dict[str, Any] = {}
    for key, value in data.items():
        if key == "side":
            if value not in SIDES:
                raise TrackError(f"{where} side = {value!r}: expected one of {', '.join(SIDES)}")
            kwargs["side"] = value
        else:
            kwargs[keys[key]] = _number(f"{where} {key}", value)
    hazard: Hazard = HAZARD_TYPES[kind](**kwargs)
    if hasattr(hazard, "start_m"):
        start, end = hazard.start_m, hazard.end_m  # type: ignore[union-attr]
        if not 0 <= start < end <= lap_length + 1e-9:
            raise TrackError(f"{where} ({kind}): from/to = {start:g}/{end:g}: expected 0 <= from < to <= "
                             f"{lap_length:.2f} (the lap length)")
    else:
        at = hazard.at_m  # type: ignore[union-attr]
        if not 0 <= at <= lap_length:
            raise TrackError(f"{where} ({kind}): at = {at:g}: expected 0..{lap_length:.2f} (the lap length)")
    if isinstance(hazard, Faint) and not (0 <= hazard.contrast <= 1 and 0 <= hazard.wear < 1):
        raise TrackError(f"{where} (faint): expected contrast in 0..1 and wear in 0..<1")
    if isinstance(hazard, Light | Exposure) and hazard.gain <= 0:
        raise TrackError(f"{where} ({kind}): gain must be > 0")
    return hazard


def parse_track(data: dict[str, Any], origin: str, default_name: str = "track") -> Track:
    """Validate a track's data (from TOML or JSON) into a ``Track``; errors name ``origin`` and the key."""
    for key in data:
        if key not in _TOP_KEYS:
            raise TrackError(f"{origin}: unknown key {key!r}; valid keys: {', '.join(sorted(_TOP_KEYS))}")
    raw_segments = data.get("segments")
    if not isinstance(raw_segments, list) or not raw_segments:
        raise TrackError(f"{origin}: segments: expected a non-empty array of straights and arcs")
    segments = tuple(_segment(f"{origin}: segments[{i}]", s) for i, s in enumerate(raw_segments))
    closed = data.get("closed", False)
    if not isinstance(closed, bool):
        raise TrackError(f"{origin}: closed = {closed!r}: expected true or false")
    laps = data.get("laps", 1)
    if isinstance(laps, bool) or not isinstance(laps, int) or laps < 1 or (laps > 1 and not closed):
        raise TrackError(f"{origin}: laps = {laps!r}: expected an integer >= 1 (and 1 for an open track)")
    start = _table(f"{origin}: start", data.get("start", {}))
    for key in start:
        if key not in ("x", "y", "heading_deg"):
            raise TrackError(f"{origin}: start: unknown key {key!r}; valid keys: x, y, heading_deg")
    floor = _table(f"{origin}: [floor]", data.get("floor", {}))
    tape = _table(f"{origin}: [tape]", data.get("tape", {}))
    look_kwargs: dict[str, float] = {}
    for table, prefix, keys in ((floor, "floor", ("brightness", "grain", "blotch")), (tape, "tape", ("brightness",))):
        for key, value in table.items():
            if key not in keys:
                raise TrackError(f"{origin}: [{prefix}] unknown key {key!r}; valid keys: {', '.join(keys)}")
            look_kwargs[f"{prefix}_{key}"] = _number(f"{origin}: [{prefix}] {key}", value, minimum=0)
    lap = sum(s.length_m for s in segments)
    raw_hazards = data.get("hazards", [])
    if not isinstance(raw_hazards, list):
        raise TrackError(f"{origin}: hazards: expected an array of tables ([[hazards]])")
    hazards = tuple(_hazard(f"{origin}: hazards[{i}]", h, lap) for i, h in enumerate(raw_hazards))
    name = data.get("name", default_name)
    for key in ("name", "title", "description", "world"):
        if not isinstance(data.get(key, ""), str):
            raise TrackError(f"{origin}: {key}: expected a string")
    seed = data.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise TrackError(f"{origin}: seed = {seed!r}: expected an integer")
    if "world" in data:
        try:
            load_world(data["world"])
        except WorldError as error:
            raise TrackError(f"{origin}: world = {data['world']!r}: {error}") from None
    try:
        lane = parse_lane(data, origin)
    except ValueError as error:
        raise TrackError(str(error)) from None
    track = Track(
        name=name, title=data.get("title", name), description=data.get("description", ""), closed=closed,
        laps=laps,
        lane_width_m=_number(f"{origin}: lane_width_m", data.get("lane_width_m", 0.50), positive=True),
        tape_width_m=_number(f"{origin}: tape_width_m", data.get("tape_width_m", 0.05), positive=True),
        seed=seed, start_x=_number(f"{origin}: start x", start.get("x", 0.0)),
        start_y=_number(f"{origin}: start y", start.get("y", 0.0)),
        start_heading_deg=_number(f"{origin}: start heading_deg", start.get("heading_deg", 0.0)),
        segments=segments, hazards=hazards, look=Look(**look_kwargs), source=origin, world=data.get("world"),
        **lane,
    )
    if closed:
        _check_closes(track, origin)
    return track


def _check_closes(track: Track, origin: str) -> None:
    x, y, psi = track.start_x, track.start_y, math.radians(track.start_heading_deg)
    for seg in track.segments:
        x, y, psi = seg.advance(x, y, psi, seg.length_m)
    gap = math.hypot(x - track.start_x, y - track.start_y)
    turn = math.degrees(psi - math.radians(track.start_heading_deg))
    turn_err = abs((turn + 180.0) % 360.0 - 180.0)
    if gap > CLOSE_TOLERANCE_M or turn_err > CLOSE_TOLERANCE_DEG:
        raise TrackError(f"{origin}: closed = true but the segments end {gap:.3f} m and {turn_err:.2f} degrees from "
                         f"the start (at ({x:.3f}, {y:.3f}), heading {math.degrees(psi):.1f}); fix the segments")


def read_track_file(path: Path) -> Track:
    try:
        text = path.read_bytes()
    except FileNotFoundError:
        raise TrackError(f"{path}: track file not found") from None
    try:
        data = json.loads(text) if path.suffix == ".json" else tomllib.loads(text.decode())
    except (tomllib.TOMLDecodeError, json.JSONDecodeError, UnicodeDecodeError) as error:
        raise TrackError(f"{path}: not valid {'JSON' if path.suffix == '.json' else 'TOML'}: {error}") from None
    if not isinstance(data, dict):
        raise TrackError(f"{path}: expected a table at the top")
    return parse_track(data, str(path), default_name=_stem_name(path))


def _stem_name(path: Path) -> str:
    """``03-s-bends.toml`` -> ``s-bends``: built-in files carry an order prefix."""
    return re.sub(r"^\d+[-_]", "", path.stem)


def builtin_track_files() -> list[Path]:
    return sorted([*TRACKS_DIR.glob("*.toml"), *TRACKS_DIR.glob("*.json")])


def builtin_tracks(lane_model: str | None = "pair") -> list[Track]:
    """The built-in tracks of one lane model, in order (by default the ten pair tracks, which the
    benchmark, the gain sweep and the data sets drive); None: every built-in track."""
    tracks = [read_track_file(p) for p in builtin_track_files()]
    return [t for t in tracks if lane_model is None or t.lane_model == lane_model]


def load_track(spec: str) -> Track:
    """A built-in track by name, or a user's track file by path (.toml or .json)."""
    candidate = Path(spec)
    if candidate.suffix in (".toml", ".json") or "/" in spec:
        return read_track_file(candidate)
    for path in builtin_track_files():
        if _stem_name(path) == spec:
            return read_track_file(path)
    known = ", ".join(_stem_name(p) for p in builtin_track_files())
    raise TrackError(f"unknown track {spec!r}; built-in tracks: {known} (or give a .toml/.json file)")

