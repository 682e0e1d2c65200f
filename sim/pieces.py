"""The texture's polygons: tape lines and light patches in world coordinates, cut into pieces.

Apart from ``texture`` (which rasterises pieces into tiles) because it is geometry: which stretches of
which line are laid, faint or worn (the track's hazards), and the polygons that cover them. A pair
track's two tapes are here; a centre-line track's markings are ``markings``, built on these helpers.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .centreline import Centreline
from .track import Faint, Gap, Light, Track

PIECE_SAMPLES = 150
"""Tape and light polygons are cut into pieces of this many centre-line samples (1.5 m): simple
polygons, and a tile only draws the pieces that touch it."""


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
    side: str = ""
    """Tape pieces: "left" or "right" (a world may colour them differently)."""
    colour: tuple[float, float, float] | None = None
    """A centre-line track's marking in its own paint (BGR); None: the world's colour for the side."""


def band_polygon(line: Centreline, idx: np.ndarray, inner: float, outer: float) -> np.ndarray:
    a = line.offset_xy(inner, idx)
    b = line.offset_xy(outer, idx)
    return np.concatenate([a, b[::-1]])


def bbox_of(points: np.ndarray) -> tuple[float, float, float, float]:
    return (float(points[:, 0].min()), float(points[:, 1].min()), float(points[:, 0].max()),
            float(points[:, 1].max()))


def runs_of(values: np.ndarray) -> list[tuple[int, int]]:
    """[start, stop) index ranges over which the rows of ``values`` stay equal."""
    change = np.any(values[1:] != values[:-1], axis=1)
    edges = np.concatenate([[0], np.nonzero(change)[0] + 1, [len(values)]])
    return [(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:], strict=True)]


def chunks(start: int, stop: int, n: int, closed: bool) -> list[np.ndarray]:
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
    """Both tape lines of a pair track as polygons, split where gaps and faint stretches begin and end."""
    pieces = []
    half = 0.5 * track.lane_width_m
    for side, sign in (("left", 1.0), ("right", -1.0)):
        state = tape_state(track, line, side)
        for start, stop in runs_of(state):
            present, alpha, wear = state[start]
            if not present or alpha <= 0:
                continue
            for idx in chunks(start, stop, line.n, line.closed):
                poly = band_polygon(line, idx, sign * half, sign * (half + track.tape_width_m))
                pieces.append(Piece(poly, bbox_of(poly), alpha=float(alpha), wear=float(wear), side=side))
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
        for start, stop in runs_of(mask):
            if not mask[start, 0]:
                continue
            for idx in chunks(start, stop, line.n, line.closed):
                poly = band_polygon(line, idx, hazard.offset_m - 0.5 * hazard.width_m,
                                     hazard.offset_m + 0.5 * hazard.width_m)
                pieces.append(Piece(poly, bbox_of(poly), gain=hazard.gain, softness_m=hazard.softness_m, group=group))
    return pieces
