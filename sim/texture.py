"""The top-down floor texture of a track: floor, tape lines, wear and light, rendered once, by tiles.

The texture is one BGR image over the track's bounding box (plus a margin the camera can see), at
``RES_M`` metres a pixel. Its array is allocated zeroed, which costs no memory until written, and is
filled a tile at a time the first time the camera (or the video inset) looks at it, so a long track
only ever renders the floor near its line. Every tile is a pure function of the track and the world
(``worldspec``): the floor pattern (``floors.py``) and wear come from world-anchored noise and hashes,
and the tape and light patches are drawn from polygons in world coordinates, so tiles join without
seams and a run renders the same floor every time. The studio world's tiles are grey in all three
channels, exactly the grey floor of before worlds.

Pixel (u, v) has its centre at world (x0 + u * RES_M, y1 - v * RES_M): u runs east, v south, so the
image reads like a map with north up.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from .centreline import Centreline
from .floors import floor_tile
from .markings import marking_pieces
from .noise import value_noise, white_noise
from .pieces import Piece, light_pieces, tape_pieces
from .track import Track
from .worldspec import WorldSpec

RES_M = 0.004
TILE = 512
MARGIN_M = 5.0
"""Floor rendered around the tape: more than the camera's far limit (render.FAR_M) from the line."""
_SHIFT = 3
_LIGHT_SCALE = 8
"""Light patches are drawn and blurred at 1/8 of the texture's resolution, then scaled up."""
MIP_LEVELS = 3
WORLD_SEED_STRIDE = 1000003
"""A world's seed shifts every floor seed by this much (seed 0: the track's own floor)."""


class FloorTexture:
    """The track's floor in a world as a lazily tiled image (BGR; grey for the studio world).

    ``region_stored`` and ``region_level`` hand the renderer a crop as stored (and its far-floor
    levels); ``region_bgr`` gives it in colour, ``region`` in grey (the video's inset draws grey).
    """

    def __init__(self, track: Track, line: Centreline, world: WorldSpec | None = None) -> None:
        self.track = track
        self.world = world if world is not None else WorldSpec(name="studio")
        self.seed = track.seed + WORLD_SEED_STRIDE * self.world.seed
        x0, y0, x1, y1 = line.bounds(MARGIN_M)
        cols = math.ceil((x1 - x0) / RES_M / TILE) * TILE
        rows = math.ceil((y1 - y0) / RES_M / TILE) * TILE
        self.x0, self.y1 = x0, y0 + rows * RES_M
        self.channels = 1 if self.world.grey and not any(m.colour for m in track.markings) else 3
        """The studio world's floor is stored grey (a third of the memory and the warping), others BGR
        (and the studio's too under a centre-line track's coloured paint)."""
        self.image = np.zeros((rows, cols, 3) if self.channels == 3 else (rows, cols), dtype=np.uint8)
        self.mips = [] if self.channels == 1 else [np.zeros((rows >> k, cols >> k, 3), dtype=np.uint8)
                                                   for k in range(1, MIP_LEVELS)]
        """The coloured floor at 1/2 and 1/4 of the resolution (block means), for the far floor, where a
        camera pixel spans several texels and sampling the full texture would alias its fine lines (tile
        grout, seams) into dots. The studio floor keeps its single level, as it always had."""
        self._done = np.zeros((rows // TILE, cols // TILE), dtype=bool)
        self._tape = marking_pieces(track, line) if track.markings else tape_pieces(track, line)
        self._light = light_pieces(track, line)
        self.tiles_rendered = 0

    @property
    def shape(self) -> tuple[int, int]:
        """Rows and columns (the image has three channels more)."""
        return self.image.shape[:2]  # type: ignore[return-value]

    def to_pixels(self, xy: np.ndarray) -> np.ndarray:
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        return np.column_stack([(xy[:, 0] - self.x0) / RES_M, (self.y1 - xy[:, 1]) / RES_M])

    def pixel_to_world(self, u0: int = 0, v0: int = 0) -> np.ndarray:
        """3x3 affine: crop pixel (u, v) of a crop starting at (u0, v0) -> world (x, y, 1)."""
        return np.array([[RES_M, 0.0, self.x0 + u0 * RES_M], [0.0, -RES_M, self.y1 - v0 * RES_M], [0.0, 0.0, 1.0]])

    def region(self, x_min: float, y_min: float, x_max: float, y_max: float) -> tuple[np.ndarray, np.ndarray]:
        """``region_stored`` in grey (for callers that draw the floor in grey, like the video's inset)."""
        crop, to_world = self.region_stored(x_min, y_min, x_max, y_max)
        return (crop if crop.ndim == 2 else cv2.cvtColor(crop, cv2.COLOR_BGR2GRAY)), to_world

    def region_bgr(self, x_min: float, y_min: float, x_max: float, y_max: float) -> tuple[np.ndarray, np.ndarray]:
        """``region_stored`` in BGR."""
        crop, to_world = self.region_stored(x_min, y_min, x_max, y_max)
        return (crop if crop.ndim == 3 else cv2.cvtColor(crop, cv2.COLOR_GRAY2BGR)), to_world

    def region_stored(self, x_min: float, y_min: float, x_max: float, y_max: float
                      ) -> tuple[np.ndarray, np.ndarray]:
        """The rendered crop covering a world rectangle (clipped to the texture), as stored (grey for the
        studio world, else BGR), and its pixel->world map."""
        rows, cols = self.shape
        corners = self.to_pixels(np.array([[x_min, y_max], [x_max, y_min]]))
        u0 = int(np.clip(math.floor(corners[0, 0]), 0, cols - 1))
        v0 = int(np.clip(math.floor(corners[0, 1]), 0, rows - 1))
        u1 = int(np.clip(math.ceil(corners[1, 0]) + 1, u0 + 1, cols))
        v1 = int(np.clip(math.ceil(corners[1, 1]) + 1, v0 + 1, rows))
        self.ensure(u0, v0, u1, v1)
        return self.image[v0:v1, u0:u1], self.pixel_to_world(u0, v0)

    def region_level(self, level: int, x_min: float, y_min: float, x_max: float, y_max: float
                     ) -> tuple[np.ndarray, np.ndarray]:
        """``region_stored`` from mip ``level`` (0: the texture itself; 1, 2: half, quarter)."""
        crop, to_world = self.region_stored(x_min, y_min, x_max, y_max)
        if level == 0 or not self.mips:
            return crop, to_world
        k = 1 << level
        u0 = int(round((to_world[0, 2] - self.x0) / RES_M))
        v0 = int(round((self.y1 - to_world[1, 2]) / RES_M))
        su, sv = u0 // k, v0 // k
        eu, ev = -(-(u0 + crop.shape[1]) // k), -(-(v0 + crop.shape[0]) // k)
        half = 0.5 * (k - 1) * RES_M
        to_level = np.array([[k * RES_M, 0.0, self.x0 + su * k * RES_M + half],
                             [0.0, -k * RES_M, self.y1 - sv * k * RES_M - half], [0.0, 0.0, 1.0]])
        return self.mips[level - 1][sv:ev, su:eu], to_level

    def ensure(self, u0: int, v0: int, u1: int, v1: int) -> None:
        """Render every tile the pixel rectangle [u0, u1) x [v0, v1) touches that is not rendered yet."""
        for ti in range(v0 // TILE, (v1 - 1) // TILE + 1):
            for tj in range(u0 // TILE, (u1 - 1) // TILE + 1):
                if not self._done[ti, tj]:
                    tile = self.render_tile(ti, tj)
                    self.image[ti * TILE:(ti + 1) * TILE, tj * TILE:(tj + 1) * TILE] = (
                        tile if self.channels == 3 else tile[..., 0])
                    for level, mip in enumerate(self.mips, start=1):
                        n = TILE >> level
                        mip[ti * n:(ti + 1) * n, tj * n:(tj + 1) * n] = cv2.resize(tile, (n, n),
                                                                                 interpolation=cv2.INTER_AREA)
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
        """One TILE x TILE x 3 tile: the world's floor, tape with faint and worn stretches, light patches."""
        look = self.track.look
        seed = self.seed
        u0, v0 = tj * TILE, ti * TILE
        floor = floor_tile(self.world.floor, look, self.x0, self.y1, u0, v0, TILE, seed)
        tile = floor
        for colour, pieces in self._tape_groups().items():
            tape = self._tape_alpha(pieces, ti, tj)
            if tape is None:
                continue
            value = self._tape_value(colour, look.tape_brightness, u0, v0, seed)
            if tile.ndim == 2 and value.ndim == 2:
                tile = tile + tape * (value - tile)
            else:
                tile = _bgr(tile) + tape[..., None] * (_bgr(value) - _bgr(tile))
        light = self._light_map(ti, tj)
        if light is not None:
            tile = tile * (light if tile.ndim == 2 else light[..., None])
        return _bgr(np.clip(tile, 0, 255).astype(np.uint8))

    def _tape_groups(self) -> dict[tuple[float, float, float] | None, list[Piece]]:
        """Tape pieces by the colour their side has in this world (one group when both sides match)."""
        groups: dict[tuple[float, float, float] | None, list[Piece]] = {}
        for piece in self._tape:
            colour = piece.colour if piece.colour is not None else self.world.tape.side_colour(piece.side)
            groups.setdefault(colour, []).append(piece)
        return groups

    def _tape_value(self, colour: tuple[float, float, float] | None, grey: float, u0: int, v0: int,
                    seed: int) -> np.ndarray:
        """The tape's own colour over the tile: the track's grey, or the world's BGR with its grain."""
        tape = self.world.tape
        base = np.full((1, 1), grey, dtype=np.float32) if colour is None else np.asarray(colour, np.float32)[None, None]
        if not tape.grain:
            return base
        grain = tape.grain * (white_noise(u0, v0, TILE, TILE, seed + 5) - 0.5) * 2.0
        return base + (grain if colour is None else grain[..., None])

    def _tape_alpha(self, pieces: list[Piece], ti: int, tj: int) -> np.ndarray | None:
        """Coverage (0..1) of these tape pieces over one tile, with wear rubbed off; None if none touch it."""
        seed = self.seed
        u0, v0 = tj * TILE, ti * TILE
        box = self._tile_world_bbox(ti, tj, 0.05)
        near = [p for p in pieces if self._touches(p, box)]
        if not near:
            return None
        alpha = np.zeros((TILE, TILE), dtype=np.uint8)
        worn = np.zeros((TILE, TILE), dtype=np.uint8)
        world_wear = self.world.tape.wear
        for piece in near:
            poly = [self._poly_px(piece.points, u0, v0)]
            cv2.fillPoly(alpha, poly, int(round(255 * piece.alpha)), lineType=cv2.LINE_AA, shift=_SHIFT)
            wear = 1.0 - (1.0 - piece.wear) * (1.0 - world_wear)
            if wear > 0:
                cv2.fillPoly(worn, poly, int(round(255 * wear)), lineType=cv2.LINE_8, shift=_SHIFT)
        tape = alpha.astype(np.float32) / 255.0
        if worn.any():
            worn = cv2.dilate(worn, np.ones((3, 3), np.uint8))
            patches = value_noise(u0, v0, TILE, TILE, 6, seed + 3) * 0.7 + value_noise(u0, v0, TILE, TILE, 20,
                                                                                     seed + 4) * 0.3
            keep = np.clip((patches - worn.astype(np.float32) / 255.0 * 0.8 - 0.1) / 0.08, 0.0, 1.0)
            tape *= np.where(worn > 0, keep, 1.0)
        return tape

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


def _bgr(image: np.ndarray) -> np.ndarray:
    """A grey image (H, W) as three equal channels; a (1, 1) value or a BGR image as it is."""
    if image.ndim == 3:
        return image
    if image.shape == (1, 1):
        return image[..., None]
    return np.repeat(image[..., None], 3, axis=2)
