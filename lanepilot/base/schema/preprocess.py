"""Preprocess settings, apart from the core so that loading a config does not import OpenCV."""

from __future__ import annotations

from dataclasses import dataclass

FEATURES = ("canny", "ridge", "ridge+canny", "color", "contrast")
POLARITIES = ("bright", "dark")


@dataclass(frozen=True)
class PreprocessParams:
    """Preprocess settings. Defaults are the paper's where it gives a value, ours (marked) elsewhere.

    The ROI is a trapezoid: rows from ``roi_top_row`` to the bottom, ``roi_bottom_width_fraction`` of
    the width at the bottom row, narrowing (or widening) linearly to ``roi_top_width_fraction`` at the
    top row, centred. Both widths at 1.0 give the paper's full-width rectangle over the bottom half.
    ``roi_bottom_fraction`` < 1 (ours) also masks the rows below it, where a car's bonnet shows.

    ``features`` picks what the Hough stage sees; every choice but ``canny`` (the paper's) is ours and
    off by default, so the paper preset's output is unchanged:

    - ``ridge``: a brightness-normalised thin-line filter. A pixel is on a line when the road
      ``line_max_width_px // 2 + 1`` columns to its left and to its right is darker (brighter, with
      ``ridge_polarity = "dark"``) on both sides, by at least ``ridge_min_delta`` grey levels and by
      ``ridge_contrast`` of the brighter side, so a faded line in sunlight and a bright one in shadow
      pass alike, while the edges of cars, shadows and kerbs (steps, not lines) do not.
    - ``color``: pixels whose colour (Lab chroma) differs from the floor's by ``color_min_distance``,
      the floor's being the median over the ROI; made for tape on a uniformly coloured floor. With
      ``color_darker`` > 0 they must also be that much darker (L) than the floor, which drops glare.
    - ``ridge+canny``: both maps together.
    - ``contrast``: a band that differs in Lab colour (lightness and chroma) from the floor on both
      sides by ``contrast_min_distance``, while its two sides agree (``stages/preprocess/contrast.py``):
      tape of any colour on any floor. Its widths follow the perspective from ``horizon_fraction``.

    Both new maps are thinned to the centres of their runs between ``line_min_width_px`` and
    ``line_max_width_px`` wide, so a thick tape or marking gives Hough one centreline, not two edges,
    and blobs wider than a line give nothing. Ridge maps are thinned along rows (the filter looks
    across columns); colour maps along rows and columns, dropping runs the frame cuts, since tape seen
    from a low camera runs at every angle and leaves the frame at its corners. ``clahe_clip`` > 0
    equalises contrast locally first (shadows, night); ``yellow_weight`` > 0 lifts yellow paint,
    which is dark in plain grey. ``yellow_ridge`` also runs the ridge filter on the yellow channel
    ``min(R, G) - B`` itself, where yellow paint stands out even on pale concrete that is as bright
    as the paint in grey.

    ``dot_contrast`` > 0 (``ridge`` maps) also keeps raised pavement markers (Botts' dots): spots at
    most ``dot_max_px`` rows tall that stand out by ``dot_contrast`` from the road both across and
    along the row. A spot has to pass twice, so it may be fainter than a painted line; a step or a
    long streak (tyre marks, a car's edge) is bright one way only and does not pass.
    """

    blur_kernel: int = 5  # ours: the paper names a Gaussian blur but no kernel; 5x5 is the usual choice
    blur_sigma: float = 0.0  # ours: 0 lets OpenCV derive sigma from the kernel size
    canny_low: int = 50  # ours: the paper gives no thresholds; the common 1:3 ratio
    canny_high: int = 150  # ours
    roi_top_fraction: float = 0.5  # the paper: the top half is masked out
    roi_top_width_fraction: float = 1.0  # 1.0 = the paper's rectangle; < 1 narrows the top (dashcams)
    roi_bottom_width_fraction: float = 1.0  # 1.0 = the paper's rectangle
    roi_bottom_fraction: float = 1.0  # 1.0 = the paper's (to the last row); < 1 leaves out a bonnet
    features: str = "canny"  # the paper: Canny edges
    clahe_clip: float = 0.0  # ours, off: CLAHE clip limit; 0 leaves the grey image as it is
    clahe_tiles: int = 8  # ours: CLAHE grid, tiles per side
    yellow_weight: float = 0.0  # ours, off: grey = max(grey, weight * (min(R, G) - B))
    ridge_polarity: str = "bright"  # ours: "bright" lines on a darker road, or "dark" ones (tape)
    ridge_min_delta: int = 12  # ours: grey levels a line pixel stands above its background
    ridge_contrast: float = 0.15  # ours: ... and this fraction of the background's brightness
    color_min_distance: float = 30.0  # ours: Lab chroma distance from the floor's colour
    color_darker: float = 0.0  # ours: Lab lightness a tape pixel lies below the floor's; 0 = any
    line_min_width_px: int = 1  # ours: narrowest run kept, at the working size
    line_max_width_px: int = 12  # ours: widest run kept (and the ridge filter's reach)
    yellow_ridge: bool = False  # ours, off: also find ridges in the yellow channel min(R, G) - B itself
    dot_contrast: float = 0.0  # ours, off: ridge contrast a raised pavement marker needs, seen both ways
    dot_max_px: int = 4  # ours: tallest such marker, in rows at the working size
    contrast_min_distance: float = 18.0  # ours ("contrast"): Lab L1 distance from the floor on both sides
    contrast_keep_cut: bool = True  # ours ("contrast"): a short piece the frame cuts is tape, not a spot
    horizon_fraction: float = -1.0  # ours ("contrast"): where tape narrows to nothing; < 0 = one width for all rows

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
        if not self.roi_top_fraction < self.roi_bottom_fraction <= 1.0:
            raise ValueError(
                f"roi_bottom_fraction must be in (roi_top_fraction, 1], got {self.roi_bottom_fraction}"
            )
        for name in ("roi_top_width_fraction", "roi_bottom_width_fraction"):
            value = getattr(self, name)
            if not 0.0 < value <= 1.0:
                raise ValueError(f"{name} must be in (0, 1], got {value}")
        if self.features not in FEATURES:
            raise ValueError(f"features must be one of {', '.join(FEATURES)}, got {self.features!r}")
        if self.ridge_polarity not in POLARITIES:
            raise ValueError(f"ridge_polarity must be one of {', '.join(POLARITIES)}, got {self.ridge_polarity!r}")
        if self.clahe_clip < 0 or self.clahe_tiles < 1:
            raise ValueError(f"clahe_clip must be >= 0 and clahe_tiles >= 1, got {self.clahe_clip}, {self.clahe_tiles}")
        if self.yellow_weight < 0:
            raise ValueError(f"yellow_weight must be >= 0, got {self.yellow_weight}")
        if not 0 <= self.ridge_min_delta <= 255 or self.ridge_contrast < 0:
            raise ValueError("ridge_min_delta must be in [0, 255] and ridge_contrast >= 0")
        if self.color_min_distance < 0 or self.color_darker < 0:
            raise ValueError("color_min_distance and color_darker must be >= 0")
        if self.contrast_min_distance <= 0:
            raise ValueError(f"contrast_min_distance must be > 0, got {self.contrast_min_distance}")
        if self.horizon_fraction >= self.roi_top_fraction:
            raise ValueError(f"horizon_fraction ({self.horizon_fraction}) must lie above the ROI's top "
                             f"({self.roi_top_fraction}), or below 0 for no perspective")
        if self.dot_contrast < 0 or self.dot_max_px < 1:
            raise ValueError(f"need dot_contrast >= 0 and dot_max_px >= 1, got {self.dot_contrast}, {self.dot_max_px}")
        if not 1 <= self.line_min_width_px <= self.line_max_width_px:
            raise ValueError(
                "line widths must satisfy 1 <= line_min_width_px <= line_max_width_px, "
                f"got {self.line_min_width_px} and {self.line_max_width_px}"
            )

    @property
    def is_rectangle(self) -> bool:
        """True for the paper's full-width ROI, which masking by rows alone can apply."""
        return (
            self.roi_top_width_fraction == 1.0
            and self.roi_bottom_width_fraction == 1.0
            and self.roi_bottom_fraction == 1.0
        )
