"""Floor patterns from above, one texture tile at a time: plain, wood, carpet, tiles, concrete.

Every pattern is a pure function of world position and seed (world-anchored noise from ``noise.py``,
boards and tiles found by arithmetic on rotated world coordinates, their colours from a hash of their
index), so tiles join without seams and a seed renders the same floor every time. ``plain`` without a
colour is the studio floor, computed exactly as it always was (grey, 2-D); the others are BGR float32.
"""

from __future__ import annotations

import math

import numpy as np

from .noise import hash_nodes, value_noise, white_noise
from .track import Look
from .worldspec import FloorSpec

RES_M = 0.004
"""Metres a texture pixel (texture.RES_M; repeated here so this module stands alone)."""


def grey_floor(look: Look, u0: int, v0: int, size: int, seed: int) -> np.ndarray:
    """The studio floor: grey blotches and grain around the track's floor brightness."""
    blotch = value_noise(u0, v0, size, size, 64, seed) + 0.5 * value_noise(u0, v0, size, size, 16, seed + 1)
    grain = white_noise(u0, v0, size, size, seed + 2)
    return look.floor_brightness + look.floor_blotch * (blotch - 0.75) * 1.6 + look.floor_grain * (grain - 0.5) * 2


def _coords(x0: float, y1: float, u0: int, v0: int, size: int, angle_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """World coordinates of the tile's pixel centres turned by ``angle_deg``: along and across (m)."""
    x = (x0 + (u0 + np.arange(size, dtype=np.float64)) * RES_M).astype(np.float32)[None, :]
    y = (y1 - (v0 + np.arange(size, dtype=np.float64)) * RES_M).astype(np.float32)[:, None]
    c, s = np.float32(math.cos(math.radians(angle_deg))), np.float32(math.sin(math.radians(angle_deg)))
    return x * c + y * s, -x * s + y * c


def _line_cover(distance_m: np.ndarray, width_m: float) -> np.ndarray:
    """How much of a pixel a line ``width_m`` wide covers, from the distance of its centre (anti-aliased)."""
    half = 0.5 * width_m
    return np.clip((half + 0.5 * RES_M - distance_m) / RES_M, 0.0, 1.0).astype(np.float32) * min(1.0, width_m / RES_M)


def _tint(base: tuple[float, float, float], tone: np.ndarray, hue: np.ndarray) -> np.ndarray:
    """Per-pixel colour: ``base`` brighter or darker by ``tone`` and warmer or cooler by ``hue`` (fractions)."""
    b, g, r = base
    out = np.empty((*tone.shape, 3), dtype=np.float32)
    out[..., 0] = b * (1.0 + tone) * (1.0 - hue)
    out[..., 1] = g * (1.0 + tone) * (1.0 + 0.35 * hue)
    out[..., 2] = r * (1.0 + tone) * (1.0 + 0.6 * hue)
    return out


def _spread(h: np.ndarray, amount: float) -> np.ndarray:
    return ((h * 2.0 - 1.0) * amount).astype(np.float32)


def _noise_terms(spec: FloorSpec, u0: int, v0: int, size: int, seed: int, grain: float, blotch: float,
                 cell: int = 48) -> np.ndarray:
    """Mottling and grain in grey levels, added to every channel."""
    g = spec.grain if spec.grain is not None else grain
    m = spec.blotch if spec.blotch is not None else blotch
    out = g * (white_noise(u0, v0, size, size, seed + 2) - 0.5) * 2.0
    if m:
        low = value_noise(u0, v0, size, size, cell, seed) + 0.5 * value_noise(u0, v0, size, size, cell // 4, seed + 1)
        out += m * (low - 0.75) * 1.6
    return out.astype(np.float32)


def _per_cell(rows: np.ndarray, cols: np.ndarray, seed: int, count: int) -> np.ndarray:
    """``count`` hashes per grid cell (rows x cols of integer indices), looked up from a small table:
    a tile holds a few hundred boards or tiles, so hashing them once each beats hashing every pixel."""
    r0, c0 = int(rows.min()), int(cols.min())
    ri, ci = rows - r0, cols - c0
    n_r, n_c = int(ri.max()) + 1, int(ci.max()) + 1
    jj, ii = np.meshgrid(np.arange(c0, c0 + n_c), np.arange(r0, r0 + n_r))
    table = np.stack([hash_nodes(ii * 7919 + jj, np.full_like(ii, k), seed + k) for k in range(count)], axis=-1)
    return np.take(table.reshape(-1, count), ri * n_c + ci, axis=0)


def wood(spec: FloorSpec, x0: float, y1: float, u0: int, v0: int, size: int, seed: int) -> np.ndarray:
    """Planks: rows of boards with staggered joints, growth rings in arcs, per-board colour, dark seams."""
    a, b = _coords(x0, y1, u0, v0, size, spec.angle_deg)
    width = np.float32(spec.plank_width_m)
    pos = b / width
    row = np.floor(pos)
    fb = pos - row
    row_i = row.astype(np.int32)
    r0 = int(row_i.min())
    ri = row_i - r0
    rows = np.arange(r0, r0 + int(ri.max()) + 1)
    row_hash = np.stack([hash_nodes(rows, np.zeros_like(rows), seed + 10),
                         hash_nodes(rows, np.ones_like(rows), seed + 11)], axis=-1)
    per_row = np.take(row_hash, ri, axis=0)
    length = np.float32(spec.plank_length_m) * (0.6 + 0.8 * per_row[..., 1])
    along = a + per_row[..., 0] * np.float32(spec.plank_length_m)
    plank = np.floor(along / length)
    local = along - plank * length
    h = _per_cell(row_i, plank.astype(np.int32), seed + 12, 3)
    h_tone, h_hue, h_fig = h[..., 0], h[..., 1], h[..., 2]
    warp = value_noise(u0, v0, size, size, 24, seed + 15) - 0.5
    centre = (0.2 + 0.6 * h_fig) * length
    period = np.float32(spec.ring_period_m) * (0.6 + 0.8 * h_hue)
    q = ((fb - 0.5 + 0.8 * (h_fig - 0.5)) * width + np.float32(spec.figure) * (local - centre) ** 2 / (0.5 + h_tone)
         + np.float32(0.4 * spec.ring_period_m) * warp) / period
    ring = (0.5 + 0.5 * np.cos(np.float32(2.0 * math.pi) * q)) ** 3
    colour = _tint(spec.colour or (0, 0, 0), _spread(h_tone, spec.tone), _spread(h_hue, spec.hue))
    shade = 1.0 - np.float32(spec.rings) * ring
    distance = np.minimum(np.minimum(fb, 1.0 - fb) * width, np.minimum(local, length - local))
    shade *= 1.0 - np.float32(spec.seam) * _line_cover(distance, spec.seam_width_m)
    colour *= shade[..., None]
    colour += _noise_terms(spec, u0, v0, size, seed, 3.0, 6.0)[..., None]
    return colour


def carpet(spec: FloorSpec, x0: float, y1: float, u0: int, v0: int, size: int, seed: int) -> np.ndarray:
    """Tufts (8 mm), mottling, mixed-colour fibres, and carpet tiles laid in alternating pile directions."""
    tone = np.zeros((size, size), dtype=np.float32)
    if spec.tile_m > 0:
        a, b = _coords(x0, y1, u0, v0, size, 0.0)
        ia = np.floor(a / spec.tile_m).astype(np.int32)
        ib = np.floor(b / spec.tile_m).astype(np.int32)
        checker = ((ia + ib) % 2).astype(np.float32) * 2.0 - 1.0
        tone = checker * spec.tone + _spread(_per_cell(ia, ib, seed + 20, 1)[..., 0], 0.3 * spec.tone)
    colour = _tint(spec.colour or (0, 0, 0), tone, np.zeros_like(tone))
    tufts = spec.pile * (value_noise(u0, v0, size, size, 2, seed + 21) - 0.5) * 2.0
    colour += (tufts + _noise_terms(spec, u0, v0, size, seed, 8.0, 10.0, cell=40))[..., None]
    if spec.fleck:
        for ch in range(3):
            colour[..., ch] += spec.fleck * (white_noise(u0, v0, size, size, seed + 22 + ch) - 0.5) * 2.0
    return colour


def _grid(spec: FloorSpec, x0: float, y1: float, u0: int, v0: int, size: int
          ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Square grid cells of ``tile_m``: their indices along and across, and the distance to the nearest line."""
    a, b = _coords(x0, y1, u0, v0, size, spec.angle_deg)
    t = spec.tile_m
    pa, pb = a / t, (b - spec.offset_m) / t
    ia, ib = np.floor(pa), np.floor(pb)
    fa, fb = pa - ia, pb - ib
    distance = np.minimum(np.minimum(fa, 1.0 - fa), np.minimum(fb, 1.0 - fb)) * t
    return ia.astype(np.int32), ib.astype(np.int32), distance


def tiles(spec: FloorSpec, x0: float, y1: float, u0: int, v0: int, size: int, seed: int) -> np.ndarray:
    """Square tiles on a grid along ``angle_deg`` (parallel to a straight lane), grout between them."""
    ia, ib, distance = _grid(spec, x0, y1, u0, v0, size)
    h = _per_cell(ia, ib, seed + 30, 2)
    colour = _tint(spec.colour or (0, 0, 0), _spread(h[..., 0], spec.tone), _spread(h[..., 1], spec.hue))
    colour += _noise_terms(spec, u0, v0, size, seed, 2.0, 4.0, cell=32)[..., None]
    cover = _line_cover(distance, spec.seam_width_m)[..., None]
    grout = np.asarray(spec.seam_colour or (0.6 * np.asarray(spec.colour or (0, 0, 0))), dtype=np.float32)
    grout_tone = 1.0 + 0.25 * (value_noise(u0, v0, size, size, 24, seed + 32) - 0.5)
    return colour * (1.0 - cover) + cover * grout * grout_tone[..., None]


def concrete(spec: FloorSpec, x0: float, y1: float, u0: int, v0: int, size: int, seed: int) -> np.ndarray:
    """Polished concrete: mottling over several scales, dark stains, aggregate specks, saw-cut joints."""
    base = np.zeros((size, size), dtype=np.float32)
    colour = _tint(spec.colour or (0, 0, 0), base, base)
    octaves = (value_noise(u0, v0, size, size, 128, seed + 40) + 0.5 * value_noise(u0, v0, size, size, 32, seed + 41)
               + 0.25 * value_noise(u0, v0, size, size, 8, seed + 42) - 0.875) / 1.75
    blotch = spec.blotch if spec.blotch is not None else 12.0
    grain = spec.grain if spec.grain is not None else 6.0
    shade = np.ones((size, size), dtype=np.float32)
    if spec.stains:
        cell = max(4, int(round(spec.stain_size_m / RES_M)))
        s = value_noise(u0, v0, size, size, cell, seed + 43) * 0.7 + value_noise(u0, v0, size, size, cell // 4,
                                                                                 seed + 44) * 0.3
        shade *= 1.0 - spec.stains * np.clip((s - 0.58) / 0.12, 0.0, 1.0)
    speck = white_noise(u0, v0, size, size, seed + 45)
    shade *= np.where(speck > 0.985, 0.75, 1.0).astype(np.float32)
    if spec.tile_m > 0:
        _, _, distance = _grid(spec, x0, y1, u0, v0, size)
        shade *= 1.0 - spec.seam * _line_cover(distance, spec.seam_width_m)
    colour *= shade[..., None]
    colour += (blotch * 2.0 * octaves + grain * (white_noise(u0, v0, size, size, seed + 2) - 0.5) * 2.0)[..., None]
    return colour


PATTERNS = {"wood": wood, "carpet": carpet, "tiles": tiles, "concrete": concrete}


def floor_tile(spec: FloorSpec, look: Look, x0: float, y1: float, u0: int, v0: int, size: int,
               seed: int) -> np.ndarray:
    """One tile of floor: (size, size) grey for the studio floor, else (size, size, 3) BGR float32."""
    if spec.kind == "plain":
        grey = grey_floor(look, u0, v0, size, seed)
        if spec.colour is None:
            return grey
        return grey[..., None] * (np.asarray(spec.colour, dtype=np.float32) / max(look.floor_brightness, 1.0))
    return PATTERNS[spec.kind](spec, x0, y1, u0, v0, size, seed)
