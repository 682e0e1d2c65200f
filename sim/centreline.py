"""The centre line sampled: positions, headings and curvature every centimetre, and locating points on it.

Apart from the track types (``track``) because it is the numeric side: arrays built once per run that
the renderer and the world query every frame (where is the car, what lies ahead). Geometry is pure:
nothing here draws or moves.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .track import Segment, Track

STEP_M = 0.01
"""Centre-line sample spacing."""
RUN_IN_M = 2.0
RUN_OUT_M = 4.0
"""An open track's tape goes on this far before its start and past its end, so the camera sees lane
lines at both; the extra is never counted as distance."""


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
            x, y, psi = seg.advance(x, y, psi, seg.length_m)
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
        reach = self.track.reach_m + margin
        return (float(self.x.min()) - reach, float(self.y.min()) - reach, float(self.x.max()) + reach,
                float(self.y.max()) + reach)

