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
    x = (x0 + (u0 + np.arange(size, dtype=np.float64)) * RES_M)[None, :]
    y = (y1 - (v0 + np.arange(size, dtype=np.float64)) * RES_M)[:, None]
    c, s = math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))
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


def wood(spec: FloorSpec, x0: float, y1: float, u0: int, v0: int, size: int, seed: int) -> np.ndarray:
    """Planks: rows of boards with staggered joints, growth rings in arcs, per-board colour, dark seams."""
    a, b = _coords(x0, y1, u0, v0, size, spec.angle_deg)
    width = spec.plank_width_m
    row = np.floor(b / width)
    fb = b / width - row
    row_i = row.astype(np.int64)
    zero = np.zeros_like(row_i)
    length = spec.plank_length_m * (0.6 + 0.8 * hash_nodes(row_i, zero + 1, seed + 11))
    along = a + hash_nodes(row_i, zero, seed + 10) * spec.plank_length_m
    plank = np.floor(along / length)
    local = along - plank * length
    plank_i = plank.astype(np.int64)
    board = row_i * 7919 + plank_i
    h_tone = hash_nodes(board, zero, seed + 12)
    h_hue = hash_nodes(board, zero + 2, seed + 13)
    h_fig = hash_nodes(board, zero + 3, seed + 14)
    warp = value_noise(u0, v0, size, size, 24, seed + 15) - 0.5
    centre = (0.2 + 0.6 * h_fig) * length
    period = spec.ring_period_m * (0.6 + 0.8 * h_hue)
    q = ((fb - 0.5 + 0.8 * (h_fig - 0.5)) * width + spec.figure * (local - centre) ** 2 / (0.5 + h_tone)
         + 0.4 * spec.ring_period_m * warp) / period
    ring = (0.5 + 0.5 * np.cos(2.0 * math.pi * q)).astype(np.float32) ** 3
    colour = _tint(spec.colour or (0, 0, 0), _spread(h_tone, spec.tone), _spread(h_hue, spec.hue))
    shade = 1.0 - spec.rings * ring
    distance = np.minimum(np.minimum(fb, 1.0 - fb) * width, np.minimum(local, length - local))
    shade *= 1.0 - spec.seam * _line_cover(distance, spec.seam_width_m)
    colour *= shade[..., None]
    colour += _noise_terms(spec, u0, v0, size, seed, 3.0, 6.0)[..., None]
    return colour


def carpet(spec: FloorSpec, x0: float, y1: float, u0: int, v0: int, size: int, seed: int) -> np.ndarray:
    """Tufts (8 mm), mottling, mixed-colour fibres, and carpet tiles laid in alternating pile directions."""
    tone = np.zeros((size, size), dtype=np.float32)
    if spec.tile_m > 0:
        a, b = _coords(x0, y1, u0, v0, size, 0.0)
        ia = np.floor(a / spec.tile_m).astype(np.int64)
        ib = np.floor(b / spec.tile_m).astype(np.int64)
        checker = ((ia + ib) % 2).astype(np.float32) * 2.0 - 1.0
        tone = checker * spec.tone + _spread(hash_nodes(ia, ib, seed + 20), 0.3 * spec.tone)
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
    return ia.astype(np.int64), ib.astype(np.int64), distance


def tiles(spec: FloorSpec, x0: float, y1: float, u0: int, v0: int, size: int, seed: int) -> np.ndarray:
    """Square tiles on a grid along ``angle_deg`` (parallel to a straight lane), grout between them."""
    ia, ib, distance = _grid(spec, x0, y1, u0, v0, size)
    colour = _tint(spec.colour or (0, 0, 0), _spread(hash_nodes(ia, ib, seed + 30), spec.tone),
                   _spread(hash_nodes(ia, ib, seed + 31), spec.hue))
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
