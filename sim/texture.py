"""The top-down floor texture of a track: floor, tape lines, wear and light, rendered once, by tiles.

The texture is one grey image over the track's bounding box (plus a margin the camera can see), at
``RES_M`` metres a pixel. Its array is allocated zeroed, which costs no memory until written, and is
filled a tile at a time the first time the camera (or the video inset) looks at it, so a long track
only ever renders the floor near its line. Every tile is a pure function of the track: floor noise
and wear come from world-anchored value noise (``noise.py``) and the tape and light patches are drawn
from polygons in world coordinates, so tiles join without seams and a run renders the same floor
every time.

Pixel (u, v) has its centre at world (x0 + u * RES_M, y1 - v * RES_M): u runs east, v south, so the
image reads like a map with north up.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from .centreline import Centreline
from .noise import value_noise, white_noise
from .track import Faint, Gap, Light, Track

RES_M = 0.004
TILE = 512
MARGIN_M = 5.0
"""Floor rendered around the tape: more than the camera's far limit (render.FAR_M) from the line."""
PIECE_SAMPLES = 150
"""Tape and light polygons are cut into pieces of this many centre-line samples (1.5 m): simple
polygons, and a tile only draws the pieces that touch it."""
_SHIFT = 3
_LIGHT_SCALE = 8
"""Light patches are drawn and blurred at 1/8 of the texture's resolution, then scaled up."""


@dataclass(frozen=True)
class Piece:
    """One polygon in world coordinates with what to draw: tape ``alpha`` (0..1) and ``wear``, or a
    light patch's ``gain`` and ``softness``."""

    points: np.ndarray
    bbox: tuple[float, float, float, float]
    alpha: float = 1.0
    wear: float = 0.0
    gain: float = 1.0
    softness_m: float = 0.0
    group: int = 0
    """Light pieces of one hazard share a group: drawn together, so their overlaps do not add up."""


def _band_polygon(line: Centreline, idx: np.ndarray, inner: float, outer: float) -> np.ndarray:
    a = line.offset_xy(inner, idx)
    b = line.offset_xy(outer, idx)
    return np.concatenate([a, b[::-1]])


def _bbox(points: np.ndarray) -> tuple[float, float, float, float]:
    return (float(points[:, 0].min()), float(points[:, 1].min()), float(points[:, 0].max()),
            float(points[:, 1].max()))


def _runs(values: np.ndarray) -> list[tuple[int, int]]:
    """[start, stop) index ranges over which the rows of ``values`` stay equal."""
    change = np.any(values[1:] != values[:-1], axis=1)
    edges = np.concatenate([[0], np.nonzero(change)[0] + 1, [len(values)]])
    return [(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:], strict=True)]


def _chunks(start: int, stop: int, n: int, closed: bool) -> list[np.ndarray]:
    """Index arrays of at most PIECE_SAMPLES + 1 samples covering [start, stop), overlapping by one.

    The overlap puts each join inside a polygon, so anti-aliased edges never leave a seam. On a loop
    a run ending at the last sample continues through sample 0.
    """
    out = []
    for a in range(start, stop, PIECE_SAMPLES):
        b = min(a + PIECE_SAMPLES, stop) + 1
        idx = np.arange(a, b)
        idx = np.mod(idx, n) if closed else idx[idx < n]
        if len(idx) >= 2:
            out.append(idx)
    return out


def tape_state(track: Track, line: Centreline, side: str) -> np.ndarray:
    """Per centre-line sample of one side: (present, alpha, wear), from the gap and faint hazards."""
    s = np.asarray(line.s)
    present = np.ones(line.n, dtype=np.float64)
    alpha = np.ones(line.n, dtype=np.float64)
    wear = np.zeros(line.n, dtype=np.float64)
    for hazard in track.hazards:
        if not isinstance(hazard, Gap | Faint) or hazard.side not in (side, "both"):
            continue
        inside = (s >= hazard.start_m) & (s <= hazard.end_m)
        if isinstance(hazard, Gap):
            present[inside] = 0.0
        else:
            alpha[inside] = hazard.contrast
            wear[inside] = hazard.wear
    return np.column_stack([present, alpha, wear])


def tape_pieces(track: Track, line: Centreline) -> list[Piece]:
    """Both tape lines as polygons, split where gaps and faint stretches begin and end."""
    pieces = []
    half = 0.5 * track.lane_width_m
    for side, sign in (("left", 1.0), ("right", -1.0)):
        state = tape_state(track, line, side)
        for start, stop in _runs(state):
            present, alpha, wear = state[start]
            if not present or alpha <= 0:
                continue
            for idx in _chunks(start, stop, line.n, line.closed):
                poly = _band_polygon(line, idx, sign * half, sign * (half + track.tape_width_m))
                pieces.append(Piece(poly, _bbox(poly), alpha=float(alpha), wear=float(wear)))
    return pieces


def light_pieces(track: Track, line: Centreline) -> list[Piece]:
    """The light hazards as polygons on the floor (stripes cut into bands along the track)."""
    pieces = []
    s = np.asarray(line.s)
    for group, hazard in enumerate(track.hazards):
        if not isinstance(hazard, Light):
            continue
        inside = (s >= hazard.start_m) & (s <= hazard.end_m)
        if hazard.stripe_m > 0:
            phase = np.mod(s - hazard.start_m, hazard.stripe_m) < 0.5 * hazard.stripe_m
            inside &= phase
        mask = inside.astype(np.int8)[:, None]
        for start, stop in _runs(mask):
            if not mask[start, 0]:
                continue
            for idx in _chunks(start, stop, line.n, line.closed):
                poly = _band_polygon(line, idx, hazard.offset_m - 0.5 * hazard.width_m,
                                     hazard.offset_m + 0.5 * hazard.width_m)
                pieces.append(Piece(poly, _bbox(poly), gain=hazard.gain, softness_m=hazard.softness_m, group=group))
    return pieces


class FloorTexture:
    """The track's floor as a lazily tiled grey image; ``region`` hands the renderer a crop of it."""

    def __init__(self, track: Track, line: Centreline) -> None:
        self.track = track
        x0, y0, x1, y1 = line.bounds(MARGIN_M)
        cols = math.ceil((x1 - x0) / RES_M / TILE) * TILE
        rows = math.ceil((y1 - y0) / RES_M / TILE) * TILE
        self.x0, self.y1 = x0, y0 + rows * RES_M
        self.image = np.zeros((rows, cols), dtype=np.uint8)
        self._done = np.zeros((rows // TILE, cols // TILE), dtype=bool)
        self._tape = tape_pieces(track, line)
        self._light = light_pieces(track, line)
        self.tiles_rendered = 0

    @property
    def shape(self) -> tuple[int, int]:
        return self.image.shape  # type: ignore[return-value]

    def to_pixels(self, xy: np.ndarray) -> np.ndarray:
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        return np.column_stack([(xy[:, 0] - self.x0) / RES_M, (self.y1 - xy[:, 1]) / RES_M])

    def pixel_to_world(self, u0: int = 0, v0: int = 0) -> np.ndarray:
        """3x3 affine: crop pixel (u, v) of a crop starting at (u0, v0) -> world (x, y, 1)."""
        return np.array([[RES_M, 0.0, self.x0 + u0 * RES_M], [0.0, -RES_M, self.y1 - v0 * RES_M], [0.0, 0.0, 1.0]])

    def region(self, x_min: float, y_min: float, x_max: float, y_max: float) -> tuple[np.ndarray, np.ndarray]:
        """The rendered crop covering a world rectangle (clipped to the texture) and its pixel->world map."""
        rows, cols = self.image.shape
        corners = self.to_pixels(np.array([[x_min, y_max], [x_max, y_min]]))
        u0 = int(np.clip(math.floor(corners[0, 0]), 0, cols - 1))
        v0 = int(np.clip(math.floor(corners[0, 1]), 0, rows - 1))
        u1 = int(np.clip(math.ceil(corners[1, 0]) + 1, u0 + 1, cols))
        v1 = int(np.clip(math.ceil(corners[1, 1]) + 1, v0 + 1, rows))
        self.ensure(u0, v0, u1, v1)
        return self.image[v0:v1, u0:u1], self.pixel_to_world(u0, v0)

    def ensure(self, u0: int, v0: int, u1: int, v1: int) -> None:
        """Render every tile the pixel rectangle [u0, u1) x [v0, v1) touches that is not rendered yet."""
        for ti in range(v0 // TILE, (v1 - 1) // TILE + 1):
            for tj in range(u0 // TILE, (u1 - 1) // TILE + 1):
                if not self._done[ti, tj]:
                    self.image[ti * TILE:(ti + 1) * TILE, tj * TILE:(tj + 1) * TILE] = self.render_tile(ti, tj)
                    self._done[ti, tj] = True
                    self.tiles_rendered += 1

    def _tile_world_bbox(self, ti: int, tj: int, pad_m: float) -> tuple[float, float, float, float]:
        x_min = self.x0 + tj * TILE * RES_M - pad_m
        y_max = self.y1 - ti * TILE * RES_M + pad_m
        return x_min, y_max - TILE * RES_M - 2 * pad_m, x_min + TILE * RES_M + 2 * pad_m, y_max

    @staticmethod
    def _touches(piece: Piece, box: tuple[float, float, float, float]) -> bool:
        a = piece.bbox
        return a[0] <= box[2] and a[2] >= box[0] and a[1] <= box[3] and a[3] >= box[1]

    def _poly_px(self, points: np.ndarray, u0: float, v0: float, scale: float = 1.0) -> np.ndarray:
        px = (self.to_pixels(points) - [u0, v0]) / scale
        return np.round(px * (1 << _SHIFT)).astype(np.int32)

    def render_tile(self, ti: int, tj: int) -> np.ndarray:
        """One TILE x TILE tile: floor noise, tape with faint and worn stretches, then light patches."""
        look = self.track.look
        seed = self.track.seed
        u0, v0 = tj * TILE, ti * TILE
        blotch = value_noise(u0, v0, TILE, TILE, 64, seed) + 0.5 * value_noise(u0, v0, TILE, TILE, 16, seed + 1)
        grain = white_noise(u0, v0, TILE, TILE, seed + 2)
        floor = look.floor_brightness + look.floor_blotch * (blotch - 0.75) * 1.6 + look.floor_grain * (grain - 0.5) * 2
        box = self._tile_world_bbox(ti, tj, 0.05)
        alpha = np.zeros((TILE, TILE), dtype=np.uint8)
        worn = np.zeros((TILE, TILE), dtype=np.uint8)
        for piece in self._tape:
            if self._touches(piece, box):
                poly = [self._poly_px(piece.points, u0, v0)]
                cv2.fillPoly(alpha, poly, int(round(255 * piece.alpha)), lineType=cv2.LINE_AA, shift=_SHIFT)
                if piece.wear > 0:
                    cv2.fillPoly(worn, poly, int(round(255 * piece.wear)), lineType=cv2.LINE_8, shift=_SHIFT)
        tape = alpha.astype(np.float32) / 255.0
        if worn.any():
            worn = cv2.dilate(worn, np.ones((3, 3), np.uint8))
            patches = value_noise(u0, v0, TILE, TILE, 6, seed + 3) * 0.7 + value_noise(u0, v0, TILE, TILE, 20,
                                                                                     seed + 4) * 0.3
            keep = np.clip((patches - worn.astype(np.float32) / 255.0 * 0.8 - 0.1) / 0.08, 0.0, 1.0)
            tape *= np.where(worn > 0, keep, 1.0)
        tile = floor + tape * (look.tape_brightness - floor)
        light = self._light_map(ti, tj)
        if light is not None:
            tile *= light
        return np.clip(tile, 0, 255).astype(np.uint8)

    def _light_map(self, ti: int, tj: int) -> np.ndarray | None:
        """Multiplicative light for one tile, or None when no light patch reaches it."""
        pad_m = 3.0 * max((p.softness_m for p in self._light), default=0.0) + 0.1
        box = self._tile_world_bbox(ti, tj, pad_m)
        near = [p for p in self._light if self._touches(p, box)]
        if not near:
            return None
        scale = _LIGHT_SCALE
        pad_px = int(math.ceil(pad_m / RES_M / scale))
        size = TILE // scale + 2 * pad_px
        u0 = tj * TILE - pad_px * scale
        v0 = ti * TILE - pad_px * scale
        total = np.zeros((size, size), dtype=np.float32)
        for group in sorted({p.group for p in near}):
            members = [p for p in near if p.group == group]
            canvas = np.zeros((size, size), dtype=np.float32)
            for member in members:
                cv2.fillPoly(canvas, [self._poly_px(member.points, u0, v0, scale)], 1.0, lineType=cv2.LINE_8,
                             shift=_SHIFT)
            sigma = members[0].softness_m / RES_M / scale
            if sigma > 0.3:
                canvas = cv2.GaussianBlur(canvas, (0, 0), sigma)
            total += (members[0].gain - 1.0) * canvas
        core = total[pad_px:pad_px + TILE // scale, pad_px:pad_px + TILE // scale]
        return 1.0 + cv2.resize(core, (TILE, TILE), interpolation=cv2.INTER_LINEAR)
