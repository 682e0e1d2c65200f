"""What the camera sees beyond the floor's far line, and what a glossy floor mirrors of it.

``flat``: the studio's plain dim wall, fixed in the image (as before worlds). ``room``: a wall all
round the camera at the floor's far distance (``FAR_M``), drawn once per world as a panorama over
bearing (columns, 0.25 degrees each) and height on the wall (rows, 1 cm each): the wall's colours, a
baseboard, the ceiling above it, and the world's items (furniture, windows, curtains, doors) at
bearings chosen by the seed. Under the panorama's floor line it holds the wall's mirror image,
blurred by the gloss's roughness and scaled by its strength.

A frame looks it up with one ``cv2.remap``: each pixel's ray gives a bearing and, where it meets the
wall's cylinder at ``FAR_M``, a height ``z = h + FAR_M tan(elevation)``. Rays below the horizon
before the far line meet the floor; their mirrored ray meets the wall at ``-z``, so the same lookup
gives the reflection, weighted by a Fresnel term of the ray's elevation (a varnished floor mirrors
strongly at grazing angles and weakly straight down). The maps are worked out on a coarse grid and
scaled up (smooth functions), and the lookup is done at half the frame's size (the room is out of
focus and its mirror image blurred), so it costs about a millisecond.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from .camera import Intrinsics, View
from .noise import value_noise
from .worldspec import BackdropSpec, GlossSpec, ItemSpec, WorldSpec

DEG_PER_COL = 0.25
DZ_M = 0.01
CEILING_M = 1.0
"""Ceiling rows above the wall's top (rays higher still see the last row)."""
COARSE = 8
"""The lookup maps are computed every COARSE pixels and scaled up."""
FRESNEL_R0 = 0.04
"""Normal-incidence reflectance of a varnish (refractive index 1.5), Schlick's approximation."""
REFLECT_GAIN = 1.6
"""Bright parts of the room (windows, lamps) are brighter than 255: their mirror images saturate."""


class FlatBackdrop:
    """The studio wall: dim grey, a little brighter towards the floor, fixed in the image."""

    reflective = False

    def __init__(self, intrinsics: Intrinsics, wall_brightness: float, rng: np.random.Generator) -> None:
        w, h = intrinsics.width, intrinsics.height
        rows = np.arange(h, dtype=np.float32)[:, None]
        self._wall = np.clip(wall_brightness + 25.0 * rows / h
                             + 6.0 * cv2.resize(rng.normal(0, 1, (1, 16)).astype(np.float32), (w, h)), 0, 255
                             ).astype(np.uint8)

    def environment(self, view: View) -> np.ndarray:
        """The wall, grey (the renderer turns it to BGR when the floor is coloured)."""
        return self._wall


class RoomBackdrop:
    """The room around the camera as a panorama, and its mirror image in the floor."""

    reflective = True

    def __init__(self, world: WorldSpec, intrinsics: Intrinsics, far_m: float) -> None:
        self.k = intrinsics
        self.far_m = far_m
        self.gloss = world.gloss
        self.reflective = world.gloss.reflect > 0
        self.cols = int(round(360.0 / DEG_PER_COL))
        self.top_m = world.backdrop.wall_height_m + CEILING_M
        self.rows = int(round(self.top_m / DZ_M))
        wall = paint_room(world.backdrop, self.cols, self.rows, world.seed)
        mirror = mirror_image(wall, world.gloss, far_m) if self.reflective else np.zeros_like(wall)
        both = np.vstack([wall, mirror])
        pad = self.cols // 2
        self.pad = pad
        self.panorama = np.ascontiguousarray(np.hstack([both[:, -pad:], both, both[:, :pad]]))
        w, h = intrinsics.width, intrinsics.height
        self._u = np.linspace(0, w - 1, w // COARSE + 1)
        self._v = np.linspace(0, h - 1, h // COARSE + 1)
        self._half = (max(1, w // 2), max(1, h // 2))

    def environment(self, view: View) -> np.ndarray:
        """The room seen from ``view``: the wall above the floor's far line, its mirror image below."""
        k = self.k
        uu, vv = np.meshgrid(self._u, self._v)
        rays = np.stack([(uu - k.cx) / k.f, (vv - k.cy) / k.f, np.ones_like(uu)], axis=-1) @ view.rotation
        yaw = math.atan2(view.rotation[2, 1], view.rotation[2, 0])
        bearing = np.arctan2(rays[..., 1], rays[..., 0])
        rel = (bearing - yaw + math.pi) % (2 * math.pi) - math.pi
        base = (yaw % (2 * math.pi)) / math.radians(DEG_PER_COL)
        col = self.pad + base + rel / math.radians(DEG_PER_COL)
        elevation = np.arctan2(rays[..., 2], np.hypot(rays[..., 0], rays[..., 1]))
        z = view.centre[2] + self.far_m * np.tan(np.clip(elevation, -1.45, 1.45))
        row = np.clip((self.top_m - z) / DZ_M, 0, 2 * self.rows - 1)
        half = self._half
        map_x = cv2.resize(col.astype(np.float32), half, interpolation=cv2.INTER_LINEAR)
        map_y = cv2.resize(row.astype(np.float32), half, interpolation=cv2.INTER_LINEAR)
        if self.reflective:
            env = cv2.remap(self.panorama, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        else:
            env = self._wall_only(map_x, map_y, z)
        if self.reflective:
            cos_i = np.sin(np.clip(-elevation, 0.0, None))
            fresnel = FRESNEL_R0 + (1.0 - FRESNEL_R0) * (1.0 - cos_i) ** 5
            weight = np.where(z >= 0, 1.0, fresnel)
            weight = cv2.resize((255.0 * weight).astype(np.float32), half, interpolation=cv2.INTER_LINEAR)
            weight = cv2.cvtColor(np.clip(weight, 0, 255).astype(np.uint8), cv2.COLOR_GRAY2BGR)
            cv2.multiply(env, weight, dst=env, scale=1.0 / 255.0)
        return cv2.resize(env, (k.width, k.height), interpolation=cv2.INTER_LINEAR)


    def _wall_only(self, map_x: np.ndarray, map_y: np.ndarray, z: np.ndarray) -> np.ndarray:
        """The lookup for a matte floor: only the rows that can show the wall (the floor covers the rest,
        so they stay black), which is the top of the frame for a camera pitched down."""
        env = np.zeros((*map_x.shape, 3), dtype=np.uint8)
        seen = np.flatnonzero((z >= -0.05).any(axis=1))
        if not len(seen):
            return env
        rows = min(map_x.shape[0], int(math.ceil((seen.max() + 1) * COARSE / 2)) + 2)
        cv2.remap(self.panorama, map_x[:rows], map_y[:rows], cv2.INTER_LINEAR, dst=env[:rows],
                  borderMode=cv2.BORDER_REPLICATE)
        return env


def paint_room(spec: BackdropSpec, cols: int, rows: int, seed: int) -> np.ndarray:
    """The wall's panorama (rows from the ceiling down to the floor line), uint8 BGR."""
    wall_rows = int(round(spec.wall_height_m / DZ_M))
    top = np.asarray(spec.wall_top or spec.wall, dtype=np.float32)
    bottom = np.asarray(spec.wall, dtype=np.float32)
    t = np.linspace(1.0, 0.0, wall_rows, dtype=np.float32)[:, None, None]
    image = np.empty((rows, cols, 3), dtype=np.float32)
    ceiling_rows = rows - wall_rows
    image[:ceiling_rows] = np.asarray(spec.ceiling, dtype=np.float32)
    image[ceiling_rows:] = top * t + bottom * (1.0 - t)
    image += (18.0 * (value_noise(0, 0, cols, rows, 60, seed + 101) - 0.5))[..., None]
    if spec.baseboard is not None:
        board = int(round(spec.baseboard_m / DZ_M))
        image[rows - board:] = spec.baseboard
        image[rows - board] *= 0.8
    rng = np.random.default_rng(seed + 103)
    order = sorted(spec.items, key=lambda item: ("window", "curtain", "door", "box").index(item.kind))
    for item in order:
        for _ in range(item.count):
            _paint_item(image, item, rng, rows, cols, seed)
    return np.clip(image, 0, 255).astype(np.uint8)


def _paint_item(image: np.ndarray, item: ItemSpec, rng: np.random.Generator, rows: int, cols: int,
                seed: int) -> None:
    width = int(round(rng.uniform(*item.width_deg) / DEG_PER_COL))
    start = int(rng.integers(0, cols))
    bottom = rng.uniform(*item.bottom_m)
    top = max(bottom + 0.05, rng.uniform(*item.top_m))
    r0 = int(np.clip(rows - top / DZ_M, 0, rows - 1))
    r1 = int(np.clip(rows - bottom / DZ_M, r0 + 1, rows))
    idx = np.arange(start, start + max(width, 2)) % cols
    h = r1 - r0
    colour = np.asarray(item.colour, dtype=np.float32)
    patch = np.broadcast_to(colour, (h, len(idx), 3)).copy()
    x = np.linspace(0.0, 1.0, len(idx), dtype=np.float32)[None, :]
    y = np.linspace(0.0, 1.0, h, dtype=np.float32)[:, None]
    if item.kind == "box":
        shade = 0.85 + 0.3 * (1.0 - y) ** 2 + 0.12 * (value_noise(start, r0, len(idx), h, 12, seed + 107) - 0.5)
        drawers = (np.mod(y * rng.integers(1, 4), 1.0) < 0.04).astype(np.float32)
        patch *= (shade * (1.0 - 0.35 * drawers))[..., None]
        patch[: max(1, h // 30)] *= 1.25
    elif item.kind == "window":
        edge = np.minimum(np.minimum(x, 1 - x) * len(idx), np.minimum(y, 1 - y) * h)
        frame = (edge < 3) | (np.abs(x - 0.5) * len(idx) < 1.5)
        patch *= (1.0 - 0.06 * y)[..., None]
        patch[frame] = 0.55 * colour
    elif item.kind == "curtain":
        folds = 0.75 + 0.25 * np.cos(2 * math.pi * x * len(idx) / rng.uniform(5, 9))
        patch *= np.broadcast_to(folds, (h, len(idx)))[..., None]
    else:
        frame = np.minimum(np.minimum(x, 1 - x) * len(idx), np.minimum(y, 1 - y) * h) < 3
        patch[frame] *= 0.75
    image[r0:r1, idx] = patch


def mirror_image(wall: np.ndarray, gloss: GlossSpec, far_m: float) -> np.ndarray:
    """The wall seen in the floor: upside down, blurred by the finish, times the gloss's strength."""
    flipped = wall[::-1].astype(np.float32)
    sigma_rows = gloss.blur_m / DZ_M
    sigma_cols = math.degrees(gloss.blur_m / far_m) / DEG_PER_COL
    if sigma_rows > 0.3 or sigma_cols > 0.3:
        flipped = cv2.GaussianBlur(flipped, (0, 0), sigmaX=max(sigma_cols, 0.3), sigmaY=max(sigma_rows * gloss.streak,
                                                                                             0.3))
    return np.clip(flipped * gloss.reflect * REFLECT_GAIN, 0, 255).astype(np.uint8)


def make_backdrop(world: WorldSpec, intrinsics: Intrinsics, far_m: float, wall_brightness: float,
                  rng: np.random.Generator) -> FlatBackdrop | RoomBackdrop:
    if world.backdrop.kind == "flat":
        return FlatBackdrop(intrinsics, wall_brightness, rng)
    return RoomBackdrop(world, intrinsics, far_m)
