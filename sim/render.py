"""The camera image: the scene of a world through the camera's floor homography, then the camera's flaws.

The scene (``Renderer.scene``, BGR): one ``cv2.warpPerspective`` from a crop of the floor texture
draws the floor up to ``FAR_M`` ahead; above that line the world's backdrop (``backdrop.py``: the
studio's plain wall, or a room with furniture and windows); a glossy floor adds the room's mirror
image and the highlights of the ceiling lights (``specular.py``) and the tracks' glare hazards. Then
the camera's flaws (``Renderer.camera_flaws``, one method so a camera model can replace it):
auto-exposure gain, vignetting, optical blur and motion blur (bumps), and sensor noise. The studio
world takes about 3-4 ms a frame at 640x480 on one core; the others are measured in sim/README.md.

Pure: a pose, a mount and a frame index in, a BGR image out. Noise is a window into precomputed
noise fields chosen by the frame index and seed, so a frame renders the same every time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from .backdrop import make_backdrop
from .camera import Intrinsics, Mount, Pose, View
from .specular import Highlights
from .texture import MIP_LEVELS, RES_M, FloorTexture
from .worldspec import WorldSpec

FAR_M = 4.0
"""How far ahead the floor is drawn; the ROI's top row looks about 1 m ahead."""
NOISE_PAD = 64


@dataclass(frozen=True)
class CameraLook:
    """The camera's flaws. Defaults: a little blur, mild vignetting, sensor noise of about 3 grey levels."""

    noise_sigma: float = 3.0
    blur_sigma_px: float = 0.9
    vignette: float = 0.22
    exposure_time_s: float = 1.0 / 60.0
    wall_brightness: float = 70.0


@dataclass(frozen=True)
class GlareSpot:
    """A ceiling light (world x, y, height) and how its reflection in the floor looks."""

    x: float
    y: float
    height_m: float
    strength: float
    radius_px: float


class Renderer:
    """Renders camera frames of one floor texture in one world; keeps its precomputed fields between frames.

    Two steps, kept apart so that a camera model can replace the second: ``scene`` (what reaches the
    lens: floor, tape, backdrop, reflections, in colour) and ``camera_flaws`` (exposure, vignetting,
    blur, motion blur, sensor noise).
    """

    def __init__(self, texture: FloorTexture, intrinsics: Intrinsics, look: CameraLook, seed: int = 0,
                 world: WorldSpec | None = None) -> None:
        self.texture = texture
        self.k = intrinsics
        self.look = look
        self.seed = seed
        self.world = world if world is not None else texture.world
        w, h = intrinsics.width, intrinsics.height
        rng = np.random.default_rng(seed + 7919)
        self.backdrop = make_backdrop(self.world, intrinsics, FAR_M, look.wall_brightness, rng)
        self.highlights = Highlights(self.world, intrinsics)
        yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
        r2 = ((xx - intrinsics.cx) ** 2 + (yy - intrinsics.cy) ** 2) / (intrinsics.cx ** 2 + intrinsics.cy ** 2)
        self._vignette = _Field(np.clip(255.0 * (1.0 - look.vignette * r2), 0, 255).astype(np.uint8))
        if look.noise_sigma > 0:
            noise = rng.normal(0.0, look.noise_sigma, (h + NOISE_PAD, w + NOISE_PAD)).astype(np.float32)
            self._noise_pos = _Field(np.clip(noise, 0, 255).astype(np.uint8))
            self._noise_neg = _Field(np.clip(-noise, 0, 255).astype(np.uint8))
        self._mask = np.zeros((h, w), dtype=np.uint8)
        self._floor_mask = np.zeros((h, w), dtype=np.uint8)
        size = 129
        g = cv2.getGaussianKernel(size, size / 6.0)
        blob = g @ g.T
        self._blob = (blob / blob.max()).astype(np.float32)

    def floor_region(self, view: View) -> tuple[float, float, float, float]:
        """A world rectangle holding all the floor the camera sees up to FAR_M."""
        c = view.centre[:2]
        fwd = view.rotation[2, :2] / np.linalg.norm(view.rotation[2, :2])
        side = np.array([-fwd[1], fwd[0]])
        half = max(0.6, min(0.5 * self.k.width / self.k.f, 3.0)) * FAR_M + 0.3
        pts = np.array([c - 0.3 * fwd - 0.4 * side, c - 0.3 * fwd + 0.4 * side,
                        c + FAR_M * fwd - half * side, c + FAR_M * fwd + half * side])
        return float(pts[:, 0].min()), float(pts[:, 1].min()), float(pts[:, 0].max()), float(pts[:, 1].max())

    def floor(self, view: View) -> np.ndarray:
        """The floor and backdrop as the lens sees them, before the lights' reflections and the camera's
        flaws: BGR, or grey for the studio world (nothing in it has a colour)."""
        w, h = self.k.width, self.k.height
        region = self.floor_region(view)
        if not self.texture.mips:
            crop, to_world = self.texture.region_stored(*region)
            m = view.floor_homography() @ to_world
            image = cv2.warpPerspective(crop, m, (w, h), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        else:
            image = np.empty((h, w, 3), dtype=np.uint8)
            for level, r0, r1 in self._mip_bands(view):
                crop, to_world = self.texture.region_level(level, *region)
                m = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, -r0], [0.0, 0.0, 1.0]]) @ view.floor_homography() @ to_world
                cv2.warpPerspective(crop, m, (w, r1 - r0), dst=image[r0:r1], flags=cv2.INTER_LINEAR,
                                    borderMode=cv2.BORDER_REPLICATE)
        env = self.backdrop.environment(view)
        if image.ndim == 3 and env.ndim == 2:
            env = cv2.cvtColor(env, cv2.COLOR_GRAY2BGR)
        self._mask[:] = 0
        a, b = view.floor_line_at_distance(FAR_M)
        uv, depth = view.project_floor(np.array([a, b]))
        if np.all(depth > 0):
            (xa, ya), (xb, yb) = uv
            slope = (yb - ya) / (xb - xa) if xb != xa else 0.0
            left_y = ya + slope * (0 - xa)
            right_y = ya + slope * (w - 1 - xa)
            poly = np.array([[0, -1], [w, -1], [w, right_y], [0, left_y]], dtype=np.float64)
            cv2.fillPoly(self._mask, [np.round(poly * 16).astype(np.int32)], 255, lineType=cv2.LINE_8, shift=4)
        else:
            self._mask[:] = 255
        cv2.bitwise_not(self._mask, dst=self._floor_mask)
        if self.backdrop.reflective:
            cv2.add(image, env, dst=image)
        cv2.copyTo(env, self._mask, image)
        return image

    def _mip_bands(self, view: View) -> list[tuple[int, int, int]]:
        """(level, first row, end row) of the floor drawn from each mip level: level L where a pixel's
        footprint on the floor (the geometric mean along and across the view, d^1.5 / (f sqrt(h)))
        reaches 2^L texels, at distance d_L = (2^L RES f sqrt(h))^(2/3) ahead."""
        h = self.k.height
        forward = view.rotation[2, :2] / np.linalg.norm(view.rotation[2, :2])
        height = max(float(view.centre[2]), 0.01)
        edges = [h]
        for level in range(1, MIP_LEVELS):
            d = ((1 << level) * RES_M * self.k.f * math.sqrt(height)) ** (2.0 / 3.0)
            uv, depth = view.project_floor(view.centre[:2] + forward * d)
            row = int(np.clip(math.floor(uv[0, 1]), 0, edges[-1])) if depth[0] > 0 else 0
            edges.append(row)
        edges.append(0)
        return [(level, edges[level + 1], edges[level]) for level in range(MIP_LEVELS)
                if edges[level] > edges[level + 1]]

    def scene(self, view: View, glare: tuple[GlareSpot, ...] = ()) -> np.ndarray:
        """What reaches the lens from ``view``: floor, backdrop, and the lights mirrored in the floor (BGR)."""
        image = self.floor(view)
        if self.highlights:
            if image.ndim == 2:
                image = cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
            self.highlights.add(image, view, self._floor_mask)
        for spot in glare:
            self._add_glare(image, view, spot)
        return image

    def camera_flaws(self, image: np.ndarray, index: int, *, exposure: float = 1.0,
                     motion_blur_px: float = 0.0) -> np.ndarray:
        """The camera's own flaws on a scene image (BGR, or grey), in place where it can: exposure gain,
        vignetting, optical blur, motion blur, and sensor noise chosen by the frame ``index`` and the
        seed (the same in every channel). Returns BGR."""
        if exposure != 1.0:
            image = cv2.convertScaleAbs(image, alpha=exposure)
        channels = 1 if image.ndim == 2 else 3
        cv2.multiply(image, self._vignette.of(channels), dst=image, scale=1.0 / 255.0)
        if self.look.blur_sigma_px > 0:
            image = cv2.GaussianBlur(image, (0, 0), self.look.blur_sigma_px)
        n = int(round(motion_blur_px))
        if n >= 2:
            image = cv2.blur(image, (1, n))
        if self.look.noise_sigma > 0:
            h, w = image.shape[:2]
            mix = (index * 2654435761 + self.seed * 40503) & 0xFFFFFFFF
            dy, dx = mix % NOISE_PAD, (mix >> 8) % NOISE_PAD
            ey, ex = (mix >> 16) % NOISE_PAD, (mix >> 24) % NOISE_PAD
            cv2.add(image, self._noise_pos.of(channels)[dy:dy + h, dx:dx + w], dst=image)
            cv2.subtract(image, self._noise_neg.of(channels)[ey:ey + h, ex:ex + w], dst=image)
        return image if channels == 3 else cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)

    def render(self, pose: Pose, mount: Mount, index: int, *, exposure: float = 1.0, motion_blur_px: float = 0.0,
               glare: tuple[GlareSpot, ...] = ()) -> np.ndarray:
        """Frame ``index`` from ``pose`` with the camera on ``mount``: a BGR uint8 image."""
        view = View.of(pose, mount, self.k)
        return self.camera_flaws(self.scene(view, glare), index, exposure=exposure, motion_blur_px=motion_blur_px)

    def _add_glare(self, image: np.ndarray, view: View, spot: GlareSpot) -> None:
        """The light's mirror image below the floor, seen through the floor: a soft saturating blob."""
        uv, depth = view.project(np.array([[spot.x, spot.y, -spot.height_m]]))
        if depth[0] <= 0.1:
            return
        u, v = uv[0]
        r = spot.radius_px
        h, w = image.shape[:2]
        if not (-r < u < w + r and -r < v < h + r):
            return
        size = max(3, int(2 * r) | 1)
        blob = cv2.resize(self._blob, (size, size), interpolation=cv2.INTER_LINEAR) * spot.strength
        x0, y0 = int(round(u)) - size // 2, int(round(v)) - size // 2
        xa, ya, xb, yb = max(0, x0), max(0, y0), min(w, x0 + size), min(h, y0 + size)
        if xa >= xb or ya >= yb:
            return
        patch = blob[ya - y0:yb - y0, xa - x0:xb - x0]
        if image.ndim == 3:
            patch = patch[..., None]
        region = image[ya:yb, xa:xb]
        np.copyto(region, np.clip(region.astype(np.float32) + patch, 0, 255).astype(np.uint8))


def motion_blur_px(pitch_rate_dps: float, intrinsics: Intrinsics, exposure_time_s: float) -> float:
    """Vertical smear of a pitch rate (degrees/s) during one exposure, in pixels."""
    return abs(math.radians(pitch_rate_dps)) * intrinsics.f * exposure_time_s


class _Field:
    """A one-channel field (vignetting, noise) and, made when first asked for, its three-channel copy."""

    def __init__(self, grey: np.ndarray) -> None:
        self.grey = grey
        self._bgr: np.ndarray | None = None

    def of(self, channels: int) -> np.ndarray:
        if channels == 1:
            return self.grey
        if self._bgr is None:
            self._bgr = cv2.cvtColor(self.grey, cv2.COLOR_GRAY2BGR)
        return self._bgr
