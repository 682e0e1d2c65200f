"""The simulated cameras: a pinhole model with optional radial distortion, its mounting on the car, and
the ground homography.

Pure geometry: numpy in, numpy out, no rendering, clock or bus. ``render.py`` uses the homography to
draw the floor; tests and the mounting check use the projections directly. A distorted camera
(``k1``, ``k2``, OpenCV's radial model, ``distortion.py``) projects to distorted pixels, so labels made
with ``View.project`` match the frames ``Lens.remap`` makes; its floor homography is the pinhole part
only, which is what the renderer draws with before the remap.

Frames. World: x east, y north, z up, metres, the floor at z = 0. Car: its centre (between the
wheels) at (x, y), heading ``psi`` from +x counter-clockwise. Camera: OpenCV's convention, x right,
y down, z along the optical axis. The camera sits on the car's centre line ``forward_m`` ahead of the
axle, ``height_m`` above the floor, pitched down by ``pitch_deg`` (and rolled by ``roll_deg``, which
bumps jolt).

Intrinsics. The OV5647 of the Pi Camera 1.3 has a 53.50 x 41.41 degree field of view at 640x480
(3.6 mm lens on a 3.76 x 2.74 mm sensor), square pixels: f = 320 / tan(26.75 deg) = 634 px, which gives
the vertical 2 * atan(240 / 634) = 41.5 degrees. Pixel centres are at integer coordinates, so the
principal point of a 640x480 frame is (319.5, 239.5); ``scaled`` gives the same camera at the
pipeline's 320x240 (an area resize by 2 maps pixel centre i to 2i + 0.5). Other cameras are data:
``sim/cameras/*.toml``, loaded by ``camerafile.py``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from .distortion import distort, undistort

SENSOR_WIDTH = 640
SENSOR_HEIGHT = 480
HFOV_DEG = 53.50


@dataclass(frozen=True)
class Intrinsics:
    """A camera: focal length (px, square pixels), principal point, image size and radial distortion."""

    f: float
    cx: float
    cy: float
    width: int
    height: int
    k1: float = 0.0
    k2: float = 0.0

    @classmethod
    def pi_camera_v1(cls, width: int = SENSOR_WIDTH, height: int = SENSOR_HEIGHT) -> Intrinsics:
        """The Pi Camera 1.3 at 640x480, or scaled to ``width`` x ``height`` (same field of view)."""
        base = cls(SENSOR_WIDTH / 2 / math.tan(math.radians(HFOV_DEG / 2)), (SENSOR_WIDTH - 1) / 2,
                   (SENSOR_HEIGHT - 1) / 2, SENSOR_WIDTH, SENSOR_HEIGHT)
        return base.scaled(width, height)

    @classmethod
    def from_hfov(cls, hfov_deg: float, width: int, height: int, k1: float = 0.0, k2: float = 0.0) -> Intrinsics:
        """A centred camera whose frame spans ``hfov_deg`` from its left edge to its right, through the lens."""
        if not 0 < hfov_deg < 180:
            raise ValueError(f"hfov_deg = {hfov_deg}: expected 0 < hfov_deg < 180")
        edge = distort(np.array([[math.tan(math.radians(hfov_deg / 2)), 0.0]]), k1, k2)[0, 0]
        if not math.isfinite(edge) or edge <= 0:
            raise ValueError(f"hfov_deg = {hfov_deg} lies beyond the valid field of k1 = {k1}, k2 = {k2}")
        return cls(float(width / 2 / edge), (width - 1) / 2, (height - 1) / 2, width, height, k1, k2)

    def scaled(self, width: int, height: int) -> Intrinsics:
        """This camera resized to ``width`` x ``height`` with an area resize (pixel centres kept).

        The distortion coefficients act on normalised coordinates, so they do not change.
        """
        sx, sy = width / self.width, height / self.height
        return Intrinsics(self.f * sx, (self.cx + 0.5) * sx - 0.5, (self.cy + 0.5) * sy - 0.5, width, height,
                          self.k1, self.k2)

    @property
    def distorted(self) -> bool:
        return self.k1 != 0.0 or self.k2 != 0.0

    def pinhole(self) -> Intrinsics:
        """The same camera without its distortion."""
        return replace(self, k1=0.0, k2=0.0)

    def normalised_to_pixels(self, xy: np.ndarray) -> np.ndarray:
        """Undistorted normalised coordinates (N, 2) to pixels, through the lens (NaN outside its field)."""
        return distort(xy, self.k1, self.k2) * self.f + [self.cx, self.cy]

    def pixels_to_normalised(self, uv: np.ndarray) -> np.ndarray:
        """Pixels (N, 2) to undistorted normalised coordinates (NaN where the lens has no ray)."""
        return undistort((np.asarray(uv, dtype=np.float64) - [self.cx, self.cy]) / self.f, self.k1, self.k2)

    @property
    def matrix(self) -> np.ndarray:
        return np.array([[self.f, 0.0, self.cx], [0.0, self.f, self.cy], [0.0, 0.0, 1.0]])

    @property
    def hfov_deg(self) -> float:
        """Field of view across the frame's width through the principal point (edge to edge)."""
        left, right = self.pixels_to_normalised(np.array([[-0.5, self.cy], [self.width - 0.5, self.cy]]))[:, 0]
        return math.degrees(math.atan(-left) + math.atan(right))

    @property
    def vfov_deg(self) -> float:
        if not self.distorted:
            return math.degrees(2 * math.atan(self.height / 2 / self.f))
        top, bottom = self.pixels_to_normalised(np.array([[self.cx, -0.5], [self.cx, self.height - 0.5]]))[:, 1]
        return math.degrees(math.atan(-top) + math.atan(bottom))


@dataclass(frozen=True)
class Mount:
    """Where the camera sits on the car (the defaults are checked by ``mounting.py`` and tests/sim).

    Height 0.22 m and pitch 14 degrees down put the tape lines of a 50 cm lane at -39.5 and +39.5
    degrees in the lower half of a 320x240 frame, in the middle of the paper's Hough bands, each in
    view over 50 of the ROI's 120 rows; the ROI's top row looks 0.88 m ahead.
    """

    height_m: float = 0.22
    pitch_deg: float = 14.0
    roll_deg: float = 0.0
    forward_m: float = 0.0
    """Camera ahead of the axle; the paper mounts it "precisely at the center of the prototype"."""

    def jolted(self, d_pitch_deg: float, d_roll_deg: float, d_height_m: float = 0.0) -> Mount:
        return replace(self, pitch_deg=self.pitch_deg + d_pitch_deg, roll_deg=self.roll_deg + d_roll_deg,
                       height_m=self.height_m + d_height_m)

    @property
    def lookahead_m(self) -> float:
        """Floor distance (from the camera) seen on the optical axis, the ROI's top row in the paper."""
        return self.height_m / math.tan(math.radians(self.pitch_deg)) if self.pitch_deg > 0 else math.inf


@dataclass(frozen=True)
class Pose:
    """The car on the floor: centre (m) and heading (rad, from +x counter-clockwise)."""

    x: float
    y: float
    psi: float


def camera_rotation(psi: float, mount: Mount) -> np.ndarray:
    """Rows are the camera's x (right), y (down), z (optical axis) in world coordinates."""
    forward = np.array([math.cos(psi), math.sin(psi), 0.0])
    up = np.array([0.0, 0.0, 1.0])
    pitch = math.radians(mount.pitch_deg)
    z_c = math.cos(pitch) * forward - math.sin(pitch) * up
    y_c = -math.sin(pitch) * forward - math.cos(pitch) * up
    x_c = np.cross(y_c, z_c)
    roll = math.radians(mount.roll_deg)
    if roll:
        x_c, y_c = math.cos(roll) * x_c + math.sin(roll) * y_c, -math.sin(roll) * x_c + math.cos(roll) * y_c
    return np.stack([x_c, y_c, z_c])


def camera_centre(pose: Pose, mount: Mount) -> np.ndarray:
    return np.array([pose.x + mount.forward_m * math.cos(pose.psi), pose.y + mount.forward_m * math.sin(pose.psi),
                     mount.height_m])


@dataclass(frozen=True)
class View:
    """One camera pose: projects floor points to pixels and back."""

    intrinsics: Intrinsics
    rotation: np.ndarray
    centre: np.ndarray

    @classmethod
    def of(cls, pose: Pose, mount: Mount, intrinsics: Intrinsics) -> View:
        return cls(intrinsics, camera_rotation(pose.psi, mount), camera_centre(pose, mount))

    def floor_homography(self) -> np.ndarray:
        """3x3 H with pixel ~ H @ (x, y, 1) for floor points (x, y, 0): the pinhole part of the camera.

        Exact for an undistorted camera; for a distorted one, render with the View of
        ``Lens.render_intrinsics()`` and ``Lens.remap`` the image.
        """
        r = self.rotation
        t = -r @ self.centre
        return self.intrinsics.matrix @ np.column_stack([r[:, 0], r[:, 1], t])

    def project(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pixels (N, 2) of world points (N, 3), through the lens, and their depth along the optical axis (N,).

        Points beyond a distorted lens's valid field (see ``distortion.py``) get NaN pixels.
        """
        cam = (np.asarray(points, dtype=np.float64) - self.centre) @ self.rotation.T
        depth = cam[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            normalised = cam[:, :2] / depth[:, None]
            if self.intrinsics.distorted:
                normalised = np.where(depth[:, None] > 0, normalised, np.nan)
            uv = self.intrinsics.normalised_to_pixels(normalised)
        return uv, depth

    def project_floor(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        return self.project(np.column_stack([xy, np.zeros(len(xy))]))

    def pixel_to_floor(self, uv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Floor points (N, 2) seen at pixels (N, 2), and whether each ray meets the floor ahead.

        The lens's distortion is undone first; a pixel the lens has no ray for does not hit.
        """
        uv = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
        rays_cam = np.column_stack([self.intrinsics.pixels_to_normalised(uv), np.ones(len(uv))])
        rays = rays_cam @ self.rotation
        with np.errstate(divide="ignore", invalid="ignore"):
            scale = -self.centre[2] / rays[:, 2]
        hits = rays[:, 2] < 0
        points = self.centre[:2] + rays[:, :2] * scale[:, None]
        return points, hits

    def floor_line_at_distance(self, distance_m: float) -> tuple[np.ndarray, np.ndarray]:
        """Two far-apart floor points on the line ``distance_m`` ahead of the camera, across its view."""
        forward = self.rotation[2, :2]
        forward = forward / np.linalg.norm(forward)
        side = np.array([-forward[1], forward[0]])
        base = self.centre[:2] + forward * distance_m
        span = 4.0 * distance_m + 1.0
        return base - side * span, base + side * span
