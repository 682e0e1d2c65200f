"""The ``contrast`` feature map: a band that differs from the floor on both sides, in any colour.

Tape on a small car's track is white on carpet, black on tiles, blue or grey on wood, yellow on
concrete. A bright-line (ridge) filter finds only the first; a chroma mask only the coloured ones.
What every tape has in common is that it is a band, about a tape's width across, whose colour (Lab:
lightness and chroma together) lies outside the floor's on BOTH sides, channel by channel. That
rejects steps (a shadow's edge, a wall's foot, glare's rim): across a step the pixel lies between
its two sides. The floor beside a pixel is read from a small box mean, so grain and tufts average out.

Widths follow the perspective: a tape ``line_max_width_px`` wide at the bottom row narrows linearly
to nothing at the horizon (``horizon_fraction`` of the height; below 0, no perspective). Each row
looks ``reach = 0.75 w(y) + 1`` pixels to either side, so the middle half of the tape passes and the
grout line or crack a fraction of a tape wide is left out by the run width. Columns are searched the
same way, for tape that runs across the frame in a turn. Round parts of the map no longer than two
tape widths are dropped: a ceiling light mirrored in the floor. Pure numpy/OpenCV on the ROI's rows
and a tape's width of rows above them, so that the ROI's top rows are judged like the others.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import cv2
import numpy as np

from lanepilot.base.schema.preprocess import PreprocessParams

from ..pixels import set_pixels

MIN_WIDTH_SHARE = 0.3
"""Runs narrower than this share of the row's tape width are not tape (grout, cracks, seams)."""
MAX_WIDTH_SHARE = 1.2
ALONG_MIN_SHARE = 0.12
"""Down a column, tape that crosses the frame is foreshortened (by height / distance, about a third
near the car): runs shorter than this share of the row's tape width are grout or seams."""
ELONGATION = 2.0
"""A part of the map shorter than this many tape widths (at its middle row) is a spot, not tape..."""
ROUND = 1.6
"""... when it is also about as tall as it is wide (its bounding box within this ratio): a spot."""
FLAT_SIDED = 0.9
"""... unless its rows are this even in width (the mean row of the widest): a band cut square, not round."""
WHITENED_SHARE = 0.5
"""... and when at least this share of its pixels is whitened (``_whitened``): glare adds white light."""
CONTEXT_TAPES = 1.0
"""The map is built this many tape widths (at the ROI's top) above the ROI, so glare there is seen whole."""
SIDE_BOX = 7
"""The floor beside the tape is read as a 7x7 mean, so wood grain and carpet tufts average out."""


def tape_widths(top: int, rows: int, height: int, params: PreprocessParams) -> np.ndarray:
    """The expected tape width (px) at each of ``rows`` rows from ``top``, by the perspective."""
    y = top + np.arange(rows, dtype=np.float64)
    if params.horizon_fraction < 0:
        return np.full(rows, float(params.line_max_width_px))
    horizon = params.horizon_fraction * height
    share = np.clip((y - horizon) / max(1.0, height - 1 - horizon), 0.05, 1.0)
    return params.line_max_width_px * share


@dataclass(frozen=True)
class _Reach:
    """How far each row of the map looks to either side: its tape width, runs of rows sharing one
    reach (``(reach, first, stop)``; the widths fall row by row, so the runs are few), and each row's
    rows a reach above and below, clipped to the map's rows."""

    widths: np.ndarray
    runs: tuple[tuple[int, int, int], ...]
    above: np.ndarray
    below: np.ndarray

    def left(self, image: np.ndarray) -> np.ndarray:
        """Each pixel's sample a reach to its left (the first column where that leaves the image)."""
        out = np.empty_like(image)
        width = image.shape[1]
        for reach, first, stop in self.runs:
            r = min(reach, width)
            out[first:stop, r:] = image[first:stop, : width - r]
            out[first:stop, :r] = image[first:stop, :1]
        return out

    def right(self, image: np.ndarray) -> np.ndarray:
        """Each pixel's sample a reach to its right (the last column where that leaves the image)."""
        out = np.empty_like(image)
        width = image.shape[1]
        for reach, first, stop in self.runs:
            r = min(reach, width)
            out[first:stop, : width - r] = image[first:stop, r:]
            out[first:stop, width - r :] = image[first:stop, width - 1 :]
        return out


@functools.lru_cache(maxsize=8)
def _reach(top: int, rows: int, height: int, params: PreprocessParams) -> _Reach:
    """The map's rows' reach, ``round(0.75 w(y) + 1)`` pixels for a tape ``w(y)`` wide, cached per geometry.

    Sampling is plain slicing: a shift per run of rows across, a row gather down (about a quarter of
    ``cv2.remap``'s time with the same nearest-pixel samples)."""
    widths = tape_widths(top, rows, height, params)
    reach = np.round(0.75 * widths + 1).astype(np.intp)
    starts = np.flatnonzero(np.diff(reach, prepend=-1))
    stops = np.append(starts[1:], rows)
    runs = tuple((int(reach[a]), int(a), int(b)) for a, b in zip(starts, stops, strict=True))
    index = np.arange(rows)
    above, below = np.clip(index - reach, 0, rows - 1), np.clip(index + reach, 0, rows - 1)
    for a in (widths, above, below):
        a.flags.writeable = False
    return _Reach(widths, runs, above, below)


def _band_mask(lab: np.ndarray, first: np.ndarray, second: np.ndarray, threshold: float) -> np.ndarray:
    """Pixels that stand above (or below) both samples, summed over L, a and b, by ``threshold``.

    Per channel the pixel counts by how far it lies outside the range of its two sides: a step (one
    side like the pixel, the other not) counts nothing, a band lighter, darker or of another hue than
    the floor on both sides counts its smaller difference. Glare on one side leaves a tape's hue
    difference standing. Saturating uint8 arithmetic: a difference below 0 is 0.
    """
    above = cv2.min(cv2.subtract(lab, first), cv2.subtract(lab, second))
    below = cv2.min(cv2.subtract(first, lab), cv2.subtract(second, lab))
    excess = cv2.transform(cv2.add(above, below), _CHANNEL_SUM)
    return excess >= threshold


_CHANNEL_SUM = np.ones((1, 3), np.float32)


def _flat_sided(across: np.ndarray, tape: np.ndarray) -> bool:
    """A part whose rows are about equally wide for their distance: a piece of tape with two sides
    that meet at the horizon (a near dash, foreshortened to a short, fat trapezoid), not a round spot.

    ``across`` is the part's pixels found across the rows, in its bounding box, and ``tape`` the
    tape width of each of its rows. Down a disc or an ellipse the row widths average pi / 4 of the
    widest row; down a band cut square they stay at its width, in the perspective's proportion.
    ``FLAT_SIDED`` lies between, with the blurred first and last rows left out.
    """
    widths = np.count_nonzero(across, axis=1) / tape
    widths = widths[widths > 0][1:-1]  # the end rows are cut by the edge's blur, on a band as on a spot
    return widths.size >= 3 and float(widths.mean()) >= FLAT_SIDED * float(widths.max())


def _whitened(lab: np.ndarray, first: np.ndarray, second: np.ndarray) -> np.ndarray:
    """Whether each pixel (rows of Lab values and of its two side samples) is lighter than the floor on
    its two sides by more than its hue differs from it.

    A light mirrored in the floor adds the light's white to the floor's colour: it brightens and
    desaturates, and its hue moves less than its lightness. Tape, worn or not, is of another colour
    (yellow, blue) or darker (black), so a piece of it is not whitened, and only a whitened spot can
    be glare.
    """
    side = (first.astype(np.int16) + second.astype(np.int16)) // 2
    diff = lab.astype(np.int16) - side
    hue = np.abs(diff[:, 1]) + np.abs(diff[:, 2])
    return diff[:, 0] > hue


def _not_glare(mask: np.ndarray, across: np.ndarray, widths: np.ndarray, keep_cut: bool = True,
               colours: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """``mask`` without its glare: connected parts no longer than ``ELONGATION`` tape widths (at their
    middle row), about as long one way as the other (``ROUND``), whole in the frame, and (given
    ``colours``: the Lab image and its two side samples) of mostly whitened pixels (``_whitened``).

    A light's reflection in a glossy floor is a round spot about a tape wide: it passes the band test
    across and down alike. Tape, even a worn stub of it, is a band: longer than a tape is wide, or at
    least longer one way than the other. A centre line's near dash, seen from a low camera, is as
    short and fat as a spot, but its sides are straight (``_flat_sided``), and it is kept.
    """
    count, labels, stats, _ = cv2.connectedComponentsWithStats(mask.view(np.uint8), connectivity=8)
    if count <= 1:
        return mask
    w, h = stats[:, cv2.CC_STAT_WIDTH], stats[:, cv2.CC_STAT_HEIGHT]
    extent, side = np.maximum(w, h), np.minimum(w, h)
    middle = np.clip(stats[:, cv2.CC_STAT_TOP] + h // 2, 0, len(widths) - 1)
    left, top = stats[:, cv2.CC_STAT_LEFT], stats[:, cv2.CC_STAT_TOP]
    # A part the frame cuts (its left or right edge, or the ROI's top row) may be tape running out of
    # view, seen only as a short piece in a corner: kept (``keep_cut``). Its centreline near the edge
    # is pulled inwards (the outer side is read inside the tape), which calibration, fitting lines on
    # a straight, cannot afford.
    touches = (left == 0) | (left + w >= mask.shape[1]) | (top == 0)
    cut = touches if keep_cut else np.zeros(count, bool)
    long_width = ELONGATION * widths[middle]
    drop = (extent < long_width) & (extent < ROUND * side) & ~cut
    drop[0] = False
    if colours is not None and drop.any():
        # Judged on the candidates' pixels only: a few hundred, not the whole map.
        ys, xs = np.nonzero(drop[labels])
        white = _whitened(*(c[ys, xs] for c in colours))
        counts = np.bincount(labels[ys, xs], weights=white, minlength=count)
        drop &= counts >= WHITENED_SHARE * stats[:, cv2.CC_STAT_AREA]
    # Only whole parts are measured for straight sides (a cut one's rows are cut too), and none smaller
    # than a tape is wide: neither a dash nor a stub is that small.
    for part in np.flatnonzero(drop & ~touches & (extent >= widths[middle])):
        left_, top_, w_, h_ = (int(v) for v in stats[part, :4])
        rows, cols = slice(top_, top_ + h_), slice(left_, left_ + w_)
        if _flat_sided((labels[rows, cols] == part) & across[rows, cols], widths[rows]):
            drop[part] = False
    if not drop.any():
        return mask
    return mask & ~drop[labels]


def _run_centres(mask: np.ndarray, low: np.ndarray, high: np.ndarray, axis: int) -> np.ndarray:
    """Centres of the runs of ``mask`` along ``axis`` (1: rows, 0: columns) whose length lies in
    [low, high] of the image row the run starts on; runs the map's border cuts are left out."""
    m = mask if axis == 1 else mask.T
    lines, length = m.shape
    padded = np.zeros((lines, length + 2), np.int8)
    padded[:, 1:-1] = m
    steps = np.diff(padded, axis=1)
    line_of_start, starts = set_pixels(steps == 1)
    _, ends = set_pixels(steps == -1)
    run = ends - starts
    row = line_of_start if axis == 1 else starts
    keep = (run >= low[row]) & (run <= high[row]) & (starts > 0) & (ends < length)
    out = np.zeros((lines, length), np.uint8)
    out[line_of_start[keep], (starts[keep] + ends[keep] - 1) // 2] = 255
    return out if axis == 1 else out.T


def context_rows(top: int, height: int, params: PreprocessParams) -> int:
    """Rows above the ROI's top the map is also built on: a tape's width there (``CONTEXT_TAPES``), and
    never up to the horizon."""
    width = float(tape_widths(top, 1, height, params)[0])
    room = top if params.horizon_fraction < 0 else int(math.ceil(top - params.horizon_fraction * height)) - 2
    return max(0, min(int(round(CONTEXT_TAPES * width)), room, top))


def contrast_lines(band: np.ndarray, top: int, height: int, params: PreprocessParams, context: int = 0) -> np.ndarray:
    """The centreline pixels (255) of tape-like bands in the ROI rows of ``band`` (BGR or grey).

    ``band`` starts ``context`` rows above the ROI's top row ``top`` (``context_rows``): a part that
    crosses the ROI's top, a light's reflection on the horizon side of it, is then judged whole by the
    glare test instead of kept as tape the ROI cuts. Only the ROI's rows are returned.
    """
    top -= context
    colour = band[:, :, :3] if band.ndim == 3 else cv2.cvtColor(band, cv2.COLOR_GRAY2BGR)
    if params.blur_kernel > 1:
        colour = cv2.GaussianBlur(colour, (params.blur_kernel, params.blur_kernel), params.blur_sigma)
    lab = cv2.cvtColor(colour, cv2.COLOR_BGR2LAB)
    floor = cv2.blur(lab, (SIDE_BOX, SIDE_BOX))
    reach = _reach(top, lab.shape[0], height, params)
    widths = reach.widths
    threshold = params.contrast_min_distance

    left, right = reach.left(floor), reach.right(floor)
    across = _band_mask(lab, left, right, threshold)
    along = _band_mask(lab, floor[reach.above], floor[reach.below], threshold)
    kept = _not_glare(across | along, across, widths, params.contrast_keep_cut, (lab, left, right))
    across &= kept
    along &= kept
    low = np.maximum(params.line_min_width_px, MIN_WIDTH_SHARE * widths)
    high = MAX_WIDTH_SHARE * widths + 1
    lines = _run_centres(across, low, high, axis=1)
    lines |= _run_centres(along, np.maximum(params.line_min_width_px, ALONG_MIN_SHARE * widths), high, axis=0)
    return lines[context:]
