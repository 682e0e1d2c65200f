"""The refits' shared helpers: the closed-form weighted fit is polyfit's, and one pixel per row is the nearest."""

from __future__ import annotations

import numpy as np
import pytest

from stages.hough.linefit import nearest_per_row, pixels_near, weighted_line
from stages.lanes import Line


@pytest.mark.parametrize("seed", range(5))
def test_weighted_line_matches_polyfit(seed: int) -> None:
    rng = np.random.default_rng(seed)
    ys = np.sort(rng.uniform(100, 239, 60))
    xs = 0.7 * ys - 20 + rng.normal(0, 3, ys.size)
    w = rng.uniform(0.05, 1.0, ys.size)
    lean, offset = weighted_line(ys, xs, w)
    expected = np.polyfit(ys, xs, 1, w=w)
    assert lean == pytest.approx(expected[0], rel=1e-9)
    assert offset == pytest.approx(expected[1], rel=1e-9, abs=1e-9)


def test_weighted_line_needs_rows_that_spread() -> None:
    ys = np.full(10, 150.0)
    assert weighted_line(ys, np.arange(10.0), np.ones(10)) is None
    assert weighted_line(np.arange(10.0), np.arange(10.0), np.zeros(10)) is None


def test_nearest_per_row_keeps_the_nearest_pixel_of_each_row() -> None:
    ys = np.array([5.0, 5.0, 6.0, 6.0, 6.0, 7.0])
    miss = np.array([3.0, 1.0, 0.5, 2.0, 0.1, 4.0])
    assert sorted(nearest_per_row(miss, ys).tolist()) == [1, 4, 5]
    assert nearest_per_row(np.array([]), np.array([])).size == 0


def test_pixels_near_drops_a_crossing_edge_and_far_pixels() -> None:
    line = Line.through(100.0, 100.0, 160.0, 220.0)  # x = 0.5 y + 50
    ys = np.arange(100.0, 221.0, 10.0)
    xs = 0.5 * ys + 50.0
    # A horizontal edge across the line at row 150 (five pixels in that row), and a pixel far off.
    ys_all = np.concatenate([ys, np.full(5, 150.0), [180.0]])
    xs_all = np.concatenate([xs, 125.0 + np.array([-4.0, -2.0, 2.0, 3.0, 4.0]), [40.0]])
    near = pixels_near(xs_all, ys_all, line, np.full(ys_all.size, 5.0))
    assert np.unique(ys_all[near]).size == near.size
    assert set(near.tolist()) == set(range(ys.size))
