"""The synthetic road, measured from its rendered pixels rather than from the generator's parameters."""

from __future__ import annotations

import math
import time

import cv2
import numpy as np
import pytest

from lanepilot.stages.capture.source import SourceError, resize_to
from lanepilot.stages.capture.sources import open_source
from lanepilot.stages.capture.synthetic import SyntheticRoad

N_FRAMES = 600
SAMPLE = range(0, N_FRAMES, 7)  # frames measured pixel by pixel: every phase of the sweep, kept fast


def serial_value(x: float, width: float) -> int:
    """The wire mapping from DESIGN.md: 0..W -> 1..99."""
    return 1 + math.floor(min(max(x, 0.0), width) * 98.0 / width + 0.5)


def bright_centres(image: np.ndarray, y: int) -> list[float]:
    """Centres of the bright runs (lane lines) along row y, intensity-weighted; runs cut by the border
    are dropped because their centre is unknown."""
    row = cv2.cvtColor(image[y : y + 1], cv2.COLOR_BGR2GRAY)[0].astype(np.float64)
    base = float(np.median(row))
    weight = np.clip(row - base, 0.0, None)
    bright = row > base + 50.0
    centres = []
    x = 0
    width = row.size
    while x < width:
        if not bright[x]:
            x += 1
            continue
        end = x
        while end < width and bright[end]:
            end += 1
        lo, hi = max(0, x - 2), min(width, end + 2)
        if x > 0 and end < width:
            xs = np.arange(lo, hi)
            centres.append(float((xs * weight[lo:hi]).sum() / weight[lo:hi].sum()))
        x = end
    return centres


def split_sides(centres: list[float], divider: float) -> tuple[list[float], list[float]]:
    return [c for c in centres if c < divider], [c for c in centres if c >= divider]


def angle_deg(p: tuple[float, float], q: tuple[float, float]) -> float:
    """DESIGN.md's convention: a = degrees(atan2(y2 - y1, x2 - x1)), y down, ordered so x2 >= x1."""
    (x1, y1), (x2, y2) = sorted([p, q])
    return math.degrees(math.atan2(y2 - y1, x2 - x1))


@pytest.fixture(scope="module")
def road() -> SyntheticRoad:
    return SyntheticRoad(seed=0)


def test_same_seed_same_frames_other_seed_differs() -> None:
    a, b, c = SyntheticRoad(seed=3), SyntheticRoad(seed=3), SyntheticRoad(seed=4)
    for _ in range(20):
        fa, fb, fc = a.read(), b.read(), c.read()
        assert fa is not None and fb is not None and fc is not None
        assert np.array_equal(fa.image, fb.image) and fa.truth_center == fb.truth_center
    assert not np.array_equal(fa.image, fc.image)


def test_render_is_a_function_of_index(road: SyntheticRoad) -> None:
    later = road.render(123)
    fresh = SyntheticRoad(seed=0)
    for _ in range(123):
        fresh.read()
    frame = fresh.read()
    assert frame is not None and np.array_equal(frame.image, later.image)


def test_frame_format_and_rate() -> None:
    with open_source("synthetic") as source:
        frame = source.read()
        assert source.nominal_fps == 30.0
    assert frame is not None
    assert frame.image.shape == (480, 640, 3) and frame.image.dtype == np.uint8
    assert frame.truth_row_fraction == 0.5
    assert frame.truth_center == pytest.approx(0.5)  # starts centred, so trackers start easy
    assert frame.source_time_ns is None
    assert open_source("synthetic", fps=15).nominal_fps == 15.0
    small = open_source("synthetic", size=(320, 240)).read()
    assert small is not None and small.image.shape == (240, 320, 3)


def test_spec_seed() -> None:
    a = open_source("synthetic:7").read()
    b = open_source("synthetic", seed=7).read()
    c = open_source("synthetic", seed=8).read()
    assert a is not None and b is not None and c is not None
    assert np.array_equal(a.image, b.image) and not np.array_equal(a.image, c.image)
    with pytest.raises(SourceError):
        open_source("synthetic:seven")


def test_finite_road_ends_or_loops() -> None:
    assert len(list(SyntheticRoad(n_frames=5))) == 5
    looped = SyntheticRoad(n_frames=3, loop=True)
    truths = [f.truth_center for f in (looped.read() for _ in range(6)) if f is not None]
    assert truths[:3] == truths[3:]


@pytest.mark.parametrize("seed", [0, 1, 2, 3, 11])
def test_truth_sweeps_30_serial_units_smoothly(seed: int) -> None:
    source = SyntheticRoad(seed=seed)
    truths = np.array([f.truth_center for f in (source.read() for _ in range(N_FRAMES)) if f is not None])
    values = [serial_value(t * 640, 640) for t in truths]
    assert min(values) <= 20 and max(values) >= 80, (min(values), max(values))
    assert np.max(np.abs(np.diff(truths))) < 0.015, "smooth: under ~1.5 serial units a frame"
    # a sweep of some seconds: both extremes reached within the first 250 frames (8.3 s at 30 fps)
    early = [serial_value(t * 640, 640) for t in truths[:250]]
    assert min(early) <= 20 and max(early) >= 80


def test_line_angles_stay_in_the_hough_bands(road: SyntheticRoad) -> None:
    h = road.height
    rows = list(range(h // 2, h - 2, 4))  # the lower half, the paper's ROI
    for index in SAMPLE:
        frame = road.render(index)
        assert frame.truth_center is not None
        divider = frame.truth_center * road.width
        points: dict[str, list[tuple[float, float]]] = {"left": [], "right": []}
        for y in rows:
            left, right = split_sides(bright_centres(frame.image, y), divider)
            assert len(left) <= 1 and len(right) <= 1, f"frame {index} row {y}: stray bright runs"
            points["left"] += [(x, float(y)) for x in left]
            points["right"] += [(x, float(y)) for x in right]
        for side, pts in points.items():
            span = pts[-1][1] - pts[0][1] if pts else 0.0
            assert span >= 0.12 * h, f"frame {index}: only {span:.0f} rows of the {side} line visible"
            top, mid, bottom = pts[0], pts[len(pts) // 2], pts[-1]
            for p, q in ((top, bottom), (top, mid), (mid, bottom)):
                a = angle_deg(p, q)
                if side == "left":
                    assert -45.0 <= a <= -30.0, f"frame {index}: left line at {a:.1f} degrees"
                else:
                    assert 30.0 <= a <= 45.0, f"frame {index}: right line at {a:.1f} degrees"


@pytest.mark.parametrize("size", [(640, 480), (320, 240)])
def test_truth_is_the_midpoint_of_the_drawn_lines(size: tuple[int, int]) -> None:
    width, height = size
    road = SyntheticRoad(seed=2, width=width, height=height)
    worst = 0.0
    for index in SAMPLE:
        frame = road.render(index)
        assert frame.truth_center is not None and frame.truth_row_fraction is not None
        y = int(round(frame.truth_row_fraction * height))
        centres = bright_centres(frame.image, y)
        assert len(centres) == 2, f"frame {index}: expected both lines at the truth row, got {centres}"
        measured = (centres[0] + centres[1]) / 2.0 / width
        worst = max(worst, abs(measured - frame.truth_center))
    assert worst <= 0.01, f"truth off the drawn midpoint by {worst:.4f} of the width"


def test_straight_fit_of_the_lower_half_matches_the_truth(road: SyntheticRoad) -> None:
    """What a perfect straight-line detector reports, on the 320x240 working image, is the truth."""
    worst_px = 0.0
    for index in SAMPLE:
        frame = road.render(index)
        assert frame.truth_center is not None
        small = resize_to(frame.image, 320, 240)
        divider = frame.truth_center * 320
        fits = []
        for pick in (0, 1):
            ys, xs = [], []
            for y in range(122, 238, 2):
                side = split_sides(bright_centres(small, y), divider)[pick]
                if side:
                    ys.append(y)
                    xs.append(side[0])
            slope, intercept = np.polyfit(ys, xs, 1)
            fits.append(slope * 120 + intercept)
        worst_px = max(worst_px, abs((fits[0] + fits[1]) / 2 - divider))
    assert worst_px <= 2.0, f"straight fits miss the truth by {worst_px:.2f} px at 320x240"


def test_renders_fast(road: SyntheticRoad) -> None:
    # CPU time, not wall time: other work on the machine delays a render, it does not make it cost more.
    times = []
    for index in range(60):
        start = time.process_time()
        road.render(index)
        times.append(time.process_time() - start)
    assert float(np.median(times)) < 0.010, "a few ms of CPU per 640x480 frame at most"
