"""Tracks as data: a centre line of straights and arcs, the lane's size, and hazards along it.

A track is a TOML (or JSON) file; the ten built-in ones are in ``sim/tracks``, and a user's file is
loaded by path. The loader checks every key and names the file and key in its errors, as the config
loader does. Lengths are metres, angles degrees; ``s`` is the distance along the centre line of one
lap, from the start.

::

    name = "oval"                      # what --track takes; defaults to the file name
    title = "Wide oval"
    description = "..."
    closed = true                      # a loop (checked to close) driven `laps` times; false: start to end
    laps = 5
    lane_width_m = 0.50                # between the inner edges of the two tape lines
    tape_width_m = 0.05
    seed = 1                           # floor texture, wear patterns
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

Geometry is pure: ``Centreline`` samples the line every centimetre and locates points on it; the
renderer and the world read it, nothing here draws or moves.
"""

from __future__ import annotations

import json
import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

TRACKS_DIR = Path(__file__).resolve().parent / "tracks"
STEP_M = 0.01
"""Centre-line sample spacing."""
RUN_IN_M = 2.0
RUN_OUT_M = 4.0
"""An open track's tape goes on this far before its start and past its end, so the camera sees lane
lines at both; the extra is never counted as distance."""
CLOSE_TOLERANCE_M = 0.02
CLOSE_TOLERANCE_DEG = 0.5
SIDES = ("left", "right", "both")


class TrackError(ValueError):
    """A track file problem, phrased for the user: file, key, what was expected."""


@dataclass(frozen=True)
class Segment:
    """A straight (``angle_deg`` 0) or an arc of ``radius_m`` turning ``angle_deg`` (> 0 left)."""

    length_m: float
    angle_deg: float = 0.0
    radius_m: float = 0.0

    @property
    def curvature(self) -> float:
        if not self.angle_deg:
            return 0.0
        return math.copysign(1.0 / self.radius_m, self.angle_deg)


@dataclass(frozen=True)
class Gap:
    """No tape on one side or both between ``start_m`` and ``end_m`` (markers that vanish)."""

    side: str
    start_m: float
    end_m: float


@dataclass(frozen=True)
class Faint:
    """Barely visible tape: ``contrast`` of the normal tape/floor contrast, ``wear`` of it worn off in patches."""

    side: str
    start_m: float
    end_m: float
    contrast: float = 0.3
    wear: float = 0.0


@dataclass(frozen=True)
class Bump:
    """A bump across the floor at ``at_m``: a damped pitch (and roll) jolt of the camera, motion blur,
    and a kick of the car's heading (a bump under one wheel)."""

    at_m: float
    pitch_deg: float = 3.0
    roll_deg: float = 0.0
    yaw_kick_deg: float = 0.0
    height_m: float = 0.01


@dataclass(frozen=True)
class Light:
    """Uneven light on the floor: a patch ``gain`` times as bright (a pool of light > 1, a shadow < 1),
    ``width_m`` wide around ``offset_m`` from the centre line, edges soft over ``softness_m``; with
    ``stripe_m`` > 0 it is bands of that period along the track (window blinds)."""

    start_m: float
    end_m: float
    gain: float
    offset_m: float = 0.0
    width_m: float = 2.0
    softness_m: float = 0.25
    stripe_m: float = 0.0


@dataclass(frozen=True)
class Glare:
    """A ceiling light mirrored in a glossy floor: a bright blob where its reflection is seen."""

    at_m: float
    offset_m: float = 0.0
    height_m: float = 2.5
    strength: float = 160.0
    radius_px: float = 28.0


@dataclass(frozen=True)
class Exposure:
    """The scene's brightness times ``gain`` between ``start_m`` and ``end_m``; the camera's auto
    exposure catches up over about half a second, so entering and leaving over- or under-expose."""

    start_m: float
    end_m: float
    gain: float


Hazard = Gap | Faint | Bump | Light | Glare | Exposure

HAZARD_TYPES: dict[str, type] = {"gap": Gap, "faint": Faint, "bump": Bump, "light": Light, "glare": Glare,
                                 "exposure": Exposure}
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


@dataclass(frozen=True)
class Look:
    """How the floor and tape look: brightness (0..255) and texture contrast (grey levels)."""

    floor_brightness: float = 105.0
    floor_grain: float = 5.0
    floor_blotch: float = 9.0
    tape_brightness: float = 225.0


@dataclass(frozen=True)
class Track:
    name: str
    title: str
    description: str
    closed: bool
    laps: int
    lane_width_m: float
    tape_width_m: float
    seed: int
    start_x: float
    start_y: float
    start_heading_deg: float
    segments: tuple[Segment, ...]
    hazards: tuple[Hazard, ...] = ()
    look: Look = field(default_factory=Look)
    source: str = ""

    @property
    def lap_length_m(self) -> float:
        return sum(s.length_m for s in self.segments)

    @property
    def length_m(self) -> float:
        """The distance a run drives: every lap of a loop, or start to end."""
        return self.lap_length_m * self.laps

    @property
    def line_offset_m(self) -> float:
        """Distance from the centre line to the middle of either tape line."""
        return 0.5 * self.lane_width_m + 0.5 * self.tape_width_m

    def conditions(self) -> list[str]:
        """What the track exercises, for listings and the summary."""
        found: list[str] = []
        radii = sorted({round(s.radius_m, 2) for s in self.segments if s.angle_deg})
        if radii:
            found.append("radii " + "/".join(f"{r:g}" for r in radii) + " m")
        signs = [math.copysign(1, s.angle_deg) for s in self.segments if s.angle_deg]
        if any(a != b for a, b in zip(signs, signs[1:], strict=False)):
            found.append("S-bends")
        for kind, label in (("bump", "bumps"), ("faint", "faint/worn tape"), ("light", "uneven light"),
                            ("glare", "glare"), ("exposure", "exposure changes")):
            if any(isinstance(h, HAZARD_TYPES[kind]) for h in self.hazards):
                found.append(label)
        gap_sides = {h.side for h in self.hazards if isinstance(h, Gap)}
        if gap_sides - {"both"}:
            found.append("gaps one side")
        if "both" in gap_sides:
            found.append("gaps both sides")
        return found


# ---- loading -----------------------------------------------------------------------------------------

_TOP_KEYS = {"name", "title", "description", "closed", "laps", "lane_width_m", "tape_width_m", "seed", "start",
             "segments", "floor", "tape", "hazards"}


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
    for key in ("name", "title", "description"):
        if not isinstance(data.get(key, ""), str):
            raise TrackError(f"{origin}: {key}: expected a string")
    seed = data.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise TrackError(f"{origin}: seed = {seed!r}: expected an integer")
    track = Track(
        name=name, title=data.get("title", name), description=data.get("description", ""), closed=closed,
        laps=laps,
        lane_width_m=_number(f"{origin}: lane_width_m", data.get("lane_width_m", 0.50), positive=True),
        tape_width_m=_number(f"{origin}: tape_width_m", data.get("tape_width_m", 0.05), positive=True),
        seed=seed, start_x=_number(f"{origin}: start x", start.get("x", 0.0)),
        start_y=_number(f"{origin}: start y", start.get("y", 0.0)),
        start_heading_deg=_number(f"{origin}: start heading_deg", start.get("heading_deg", 0.0)),
        segments=segments, hazards=hazards, look=Look(**look_kwargs), source=origin,
    )
    if closed:
        _check_closes(track, origin)
    return track


def _check_closes(track: Track, origin: str) -> None:
    x, y, psi = track.start_x, track.start_y, math.radians(track.start_heading_deg)
    for seg in track.segments:
        x, y, psi = _advance(x, y, psi, seg, seg.length_m)
    gap = math.hypot(x - track.start_x, y - track.start_y)
    turn = math.degrees(psi - math.radians(track.start_heading_deg))
    turn_err = abs((turn + 180.0) % 360.0 - 180.0)
    if gap > CLOSE_TOLERANCE_M or turn_err > CLOSE_TOLERANCE_DEG:
        raise TrackError(f"{origin}: closed = true but the segments end {gap:.3f} m and {turn_err:.2f} degrees from "
                         f"the start (at ({x:.3f}, {y:.3f}), heading {math.degrees(psi):.1f}); fix the segments")


def _advance(x: float, y: float, psi: float, seg: Segment, d: float) -> tuple[float, float, float]:
    """Pose after ``d`` metres along ``seg`` from (x, y, psi)."""
    k = seg.curvature
    if k == 0:
        return x + d * math.cos(psi), y + d * math.sin(psi), psi
    dpsi = k * d
    return (x + (math.sin(psi + dpsi) - math.sin(psi)) / k, y - (math.cos(psi + dpsi) - math.cos(psi)) / k,
            psi + dpsi)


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


def builtin_tracks() -> list[Track]:
    """The ten built-in tracks, in order."""
    return [read_track_file(p) for p in builtin_track_files()]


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


# ---- geometry ----------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Location:
    """Where a point is relative to the centre line: ``s`` along one lap, ``lateral`` (m, left +)."""

    s: float
    lateral: float
    index: int
    heading: float


class Centreline:
    """The centre line sampled every ``STEP_M``: positions, headings, curvature, and arc length ``s``.

    A loop's samples cover one lap (``s`` in [0, L)) and wrap. An open track's run from ``-RUN_IN_M`` to
    ``L + RUN_OUT_M``: straights beyond the ends that carry tape but no distance.
    """

    def __init__(self, track: Track) -> None:
        self.track = track
        self.closed = track.closed
        self.lap_length = track.lap_length_m
        s_list, x_list, y_list, psi_list, k_list = [], [], [], [], []
        psi0 = math.radians(track.start_heading_deg)
        x, y, psi = track.start_x, track.start_y, psi0
        pieces: list[Segment] = list(track.segments)
        s0 = 0.0
        if not self.closed:
            x -= RUN_IN_M * math.cos(psi)
            y -= RUN_IN_M * math.sin(psi)
            pieces = [Segment(RUN_IN_M), *pieces, Segment(RUN_OUT_M)]
            s0 = -RUN_IN_M
        s_here = s0
        for i, seg in enumerate(pieces):
            n = max(1, round(seg.length_m / STEP_M))
            last = i == len(pieces) - 1
            ds = np.arange(n + (1 if last and not self.closed else 0)) * (seg.length_m / n)
            k = seg.curvature
            if k == 0:
                xs = x + ds * math.cos(psi)
                ys = y + ds * math.sin(psi)
                psis = np.full_like(ds, psi)
            else:
                psis = psi + k * ds
                xs = x + (np.sin(psis) - math.sin(psi)) / k
                ys = y - (np.cos(psis) - math.cos(psi)) / k
            s_list.append(s_here + ds)
            x_list.append(xs)
            y_list.append(ys)
            psi_list.append(psis)
            k_list.append(np.full_like(ds, k))
            x, y, psi = _advance(x, y, psi, seg, seg.length_m)
            s_here += seg.length_m
        self.s = np.concatenate(s_list)
        self.x = np.concatenate(x_list)
        self.y = np.concatenate(y_list)
        self.psi = np.concatenate(psi_list)
        self.kappa = np.concatenate(k_list)
        self.n = len(self.s)
        self.tx, self.ty = np.cos(self.psi), np.sin(self.psi)

    def xy(self) -> np.ndarray:
        return np.column_stack([self.x, self.y])

    def offset_xy(self, lateral: float | np.ndarray, index: slice | np.ndarray | None = None) -> np.ndarray:
        """Points ``lateral`` metres left of the centre line at the given samples (all by default)."""
        idx = slice(None) if index is None else index
        return np.column_stack([self.x[idx] - self.ty[idx] * lateral, self.y[idx] + self.tx[idx] * lateral])

    def wrap_s(self, s: np.ndarray | float) -> np.ndarray | float:
        return np.mod(s, self.lap_length) if self.closed else s

    def index_of(self, s: float) -> int:
        """The sample nearest ``s`` (wrapped on a loop, clamped on an open track)."""
        if self.closed:
            return int(round(float(self.wrap_s(s)) / self.lap_length * self.n)) % self.n
        return int(np.clip(np.searchsorted(self.s, s), 0, self.n - 1))

    def window(self, centre: int, half: int) -> np.ndarray:
        """Sample indices ``centre - half .. centre + half`` (wrapped on a loop, clipped when open)."""
        idx = np.arange(centre - half, centre + half + 1)
        return np.mod(idx, self.n) if self.closed else idx[(idx >= 0) & (idx < self.n)]

    def locate(self, x: float, y: float, hint: int | None = None, half_window: int = 80) -> Location:
        """The nearest centre-line point to (x, y): near ``hint`` if given, else over the whole line."""
        idx = self.window(hint, half_window) if hint is not None else np.arange(self.n)
        d2 = (self.x[idx] - x) ** 2 + (self.y[idx] - y) ** 2
        best = int(np.argmin(d2))
        if hint is not None and best in (0, len(idx) - 1) and len(idx) < self.n:
            return self.locate(x, y, None)
        i = int(idx[best])
        dx, dy = x - self.x[i], y - self.y[i]
        along = dx * self.tx[i] + dy * self.ty[i]
        lateral = -dx * self.ty[i] + dy * self.tx[i]
        return Location(float(self.s[i] + along), float(lateral), i, float(self.psi[i]))

    def ahead(self, index: int, distance_m: float, behind_m: float = 0.0) -> np.ndarray:
        """Sample indices from ``behind_m`` behind ``index`` to ``distance_m`` ahead of it."""
        start = index - int(behind_m / STEP_M)
        stop = index + int(distance_m / STEP_M)
        idx = np.arange(start, stop + 1)
        return np.mod(idx, self.n) if self.closed else idx[(idx >= 0) & (idx < self.n)]

    def bounds(self, margin: float) -> tuple[float, float, float, float]:
        """(x_min, y_min, x_max, y_max) of the tape with ``margin`` metres around it."""
        reach = self.track.line_offset_m + self.track.tape_width_m + margin
        return (float(self.x.min()) - reach, float(self.y.min()) - reach, float(self.x.max()) + reach,
                float(self.y.max()) + reach)

