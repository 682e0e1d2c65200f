"""Ceiling lights mirrored in a glossy floor: highlights that move as the car moves.

A world's lights hang on a grid over the floor (``LightSpec``), each grid cell holding one with the
world's ``fill`` probability, shifted by up to ``jitter_m``, all a pure function of the cell and the
seed, so the lights are where they are whatever the track and however far the car drives. A mirror
floor shows a light at height H where the camera sees the point (x, y, -H): each frame projects the
mirror images of the lights near the camera. A lamp is a cluster of ``bulbs`` small discs, a strip a
line; the finish spreads them into a glow ``spread_deg`` wide and ``streak`` times longer along the
view (a glossy floor's highlights are long streaks towards the camera), scaled so that the peak is
``strength`` grey levels, which saturates the sensor as real highlights do, with a ``halo`` of haze
around it (its peak that share of the core's).

Drawn at a quarter of the frame's size (a blurred glow needs no more), then scaled up and added.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from .camera import Intrinsics, View
from .noise import hash_nodes
from .worldspec import LightSpec, WorldSpec

REACH_M = 10.0
"""Lights farther from the camera than this are not drawn (their reflections lie near the horizon)."""
SCALE = 4
NEAR_DEPTH_M = 0.15


class Highlights:
    """The mirror images of one world's ceiling lights, frame by frame."""

    def __init__(self, world: WorldSpec, intrinsics: Intrinsics) -> None:
        self.lights = world.lights
        self.seed = world.seed
        self.k = intrinsics
        self.streak = max(1.0, world.gloss.streak)
        self.spread_px = max(0.5, intrinsics.f * math.radians(world.gloss.spread_deg) / SCALE)
        self.halo = world.gloss.halo
        self._layer = np.zeros((intrinsics.height // SCALE, intrinsics.width // SCALE, 3), dtype=np.float32)

    def __bool__(self) -> bool:
        return bool(self.lights)

    def add(self, image: np.ndarray, view: View, floor_mask: np.ndarray) -> None:
        """Add the highlights seen from ``view`` to ``image`` where ``floor_mask`` is set."""
        layer = self._layer
        layer[:] = 0
        drawn = False
        for spec in self.lights:
            drawn |= self._draw(layer, view, spec)
        if not drawn:
            return
        blurred = cv2.GaussianBlur(layer, (0, 0), sigmaX=self.spread_px, sigmaY=self.spread_px * self.streak)
        if self.halo > 0:
            h, w = blurred.shape[:2]
            small = cv2.resize(np.minimum(blurred, 255.0), (w // 4, h // 4), interpolation=cv2.INTER_AREA)
            haze = cv2.GaussianBlur(small, (0, 0), sigmaX=self.spread_px, sigmaY=self.spread_px * self.streak)
            haze = cv2.resize(haze, (w, h), interpolation=cv2.INTER_LINEAR)
            blurred = cv2.addWeighted(blurred, 1.0, haze, self.halo * 16.0, 0.0)
        up = cv2.resize(np.clip(blurred, 0, 255).astype(np.uint8), (self.k.width, self.k.height),
                        interpolation=cv2.INTER_LINEAR)
        cv2.add(image, up, dst=image, mask=floor_mask)

    def positions(self, spec: LightSpec, x: float, y: float) -> np.ndarray:
        """Centres (N, 2) of this grid's lights within REACH_M of (x, y)."""
        along = spec.spacing_m
        across = spec.across_m or spec.spacing_m
        c, s = math.cos(math.radians(spec.angle_deg)), math.sin(math.radians(spec.angle_deg))
        a, b = x * c + y * s, -x * s + y * c
        ia = np.arange(math.floor((a - REACH_M) / along), math.ceil((a + REACH_M) / along) + 1)
        ib = np.arange(math.floor((b - REACH_M) / across), math.ceil((b + REACH_M) / across) + 1)
        gi, gj = np.meshgrid(ia, ib)
        gi, gj = gi.ravel(), gj.ravel()
        seed = self.seed * 7 + int(spec.height_m * 1000) + 17
        keep = hash_nodes(gi, gj, seed) < spec.fill
        jitter_a = (hash_nodes(gi, gj, seed + 1) - 0.5) * 2 * spec.jitter_m
        jitter_b = (hash_nodes(gi, gj, seed + 2) - 0.5) * 2 * spec.jitter_m
        pa = (gi + 0.5) * along + jitter_a
        pb = (gj + 0.5) * across + jitter_b
        px, py = pa * c - pb * s, pa * s + pb * c
        near = keep & (np.hypot(px - x, py - y) < REACH_M)
        return np.column_stack([px[near], py[near]])

    def _peak(self, radius_px: float, streaked: bool) -> float:
        """Share of a disc's (or a line's) value left at its centre after the glow's blur."""
        sx, sy = self.spread_px, self.spread_px * self.streak
        across = 1.0 - math.exp(-radius_px ** 2 / (2 * sx ** 2))
        along = 1.0 if streaked else 1.0 - math.exp(-radius_px ** 2 / (2 * sy ** 2))
        return max(math.sqrt(across * along), 0.02)

    def _draw(self, layer: np.ndarray, view: View, spec: LightSpec) -> bool:
        centres = self.positions(spec, float(view.centre[0]), float(view.centre[1]))
        if not len(centres):
            return False
        colour = np.asarray(spec.colour, dtype=np.float64) / 255.0 * spec.strength
        if spec.kind == "strip":
            return self._strips(layer, view, spec, centres, colour)
        bulbs = np.concatenate([self._bulbs(spec, cx, cy) for cx, cy in centres])
        uv, depth = view.project(np.column_stack([bulbs, np.full(len(bulbs), -spec.height_m)]))
        f = self.k.f / SCALE
        h, w = layer.shape[:2]
        uv = _coarse(uv)
        seen = (depth > NEAR_DEPTH_M) & (uv[:, 0] > -20) & (uv[:, 0] < w + 20) & (uv[:, 1] > -20) & (uv[:, 1] < h + 20)
        for (u, v), d in zip(uv[seen], depth[seen], strict=True):
            radius = max(0.7, f * spec.size_m / d / math.sqrt(spec.bulbs))
            gain = 1.0 / self._peak(radius, streaked=False)
            cv2.circle(layer, (int(round(u * 4)), int(round(v * 4))), int(round(radius * 4)), tuple(colour * gain), -1,
                       cv2.LINE_AA, shift=2)
        return bool(seen.any())

    def _strips(self, layer: np.ndarray, view: View, spec: LightSpec, centres: np.ndarray,
                colour: np.ndarray) -> bool:
        """Strip lights: their mirrored tubes cut to the part in front of the camera, drawn as lines."""
        c, s = math.cos(math.radians(spec.angle_deg)), math.sin(math.radians(spec.angle_deg))
        half = 0.5 * spec.length_m * np.array([c, s])
        z = np.full((len(centres), 1), -spec.height_m)
        a = np.column_stack([centres - half, z])
        b = np.column_stack([centres + half, z])
        da = (a - view.centre) @ view.rotation[2]
        db = (b - view.centre) @ view.rotation[2]
        keep = np.maximum(da, db) > NEAR_DEPTH_M
        a, b, da, db = a[keep], b[keep], da[keep], db[keep]
        if not len(a):
            return False
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.clip((NEAR_DEPTH_M - da) / (db - da), 0.0, 1.0)[:, None]
            u = np.clip((NEAR_DEPTH_M - db) / (da - db), 0.0, 1.0)[:, None]
        a = np.where((da < NEAR_DEPTH_M)[:, None], a + t * (b - a), a)
        b = np.where((db < NEAR_DEPTH_M)[:, None], b + u * (a - b), b)
        uv, depth = view.project(np.concatenate([a, b]))
        n = len(a)
        ua, ub = _coarse(uv[:n]), _coarse(uv[n:])
        h, w = layer.shape[:2]
        inside = ~(((ua[:, 0] < -20) & (ub[:, 0] < -20)) | ((ua[:, 0] > w + 20) & (ub[:, 0] > w + 20))
                   | ((ua[:, 1] > h + 20) & (ub[:, 1] > h + 20)))
        f = self.k.f / SCALE
        nearest = np.minimum(depth[:n], depth[n:])
        for i in np.flatnonzero(inside):
            thick = max(1.0, f * spec.size_m / float(nearest[i]))
            gain = 1.0 / self._peak(0.5 * thick, streaked=True)
            p0 = np.round(ua[i] * 4).astype(np.int64)
            p1 = np.round(ub[i] * 4).astype(np.int64)
            cv2.line(layer, (int(p0[0]), int(p0[1])), (int(p1[0]), int(p1[1])), tuple(colour * gain),
                     int(round(thick)), cv2.LINE_AA, shift=2)
        return bool(inside.any())

    def _bulbs(self, spec: LightSpec, cx: float, cy: float) -> np.ndarray:
        """A lamp's bulbs: ``bulbs`` points on a ring of ``size_m`` around its centre."""
        if spec.bulbs == 1:
            return np.array([[cx, cy]])
        turn = 2 * math.pi * float(hash_nodes(np.array([int(cx * 100)]), np.array([int(cy * 100)]), self.seed)[0])
        angles = turn + 2 * math.pi * np.arange(spec.bulbs) / spec.bulbs
        return np.column_stack([cx + spec.size_m * np.cos(angles), cy + spec.size_m * np.sin(angles)])


def _coarse(uv: np.ndarray) -> np.ndarray:
    """Frame pixels to the layer's (pixel centres kept: the layer is scaled up with a linear resize)."""
    return (uv + 0.5) / SCALE - 0.5
