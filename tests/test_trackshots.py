"""The centre-line pictures' tool: its line-colour measure reads a known frame, its shot shows the labels."""

from __future__ import annotations

import numpy as np
import pytest

from lanepilot.tools.trackshots import line_colours, shot


def test_the_line_colours_are_the_medians_of_the_yellow_and_white_paint_below_the_horizon() -> None:
    frame = np.zeros((240, 320, 3), np.uint8)
    frame[:] = (62, 61, 63)
    frame[150:, 40:60] = (30, 185, 225)  # yellow: hue 47 deg, 87 %, 88 %
    frame[150:, 250:270] = (220, 225, 228)  # white
    frame[:100, :] = (30, 185, 225)  # yellow above the floor: not counted
    colours = line_colours(frame)
    yellow, white = colours["yellow"], colours["white"]
    assert yellow is not None and white is not None
    assert yellow == pytest.approx((48.0, 86.7, 88.2), abs=1.0)
    assert white[1] < 5 and white[2] == pytest.approx(89.4, abs=1.0)
    assert line_colours(np.full((240, 320, 3), 60, np.uint8)) == {"yellow": None, "white": None}


def test_a_shot_is_the_frame_beside_it_with_its_labels_drawn() -> None:
    picture = shot("centre-dashed", "pi-v1")
    assert picture.shape == (240, 640, 3)
    plain, marked = picture[20:, :320].astype(int), picture[20:, 320:].astype(int)
    changed = np.abs(plain - marked).sum(axis=2) > 0
    assert changed.any()
    red = (marked[..., 2] > 200) & (marked[..., 0] < 60) & (marked[..., 1] < 60)
    assert red[changed].sum() >= 20 and not red[~changed].any(), "what differs is the red label dots"
