"""Hough settings, apart from the core so that loading a config does not import OpenCV."""

from __future__ import annotations

from dataclasses import dataclass

METHODS = ("probabilistic", "standard")


def _band(value: object, name: str) -> tuple[float, float]:
    """A (low, high) pair from a tuple or a TOML array, checked."""
    if not isinstance(value, (tuple, list)) or len(value) != 2:
        raise ValueError(f"{name} must be a pair [low, high] in degrees, got {value!r}")
    low, high = float(value[0]), float(value[1])
    if not -90.0 < low <= high < 90.0:
        raise ValueError(f"{name} must satisfy -90 < low <= high < 90, got {value!r}")
    return low, high


@dataclass(frozen=True)
class HoughParams:
    """Hough settings. The bands are the paper's; the transform's tuning is ours (the paper is silent).

    ``threshold`` is the accumulator votes a line needs, for either method. ``min_line_length`` and
    ``max_line_gap`` apply to the probabilistic transform only. The standard transform has no length
    filter, so it wants a higher threshold (say 40-60 at 320x240): at 20 a textured floor gives it
    hundreds of lines, every in-band one of which is averaged in.
    """

    method: str = "probabilistic"  # ours: the paper says "Hough"; HoughLinesP is the default
    rho_resolution: float = 1.0  # ours: pixels
    theta_resolution_deg: float = 1.0  # ours
    threshold: int = 20  # ours
    min_line_length: int = 15  # ours: pixels
    max_line_gap: int = 10  # ours: pixels
    left_band_deg: tuple[float, float] = (-50.0, -25.0)  # the paper
    right_band_deg: tuple[float, float] = (25.0, 55.0)  # the paper
    weight_by_length: bool = False  # ours, off: the paper averages the lines' slopes and intercepts equally

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ValueError(f"method must be one of {', '.join(METHODS)}, got {self.method!r}")
        object.__setattr__(self, "left_band_deg", _band(self.left_band_deg, "left_band_deg"))
        object.__setattr__(self, "right_band_deg", _band(self.right_band_deg, "right_band_deg"))
        if self.left_band_deg[1] >= self.right_band_deg[0]:
            raise ValueError("left_band_deg must lie below right_band_deg")
        if self.rho_resolution <= 0 or self.theta_resolution_deg <= 0:
            raise ValueError("rho_resolution and theta_resolution_deg must be > 0")
        if self.threshold < 1 or self.min_line_length < 0 or self.max_line_gap < 0:
            raise ValueError("threshold must be >= 1; min_line_length and max_line_gap >= 0")
