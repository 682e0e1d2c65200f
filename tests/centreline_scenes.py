"""Drawn frames of centre-line roads for the hough and tracking tests: a floor, painted lines in
perspective (solid or dashed, any colour), and the truth of where each line is."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from lanepilot.base.config import AppConfig, load_config
from lanepilot.stages.preprocess.core import Preprocessor

W, H = 320, 240
YELLOW = (0, 210, 230)
WHITE = (235, 235, 235)
GREEN = (40, 170, 40)
BLUE = (200, 90, 30)
FLOOR = (92, 96, 100)


@dataclass(frozen=True)
class Painted:
    """A ground line through the vanishing point (``vp_x`` on the horizon row) and ``x_bottom``."""

    x_bottom: float
    vp_x: float
    colour: tuple[int, int, int]
    width_px: float = 9.0
    dash: tuple[float, float] | None = None
    """(paint, gap) as fractions of the horizon-to-bottom span, measured in depth from the bottom."""
    phase: float = 0.0

    def x_at(self, y: float, horizon: float) -> float:
        share = (y - horizon) / (H - 1 - horizon)
        return self.vp_x + (self.x_bottom - self.vp_x) * share


def config() -> AppConfig:
    """The default preset (``contrast`` features: a band of any colour) at the paper camera's size."""
    return load_config(camera="paper")


def horizon(cfg: AppConfig) -> float:
    return cfg.hough.horizon_fraction * (H - 1)


def draw(lines: list[Painted], cfg: AppConfig, seed: int = 0) -> np.ndarray:
    """A noisy floor with the lines painted on it, widths narrowing towards the horizon."""
    rng = np.random.default_rng(seed)
    image = np.clip(np.full((H, W, 3), FLOOR, np.float64) + rng.normal(0, 4, (H, W, 3)), 0, 255).astype(np.uint8)
    y_h = horizon(cfg)
    ys = np.linspace(y_h + 1, H + 4, 200)
    for line in lines:
        for y0, y1 in zip(ys[:-1], ys[1:], strict=True):
            depth = (H - 1 - 0.5 * (y0 + y1)) / (H - 1 - y_h)  # 0 at the bottom row, 1 at the horizon
            if line.dash is not None:
                paint, gap = line.dash
                if (depth + line.phase) % (paint + gap) >= paint:
                    continue
            share0, share1 = (y0 - y_h) / (H - 1 - y_h), (y1 - y_h) / (H - 1 - y_h)
            half0, half1 = 0.5 * line.width_px * share0, 0.5 * line.width_px * share1
            x0, x1 = line.x_at(y0, y_h), line.x_at(y1, y_h)
            quad = np.array([[x0 - half0, y0], [x0 + half0, y0], [x1 + half1, y1], [x1 - half1, y1]])
            cv2.fillPoly(image, [np.round(quad * 16).astype(np.int32)], line.colour, cv2.LINE_AA, 4)
    return image


def features(image: np.ndarray, cfg: AppConfig) -> tuple[np.ndarray, int]:
    """The preprocess stage's feature map of a frame, and its ROI's top row."""
    pre = Preprocessor(cfg.preprocess)
    return pre(image).copy(), pre.roi_top(H)
