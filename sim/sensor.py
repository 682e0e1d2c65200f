"""The camera's sensor and image pipeline: what happens to the light between the lens and the JPEG.

Pure: ``Sensor.process(image, state, index, t_s, motion)`` takes the scene as the lens forms it (BGR
uint8) and the sensor's state, and returns the frame and the next state; the same inputs give the same
frame. In the order a camera does it:

1. vignetting (the lens's fall-off towards the corners) and optical blur;
2. motion blur during the exposure: vertical from the pitch rate (bumps), horizontal from the yaw rate
   (turning), as long as the rate times the focal length times the exposure time. A box filter: when
   both rates smear, the box is their rectangle rather than its diagonal (a line kernel costs 10-20 ms
   a frame; one rate dominates in practice: bumps pitch, turns yaw);
3. auto exposure and auto white balance: the gains applied to this frame were set from the frames
   before it. Each frame is metered (its mean brightness, and its grey-world colour: the per-channel
   means, divided by the gain it was taken with), and the gains follow the metered targets with a
   first-order lag (``ae_time_s``, ``awb_time_s``), one frame late, as a real camera's control loop
   does. A brightness step is therefore seen at full strength, then corrected: 63 % of the way after
   one time constant. The first frame (a state without a time) starts the loops settled on it;
4. sensor noise, per pixel and channel: shot noise whose variance grows with the signal, and read
   noise, both amplified by the gain; a window into a precomputed unit-noise field chosen by the
   frame index and seed;
5. JPEG compression at ``jpeg_quality`` (``cv2.imencode``, then decoded).

About 3.5 ms a frame at 640x480 for pi-v1's effects and 6-8 ms for wide-low's (JPEG alone is 2-3),
on one core of a loaded machine (sim/README.md, "Camera models").
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

NOISE_PAD = 64
UNIT_SCALE = 256
"""The unit noise field is stored as int16 in 1/256 of a standard deviation."""
SIGMA_SCALE = 8
"""Noise standard deviations are looked up as uint8 in 1/8 of a grey level (so at most 31.9 levels)."""
LUMA_BGR = (0.114, 0.587, 0.299)


@dataclass(frozen=True)
class SensorParams:
    """Every knob of the sensor, as the ``[sensor]`` table of a camera file gives them."""

    exposure_time_s: float = 1.0 / 60.0
    vignette: float = 0.22
    """Brightness lost at the frame's corners (0: none); falls off with the squared radius."""
    blur_sigma_px: float = 0.9
    read_noise: float = 3.0
    """Standard deviation in grey levels at gain 1, whatever the signal."""
    shot_noise: float = 0.0
    """Standard deviation in grey levels of a full-scale (255) signal at gain 1; its variance grows
    linearly with the signal."""
    auto_exposure: bool = True
    ae_time_s: float = 0.5
    ae_target: float = 110.0
    """Mean grey level the auto exposure drives the frame to."""
    ae_min_gain: float = 0.25
    ae_max_gain: float = 4.0
    auto_white_balance: bool = False
    awb_time_s: float = 1.5
    awb_strength: float = 1.0
    """1: a full grey-world correction; less leaves part of a colour cast (a warm room stays warm)."""
    jpeg_quality: int = 0
    """1-100; 0: no compression."""


@dataclass(frozen=True)
class SensorState:
    """The control loops' memory between frames: the gain and white balance the last frame was taken
    with, and the targets it metered."""

    gain: float = 1.0
    wb: tuple[float, float, float] = (1.0, 1.0, 1.0)
    target_gain: float = 1.0
    target_wb: tuple[float, float, float] = (1.0, 1.0, 1.0)
    t_s: float | None = None
    """Time of the last frame; None before the first, which starts the loops settled on it."""


@dataclass(frozen=True)
class FrameMotion:
    """The camera's rotation rates during the exposure (degrees per second)."""

    pitch_rate_dps: float = 0.0
    yaw_rate_dps: float = 0.0


def blur_length_px(rate_dps: float, focal_px: float, exposure_time_s: float) -> float:
    """How far (signed) the image moves during one exposure at a rotation rate, in pixels (at the centre)."""
    return math.radians(rate_dps) * focal_px * exposure_time_s


def lag(value: float, target: float, dt: float, tau: float) -> float:
    """One step of a first-order lag: the fraction 1 - exp(-dt / tau) of the way to the target."""
    if tau <= 0:
        return target
    return value + (target - value) * (1.0 - math.exp(-dt / tau))


class Sensor:
    """One camera's sensor: keeps its precomputed fields (vignette, unit noise) between frames."""

    def __init__(self, params: SensorParams, width: int, height: int, focal_px: float, seed: int = 0,
                 centre: tuple[float, float] | None = None) -> None:
        self.params = params
        self.width, self.height = width, height
        self.focal_px = focal_px
        self.seed = seed
        cx, cy = centre if centre is not None else ((width - 1) / 2, (height - 1) / 2)
        yy, xx = np.mgrid[0:height, 0:width].astype(np.float32)
        r2 = ((xx - cx) ** 2 + (yy - cy) ** 2) / (cx ** 2 + cy ** 2)
        fall = np.clip(255.0 * (1.0 - params.vignette * r2), 0, 255).astype(np.uint8)
        self._vignette = cv2.merge([fall, fall, fall])
        rng = np.random.default_rng(seed + 7919)
        self._noise: np.ndarray | None = None
        if params.read_noise > 0 or params.shot_noise > 0:
            unit = rng.standard_normal((height + NOISE_PAD, width + NOISE_PAD, 3), dtype=np.float32)
            self._noise = np.clip(np.round(unit * UNIT_SCALE), -32767, 32767).astype(np.int16)
        self._levels = np.arange(256, dtype=np.float32)

    def initial_state(self) -> SensorState:
        return SensorState()

    def process(self, image: np.ndarray, state: SensorState, index: int, t_s: float,
                motion: FrameMotion = FrameMotion()) -> tuple[np.ndarray, SensorState]:
        """Frame ``index`` at time ``t_s`` from the scene ``image`` (BGR uint8): the frame and the next state."""
        if image.dtype != np.uint8 or image.ndim != 3 or image.shape[2] != 3:
            raise ValueError(f"expected a BGR uint8 image, got {image.dtype} {image.shape}")
        if image.shape[:2] != (self.height, self.width):
            raise ValueError(f"image is {image.shape[1]}x{image.shape[0]}, the sensor {self.width}x{self.height}")
        p = self.params
        first = state.t_s is None
        gain, wb = (1.0, (1.0, 1.0, 1.0)) if state.t_s is None else self._lagged(state, t_s - state.t_s)
        out = self.optics(image, motion, gain)
        means = tuple(m / gain for m in cv2.mean(out)[:3])
        target_gain, target_wb = self._targets(means)
        if first:
            gain, wb = target_gain, target_wb
        rest = tuple(gain * w for w in wb) if first else wb
        if any(r != 1.0 for r in rest):
            table = np.stack([self._levels * r for r in rest], axis=-1)
            out = cv2.LUT(out, np.clip(np.round(table), 0, 255).astype(np.uint8).reshape(1, 256, 3))
        state = SensorState(gain, wb, target_gain, target_wb, t_s)
        if self._noise is not None:
            out = self._add_noise(out, self._noise, tuple(gain * w for w in wb), index)
        if p.jpeg_quality > 0:
            ok, data = cv2.imencode(".jpg", out, [cv2.IMWRITE_JPEG_QUALITY, int(p.jpeg_quality)])
            if not ok:
                raise RuntimeError("JPEG encoding failed")
            out = cv2.imdecode(data, cv2.IMREAD_COLOR)
        return out, state

    def optics(self, image: np.ndarray, motion: FrameMotion = FrameMotion(), gain: float = 1.0) -> np.ndarray:
        """Vignetting, optical blur and motion blur: the light on the sensor, times the exposure gain
        (applied with the vignette, in one pass; the blurs are linear, so the order does not matter)."""
        p = self.params
        if p.vignette > 0:
            out = cv2.multiply(image, self._vignette, scale=gain / 255.0)
        elif gain != 1.0:
            out = cv2.convertScaleAbs(image, alpha=gain)
        else:
            out = image.copy()
        if p.blur_sigma_px > 0:
            out = cv2.GaussianBlur(out, (0, 0), p.blur_sigma_px)
        dv = blur_length_px(motion.pitch_rate_dps, self.focal_px, p.exposure_time_s)
        du = blur_length_px(motion.yaw_rate_dps, self.focal_px, p.exposure_time_s)
        nu, nv = int(round(abs(du))), int(round(abs(dv)))
        if nu >= 2 or nv >= 2:
            out = cv2.blur(out, (max(nu, 1), max(nv, 1)))
        return out

    def _lagged(self, state: SensorState, dt: float) -> tuple[float, tuple[float, float, float]]:
        """This frame's gain and white balance: the last ones moved towards the targets the last frame metered."""
        p = self.params
        dt = max(dt, 0.0)
        wb = tuple(lag(w, tw, dt, p.awb_time_s) for w, tw in zip(state.wb, state.target_wb, strict=True))
        return lag(state.gain, state.target_gain, dt, p.ae_time_s), (wb[0], wb[1], wb[2])

    def _targets(self, means: tuple[float, ...]) -> tuple[float, tuple[float, float, float]]:
        """The gain that brings this frame's mean brightness to the target, and the grey-world balance."""
        p = self.params
        luma = max(sum(w * m for w, m in zip(LUMA_BGR, means, strict=True)), 1e-3)
        target_gain = 1.0
        if p.auto_exposure:
            target_gain = min(max(p.ae_target / luma, p.ae_min_gain), p.ae_max_gain)
        target_wb = (1.0, 1.0, 1.0)
        if p.auto_white_balance:
            raw = [(luma / max(m, 1e-3)) ** p.awb_strength for m in means]
            target_wb = (raw[0] / raw[1], 1.0, raw[2] / raw[1])
        return target_gain, target_wb

    def _add_noise(self, image: np.ndarray, field: np.ndarray, gains: tuple[float, ...], index: int) -> np.ndarray:
        """Shot and read noise: the unit field's window for this frame, scaled per level and channel."""
        p = self.params
        h, w = self.height, self.width
        mix = (index * 2654435761 + self.seed * 40503) & 0xFFFFFFFF
        dy, dx = mix % NOISE_PAD, (mix >> 8) % NOISE_PAD
        unit = field[dy:dy + h, dx:dx + w]
        levels = self._levels
        sigma = np.stack([np.sqrt((p.shot_noise ** 2 / 255.0) * g * levels + (p.read_noise * g) ** 2)
                          for g in gains], axis=-1)
        table = np.clip(np.round(sigma * SIGMA_SCALE), 0, 255).astype(np.uint8).reshape(1, 256, 3)
        noise = cv2.multiply(cv2.LUT(image, table), unit, scale=1.0 / (SIGMA_SCALE * UNIT_SCALE), dtype=cv2.CV_16S)
        return cv2.add(image, noise, dtype=cv2.CV_8U)

