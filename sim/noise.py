"""Value noise anchored to a world grid, so tiles rendered at different times join without seams.

A node's value is a hash of its integer grid position and a seed; between nodes it is interpolated
with a smoothstep. Any rectangle of pixels can be evaluated on its own and matches its neighbours
exactly, which is what a lazily tiled floor texture needs. Pure numpy.
"""

from __future__ import annotations

import numpy as np


def hash_nodes(i: np.ndarray, j: np.ndarray, seed: int) -> np.ndarray:
    """Uniform [0, 1) per integer node (i, j), a pure function of (i, j, seed): boards, tiles, lights.

    32-bit arithmetic that wraps (a multiply-xorshift hash): the same values as the hash of before
    worlds, which masked 64-bit products to 32 bits, in half the time.
    """
    with np.errstate(over="ignore"):
        h = (np.asarray(i).astype(np.uint32) * np.uint32(374761393) + np.asarray(j).astype(np.uint32)
             * np.uint32(668265263) + np.uint32(((seed & 0xFFFFFFFF) * 2246822519) & 0xFFFFFFFF))
        h = (h ^ (h >> np.uint32(13))) * np.uint32(1274126177)
    h = h ^ (h >> np.uint32(16))
    return h.astype(np.float32) * np.float32(1.0 / 4294967296.0)


def _axis(start: int, size: int, cell: int) -> tuple[np.ndarray, np.ndarray, int, int]:
    """For pixels start..start+size-1: the node below each (relative), the smoothstep weight, the first
    node's index and the node count."""
    pos = np.arange(start, start + size, dtype=np.float64) / cell
    below = np.floor(pos)
    first = int(below[0])
    frac = pos - below
    frac = (frac * frac * (3.0 - 2.0 * frac)).astype(np.float32)
    rel = below.astype(np.int64) - first
    return rel, frac, first, int(rel.max()) + 2


def white_noise(u0: int, v0: int, width: int, height: int, seed: int) -> np.ndarray:
    """Independent uniform [0, 1) per pixel (float32): the finest grain, seamless by construction."""
    jj, ii = np.meshgrid(np.arange(v0, v0 + height), np.arange(u0, u0 + width), indexing="ij")
    return hash_nodes(ii, jj, seed)


def value_noise(u0: int, v0: int, width: int, height: int, cell: int, seed: int) -> np.ndarray:
    """Noise in [0, 1) for pixel columns u0.. and rows v0.. on a grid of ``cell``-pixel cells (float32)."""
    bx, fx, i0, nx = _axis(u0, width, cell)
    by, fy, j0, ny = _axis(v0, height, cell)
    jj, ii = np.meshgrid(np.arange(j0, j0 + ny), np.arange(i0, i0 + nx), indexing="ij")
    grid = hash_nodes(ii, jj, seed)
    rows = grid[by] * (1.0 - fy)[:, None] + grid[by + 1] * fy[:, None]
    return rows[:, bx] * (1.0 - fx) + rows[:, bx + 1] * fx
