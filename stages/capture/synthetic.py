"""The built-in synthetic road: a forward camera view with a known true lane centre in every frame.

It lets the whole pipeline run and be scored without a camera. Frame `i` is a pure function of
(seed, fps, i), so runs are reproducible and a test can ask for any frame. The road's motion is stated in
seconds (its periods below are frames at 30 fps): a camera at another rate sees the same road at other
instants, as a real one would, and a tracker that keeps time is judged on the same motion at every rate.

Geometry, in image pixels with y down (horizon row `yh`, truth row `yt`, `D = H - yh`):

    centre(y) = c(i) + s(i) * (y - yt) + C(i) * (u(y)**2 - u(yt)**2),   u(y) = (H - y) / D
    left(y)   = centre(y) - K * (y - yh)
    right(y)  = centre(y) + K * (y - yh)

- `c(i)`, the lane centre at the truth row, is a slow sinusoid (period ~8 s at 30 fps, amplitude 0.32 of
  the width) plus a small faster one, so it sweeps beyond 0.2..0.8 of the width, i.e. beyond 20..80 of the
  1..99 serial value, within any ~250 frames. It starts at the image centre.
- `K = 1.33` sets the lines' angle near +-37 degrees, the middle of the paper's Hough bands.
- `s(i)`, the drift of the centre line, leans against `c(i)` (as when the car is offset one way and yawed
  the other) so the outer line stays on screen at the sweep extremes; with the curvature term it keeps
  both lines within about 32..44 degrees in the lower half.
- `C(i)`, the curvature, bends both lines near the horizon by at most ~10 px (at 480 rows). It is zero at
  the truth row, so the truth is exactly `c(i)`, and a straight fit over the lower half misses it there by
  under a pixel at 320x240.

Rendering is a copy of a precomputed background, one anti-aliased `fillPoly` and two saturating adds of a
window into a precomputed noise field: about a millisecond a frame at 640x480.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import cv2
import numpy as np

from .source import FrameSource, SourceFrame

log = logging.getLogger(__name__)

HALF_WIDTH_SLOPE = 1.33  # K: dx/dy of each line relative to the centre line; atan(1/K) ~ 37 degrees
SWEEP_AMPLITUDE = 0.32  # main sweep of the lane centre, as a fraction of the width
SWEEP_PERIOD_FRAMES = 240.0  # 8 s at 30 fps
MOTION_REFERENCE_FPS = 30.0  # the rate the periods here are counted at
WOBBLE_AMPLITUDE = 0.012  # the faster secondary term; the sweep extremes stay >= 0.308
DRIFT_GAIN = 0.45  # s = -DRIFT_GAIN * (c - 0.5) + drift wobble
DRIFT_WOBBLE = 0.04
CURVATURE_PX_AT_480 = 10.0  # largest bend near the horizon, in pixels at 480 rows
LINE_WIDTH_BOTTOM_PX = 9.0  # at the bottom row of a 480-row frame
LINE_WIDTH_FAR_PX = 1.5  # near the horizon
NOISE_PAD = 64  # per-frame noise is a window into a field this much larger than the frame
_SHIFT = 4  # fillPoly fixed-point bits: sub-pixel vertices, so the truth is exact


@dataclass(frozen=True)
class RoadGeometry:
    """The road at one frame, in pixels; `lines_at(y)` gives the drawn lane-line centres."""

    width: int
    height: int
    horizon_y: float
    truth_y: float
    centre_px: float
    drift: float
    curvature_px: float

    def centre_at(self, y: np.ndarray | float) -> np.ndarray | float:
        """The lane's centre line x at row(s) y."""
        depth = self.height - self.horizon_y
        u = (self.height - np.asarray(y, dtype=np.float64)) / depth
        u_t = (self.height - self.truth_y) / depth
        return self.centre_px + self.drift * (y - self.truth_y) + self.curvature_px * (u * u - u_t * u_t)

    def lines_at(self, y: np.ndarray | float) -> tuple[np.ndarray | float, np.ndarray | float]:
        """(left, right) line centre x at row(s) y; both meet at the vanishing point on the horizon."""
        centre = self.centre_at(y)
        half = HALF_WIDTH_SLOPE * (np.asarray(y, dtype=np.float64) - self.horizon_y)
        return centre - half, centre + half


class SyntheticRoad(FrameSource):
    """A deterministic synthetic road; infinite unless `n_frames` is given (then `loop` restarts it)."""

    def __init__(
        self,
        seed: int = 0,
        width: int = 640,
        height: int = 480,
        *,
        fps: float | None = None,
        horizon_fraction: float = 0.46,
        truth_row_fraction: float = 0.5,
        noise_sigma: float = 4.0,
        n_frames: int | None = None,
        loop: bool = False,
    ) -> None:
        if width < 32 or height < 32:
            raise ValueError(f"synthetic road needs at least 32x32 pixels, got {width}x{height}")
        if not 0.1 <= horizon_fraction < truth_row_fraction < 0.95:
            raise ValueError("synthetic road needs 0.1 <= horizon_fraction < truth_row_fraction < 0.95")
        self.seed = int(seed)
        self.width = int(width)
        self.height = int(height)
        self.nominal_fps = float(fps) if fps else 30.0
        self.truth_row_fraction = float(truth_row_fraction)
        self.horizon_y = horizon_fraction * height
        self.truth_y = truth_row_fraction * height
        self.n_frames = n_frames
        self.loop = loop
        self.description = f"synthetic road seed {self.seed} ({width}x{height})"
        self._index = 0
        self._closed = False

        rng = np.random.default_rng(self.seed)
        self._sweep_sign = 1.0 if rng.random() < 0.5 else -1.0
        self._wobble_period = rng.uniform(70.0, 110.0)
        self._wobble_sign = 1.0 if rng.random() < 0.5 else -1.0
        self._drift_period = rng.uniform(130.0, 190.0)
        self._drift_phase = rng.uniform(0.0, 2 * math.pi)
        self._curve_period = rng.uniform(280.0, 420.0)
        self._curve_phase = rng.uniform(0.0, 2 * math.pi)
        shade = int(rng.integers(225, 250))
        self._line_color = (shade, shade, min(255, shade + int(rng.integers(0, 6))))
        self._background = self._make_background(rng)
        self._noise_pos, self._noise_neg = self._make_noise(rng, noise_sigma)
        rows = np.linspace(self.horizon_y + 1.0, self.height + 8.0, 40)
        self._poly_rows = rows
        self._poly_half_width = 0.5 * self._line_width(rows)

    def _line_width(self, y: np.ndarray) -> np.ndarray:
        """Perspective line width: thick at the bottom, thin toward the horizon."""
        t = np.clip((y - self.horizon_y) / (self.height - self.horizon_y), 0.0, None)
        return (LINE_WIDTH_FAR_PX + (LINE_WIDTH_BOTTOM_PX - LINE_WIDTH_FAR_PX) * t) * (self.height / 480.0)

    def _make_background(self, rng: np.random.Generator) -> np.ndarray:
        """Grey textured ground below the horizon, a darker varied backdrop above it, computed once."""
        w, h = self.width, self.height
        hy = int(round(self.horizon_y))
        ys = np.arange(h, dtype=np.float32)[:, None]
        blotch = cv2.resize(rng.normal(0.0, 1.0, (7, 9)).astype(np.float32), (w, h),
                            interpolation=cv2.INTER_CUBIC)
        grain = cv2.GaussianBlur(rng.normal(0.0, 1.0, (h, w)).astype(np.float32), (0, 0), 0.8)
        base = float(rng.uniform(100.0, 120.0))
        ground = base + 15.0 * (ys - hy) / max(1, h - hy) + 8.0 * blotch + 5.0 * grain
        stripes = cv2.resize(rng.normal(0.0, 1.0, (1, 24)).astype(np.float32), (w, h),
                             interpolation=cv2.INTER_LINEAR)
        sky = 55.0 + 20.0 * ys / max(1, hy) + 14.0 * stripes + 6.0 * blotch
        gray = np.where(ys >= hy, ground, sky)
        tint = np.array([1.04, 1.0, 0.96], dtype=np.float32)  # BGR: a slightly cool grey
        image = np.clip(gray[:, :, None] * tint[None, None, :], 0, 255).astype(np.uint8)
        return np.ascontiguousarray(image)

    def _make_noise(
        self, rng: np.random.Generator, sigma: float
    ) -> tuple[np.ndarray | None, np.ndarray | None]:
        """A field of signed sensor noise split into the parts to add and to subtract (uint8 saturating)."""
        if sigma <= 0:
            return None, None
        shape = (self.height + NOISE_PAD, self.width + NOISE_PAD, 3)
        noise = rng.normal(0.0, sigma, shape).astype(np.float32)
        pos = np.clip(noise, 0, 255).astype(np.uint8)
        neg = np.clip(-noise, 0, 255).astype(np.uint8)
        return pos, neg

    def geometry(self, index: int) -> RoadGeometry:
        """The road at frame `index` (for the simulator and for debugging; tests measure the image)."""
        i = float(index) * MOTION_REFERENCE_FPS / self.nominal_fps
        offset = (self._sweep_sign * SWEEP_AMPLITUDE * math.sin(2 * math.pi * i / SWEEP_PERIOD_FRAMES)
                  + self._wobble_sign * WOBBLE_AMPLITUDE * math.sin(2 * math.pi * i / self._wobble_period))
        drift = (-DRIFT_GAIN * offset
                 + DRIFT_WOBBLE * math.sin(2 * math.pi * i / self._drift_period + self._drift_phase))
        curvature = (CURVATURE_PX_AT_480 * self.height / 480.0
                     * math.sin(2 * math.pi * i / self._curve_period + self._curve_phase))
        return RoadGeometry(
            width=self.width,
            height=self.height,
            horizon_y=self.horizon_y,
            truth_y=self.truth_y,
            centre_px=(0.5 + offset) * self.width,
            drift=drift,
            curvature_px=curvature,
        )

    def truth_at(self, index: int) -> float:
        """The true lane centre at the truth row, as a fraction of the width, without rendering."""
        return self.geometry(index).centre_px / self.width

    def render(self, index: int) -> SourceFrame:
        """Frame `index`: the same pixels and truth every time for the same seed."""
        geo = self.geometry(index)
        rows = self._poly_rows
        half = self._poly_half_width
        left, right = geo.lines_at(rows)
        scale = float(1 << _SHIFT)
        polys = []
        for xs in (left, right):
            outline_x = np.concatenate([xs - half, (xs + half)[::-1]])
            outline_y = np.concatenate([rows, rows[::-1]])
            pts = np.stack([outline_x, outline_y], axis=1) * scale
            polys.append(np.round(pts).astype(np.int32))
        image = self._background.copy()
        cv2.fillPoly(image, polys, self._line_color, lineType=cv2.LINE_AA, shift=_SHIFT)
        if self._noise_pos is not None and self._noise_neg is not None:
            h, w = self.height, self.width
            mix = (index * 2654435761 + self.seed * 40503) & 0xFFFFFFFF
            dy, dx = mix % NOISE_PAD, (mix >> 8) % NOISE_PAD
            ey, ex = (mix >> 16) % NOISE_PAD, (mix >> 24) % NOISE_PAD
            cv2.add(image, self._noise_pos[dy:dy + h, dx:dx + w], dst=image)
            cv2.subtract(image, self._noise_neg[ey:ey + h, ex:ex + w], dst=image)
        return SourceFrame(
            image=image,
            truth_center=geo.centre_px / self.width,
            truth_row_fraction=self.truth_row_fraction,
            source_time_ns=None,
        )

    def read(self) -> SourceFrame | None:
        if self._closed:
            return None
        if self.n_frames is not None and self._index >= self.n_frames:
            if not self.loop or self.n_frames <= 0:
                return None
            self._index = 0
        frame = self.render(self._index)
        self._index += 1
        return frame

    def close(self) -> None:
        self._closed = True
