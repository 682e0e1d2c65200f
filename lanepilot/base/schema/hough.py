"""Hough settings, apart from the core so that loading a config does not import OpenCV."""

from __future__ import annotations

import math
from dataclasses import dataclass

METHODS = ("probabilistic", "standard")
SELECTIONS = ("average", "pair", "vp")
LANE_MODELS = ("line", "curve")


def _band(value: object, name: str) -> tuple[float, float]:
    """A (low, high) pair from a tuple or a TOML array, checked."""
    if not isinstance(value, (tuple, list)) or len(value) != 2:
        raise ValueError(f"{name} must be a pair [low, high] in degrees, got {value!r}")
    low, high = float(value[0]), float(value[1])
    if not -90.0 < low <= high < 90.0:
        raise ValueError(f"{name} must satisfy -90 < low <= high < 90, got {value!r}")
    return low, high


def _fraction_range(value: object, name: str, floor: float | None = 0.0) -> tuple[float, float]:
    """A (low, high) pair of width fractions, floor <= low <= high (no floor: any finite pair)."""
    if not isinstance(value, (tuple, list)) or len(value) != 2:
        raise ValueError(f"{name} must be a pair [low, high], got {value!r}")
    low, high = float(value[0]), float(value[1])
    if not (math.isfinite(low) and math.isfinite(high) and low <= high) or (floor is not None and low < floor):
        bound = "" if floor is None else f"{floor:g} <= "
        raise ValueError(f"{name} must satisfy {bound}low <= high, got {value!r}")
    return low, high


@dataclass(frozen=True)
class HoughParams:
    """Hough settings. The bands are the paper's; the transform's tuning is ours (the paper is silent).

    ``threshold`` is the accumulator votes a line needs, for either method. ``min_line_length`` and
    ``max_line_gap`` apply to the probabilistic transform only. The standard transform has no length
    filter, so it wants a higher threshold (say 40-60 at 320x240): at 20 a textured floor gives it
    hundreds of lines, every in-band one of which is averaged in.

    ``selection`` says how one lane per side is made from the in-band lines. ``average`` is the
    paper's: every line of a side is averaged in, so one stray line (a car's edge, a crack, the next
    lane) drags the lane off. ``pair`` is ours: the lines of each side are grouped into candidate
    lanes (lines within ``cluster_tolerance`` of the width of a seed line at two rows, seeds being the
    ``max_candidates`` longest lines), each scored by the total length of its lines and placed at
    their length-weighted mean, outliers left out. Then the left/right pair with the highest total
    score is chosen among those that look like one lane: its width at the bottom row within
    ``lane_width_range`` (fractions of the frame width), its two lines meeting near a shared
    vanishing point on the horizon row (``horizon_fraction`` of the height; at most ``vp_tolerance``
    of the width apart there) and not crossing below it. That check runs before tracking's Kalman
    update ever sees the lanes. When no pair passes, ``single_side`` reports the side with the best
    candidate alone, so a track with one visible line still steers. Candidates need at least
    ``min_support`` of the frame height in total line length.

    ``vp`` (ours, see ``vanishing``) searches the pair by voting: every feature pixel votes, for each
    vanishing point x in ``vp_range`` (fractions of the width, on the horizon row, a grid of
    ``cluster_tolerance``), for where its line meets the bottom row. The pair is the best left and
    right peak of one vanishing point inside the bands and ``lane_width_range``; each line is then
    refitted to the pixels near it. It needs no ``HoughLinesP`` segments, so dotted and worn markings
    count; the Hough transform settings are then unused. ``min_support`` is in votes (pixels), as a
    fraction of the height.

    ``straddle`` (both searches) keeps only pairs whose lines meet the bottom row on either side of the
    frame's centre column: with the camera on the car's centre line, the ego lane is the one under it.
    ``width_prior`` > 0 (``vp``) scales a pair's votes by ``exp(-width_prior * z**2)``, z being how far
    its width lies from the middle of ``lane_width_range`` in half-ranges: one camera sees one lane
    width, so a pair far from it needs more evidence.

    ``lane_model = "curve"`` (``vp``, ours) lets each chosen line bend: a second-order curve is grown
    from it over the feature pixels, row band by row band from the bottom up, and fitted robustly
    (``curves``); it is kept only where the pixels earn the bend over a straight line. The preset
    picks the model; the camera profile bounds it with ``curve_max_bow``, how far the curve's middle
    may lie off its chord between the ROI's top and bottom rows, as a fraction of the width (a low
    camera in a tight turn sees tape bend far more than a high one sees a highway bend). The bow also
    has a prior of half that, so that a few stray pixels cannot bend a straight lane.
    ``centre_lane_model`` is the same choice for the one-line models' lines (``centreline``): a line
    with no partner has no second line to check its bend against, and a curve grown over a dashed or
    worn line's pieces strays where a straight line does not (docs/detector.md).

    ``orientation_tolerance_deg`` > 0 (``vp``, ours, see ``orientation``) lets a pixel vote only for
    lines that run within that angle of its own neighbourhood's direction: a glare spot's streak or
    wood grain no longer votes for a lane through every vanishing point. Pixels with no clear
    direction (a lone dot of a dotted line) vote as before.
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
    selection: str = "average"  # the paper: average each side's lines; "pair" is ours
    horizon_fraction: float = 0.5  # ours ("pair"): the vanishing point's row, a fraction of the height
    lane_width_range: tuple[float, float] = (0.1, 1.5)  # ours ("pair"): lane width at the bottom row
    vp_tolerance: float = 0.2  # ours ("pair"): how far apart (of the width) the lines may be at the horizon
    cluster_tolerance: float = 0.03  # ours ("pair"): lines of one lane agree within this (of the width)
    max_candidates: int = 10  # ours ("pair"): seed lines per side
    min_support: float = 0.0  # ours ("pair"): a candidate's total line length, a fraction of the height
    single_side: bool = True  # ours ("pair"): with no valid pair, report the stronger side alone
    vp_range: tuple[float, float] = (0.2, 0.8)  # ours ("vp"): where the vanishing point may lie, of the width
    straddle: bool = False  # ours ("pair", "vp"): the pair must straddle the frame's centre at the bottom row
    width_prior: float = 0.0  # ours ("vp"), off: weight of a Gaussian lane-width prior centred on the range
    lane_model: str = "line"  # the paper's straight lines; "curve" is ours ("vp" only)
    curve_max_bow: float = 0.1  # ours ("curve"): lanes may bow this much (of the width) off their chord
    centre_lane_model: str = "line"  # ours: the one-line models' lines ("centre", "centre+edge"); "curve" bends them
    orientation_tolerance_deg: float = 0.0  # ours ("vp"), off: a pixel votes for lines within this of its direction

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
        if self.selection not in SELECTIONS:
            raise ValueError(f"selection must be one of {', '.join(SELECTIONS)}, got {self.selection!r}")
        object.__setattr__(self, "lane_width_range", _fraction_range(self.lane_width_range, "lane_width_range"))
        # A curve moves the vanishing point sideways, out of the frame: any finite range.
        object.__setattr__(self, "vp_range", _fraction_range(self.vp_range, "vp_range", floor=None))
        if not 0.0 <= self.horizon_fraction < 1.0:
            raise ValueError(f"horizon_fraction must be in [0, 1), got {self.horizon_fraction}")
        if self.vp_tolerance < 0 or self.cluster_tolerance <= 0 or self.min_support < 0:
            raise ValueError("vp_tolerance and min_support must be >= 0, cluster_tolerance > 0")
        if self.lane_model not in LANE_MODELS:
            raise ValueError(f"lane_model must be one of {', '.join(LANE_MODELS)}, got {self.lane_model!r}")
        if self.centre_lane_model not in LANE_MODELS:
            raise ValueError(f"centre_lane_model must be one of {', '.join(LANE_MODELS)}, "
                             f"got {self.centre_lane_model!r}")
        if not 0.0 <= self.curve_max_bow <= 1.0:
            raise ValueError(f"curve_max_bow must be in [0, 1], got {self.curve_max_bow}")
        if not 0.0 <= self.orientation_tolerance_deg < 90.0:
            raise ValueError(f"orientation_tolerance_deg must be in [0, 90), got {self.orientation_tolerance_deg}")
        if self.width_prior < 0:
            raise ValueError(f"width_prior must be >= 0, got {self.width_prior}")
        if self.max_candidates < 1:
            raise ValueError(f"max_candidates must be >= 1, got {self.max_candidates}")
