"""Preprocess settings, apart from the core so that loading a config does not import OpenCV."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class PreprocessParams:
    """Preprocess settings. Defaults are the paper's where it gives a value, ours (marked) elsewhere.

    The ROI is a trapezoid: rows from ``roi_top_row`` to the bottom, ``roi_bottom_width_fraction`` of
    the width at the bottom row, narrowing (or widening) linearly to ``roi_top_width_fraction`` at the
    top row, centred. Both widths at 1.0 give the paper's full-width rectangle over the bottom half.
    """

    blur_kernel: int = 5  # ours: the paper names a Gaussian blur but no kernel; 5x5 is the usual choice
    blur_sigma: float = 0.0  # ours: 0 lets OpenCV derive sigma from the kernel size
    canny_low: int = 50  # ours: the paper gives no thresholds; the common 1:3 ratio
    canny_high: int = 150  # ours
    roi_top_fraction: float = 0.5  # the paper: the top half is masked out
    roi_top_width_fraction: float = 1.0  # 1.0 = the paper's rectangle; < 1 narrows the top (dashcams)
    roi_bottom_width_fraction: float = 1.0  # 1.0 = the paper's rectangle

    def __post_init__(self) -> None:
        if self.blur_kernel < 0 or (self.blur_kernel > 1 and self.blur_kernel % 2 == 0):
            raise ValueError(f"blur_kernel must be 0 or 1 (no blur) or an odd number >= 3, got {self.blur_kernel}")
        if self.blur_sigma < 0:
            raise ValueError(f"blur_sigma must be >= 0, got {self.blur_sigma}")
        if not 0 <= self.canny_low <= self.canny_high:
            raise ValueError(
                "canny thresholds must satisfy 0 <= canny_low <= canny_high, "
                f"got {self.canny_low} and {self.canny_high}"
            )
        if not 0.0 <= self.roi_top_fraction < 1.0:
            raise ValueError(f"roi_top_fraction must be in [0, 1), got {self.roi_top_fraction}")
        for name in ("roi_top_width_fraction", "roi_bottom_width_fraction"):
            value = getattr(self, name)
            if not 0.0 < value <= 1.0:
                raise ValueError(f"{name} must be in (0, 1], got {value}")

    @property
    def is_rectangle(self) -> bool:
        """True for the paper's full-width ROI, which masking by rows alone can apply."""
        return self.roi_top_width_fraction == 1.0 and self.roi_bottom_width_fraction == 1.0
