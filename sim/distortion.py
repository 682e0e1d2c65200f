"""Radial lens distortion, OpenCV's k1, k2 model, and its inverse: pure numpy.

In normalised camera coordinates (x, y) = (X/Z, Y/Z): r^2 = x^2 + y^2 and
(x_d, y_d) = (x, y) * (1 + k1 r^2 + k2 r^4). Barrel distortion has k1 < 0. The polynomial folds back
beyond the radius where r_d(r) stops growing; rays beyond it are outside the lens's valid field: they
distort to NaN, and distorted radii beyond the fold have no ray (NaN).
"""

from __future__ import annotations

import math

import numpy as np

NEWTON_STEPS = 40


def valid_radius(k1: float, k2: float) -> float:
    """The undistorted radius where r (1 + k1 r^2 + k2 r^4) stops increasing (inf if it never does)."""
    if k2 == 0.0:
        return math.inf if k1 >= 0 else math.sqrt(-1.0 / (3.0 * k1))
    disc = 9.0 * k1 * k1 - 20.0 * k2
    if disc < 0:
        return math.inf
    roots = [(-3.0 * k1 - s * math.sqrt(disc)) / (10.0 * k2) for s in (1.0, -1.0)]
    positive = [z for z in roots if z > 0]
    return math.sqrt(min(positive)) if positive else math.inf


def distort_radius_factor(r2: np.ndarray, k1: float, k2: float) -> np.ndarray:
    return 1.0 + k1 * r2 + k2 * r2 * r2


def distort(xy: np.ndarray, k1: float, k2: float) -> np.ndarray:
    """Normalised undistorted points (N, 2) to distorted ones; NaN beyond the valid radius."""
    xy = np.asarray(xy, dtype=np.float64)
    if k1 == 0.0 and k2 == 0.0:
        return xy
    r2 = np.sum(xy * xy, axis=-1)
    out = xy * distort_radius_factor(r2, k1, k2)[..., None]
    limit = valid_radius(k1, k2)
    if math.isfinite(limit):
        with np.errstate(invalid="ignore"):
            out[~(r2 <= limit * limit)] = np.nan
    return out


def undistort(xy_d: np.ndarray, k1: float, k2: float) -> np.ndarray:
    """Normalised distorted points (N, 2) to undistorted ones (Newton on the radius, kept in a bracket).

    NaN where no ray inside the valid radius gives that distorted radius.
    """
    xy_d = np.asarray(xy_d, dtype=np.float64)
    if k1 == 0.0 and k2 == 0.0:
        return xy_d
    rd = np.hypot(xy_d[..., 0], xy_d[..., 1])
    limit = valid_radius(k1, k2)
    if math.isfinite(limit):
        hi = np.full_like(rd, limit)
        reachable = rd <= limit * (1.0 + k1 * limit ** 2 + k2 * limit ** 4) + 1e-12
    else:
        hi = np.maximum(rd, 1e-12)
        for _ in range(64):
            short = hi * distort_radius_factor(hi * hi, k1, k2) < rd
            if not short.any():
                break
            hi = np.where(short, hi * 2.0, hi)
        reachable = np.ones_like(rd, dtype=bool)
    lo = np.zeros_like(rd)
    r = np.clip(rd, lo, hi)
    for _ in range(NEWTON_STEPS):
        r2 = r * r
        g = r * distort_radius_factor(r2, k1, k2) - rd
        if np.all(np.abs(g[reachable]) <= 1e-14):
            break
        lo = np.where(g < 0, r, lo)
        hi = np.where(g > 0, r, hi)
        slope = 1.0 + 3.0 * k1 * r2 + 5.0 * k2 * r2 * r2
        with np.errstate(divide="ignore", invalid="ignore"):
            step = r - g / slope
        r = np.where((step > lo) & (step < hi) & np.isfinite(step), step, 0.5 * (lo + hi))
    with np.errstate(divide="ignore", invalid="ignore"):
        scale = np.where(rd > 0, r / rd, 1.0 / distort_radius_factor(np.zeros_like(rd), k1, k2))
    out = xy_d * scale[..., None]
    out[~reachable] = np.nan
    return out
