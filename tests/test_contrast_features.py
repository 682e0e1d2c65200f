"""The ``contrast`` feature map finds tape of any colour on any floor, and leaves steps and grout out."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from lanepilot.base.schema.preprocess import PreprocessParams
from lanepilot.stages.preprocess.contrast import contrast_lines, tape_widths
from lanepilot.stages.preprocess.core import Preprocessor

WIDTH, HEIGHT = 320, 240
PARAMS = PreprocessParams(features="contrast", blur_kernel=3, line_max_width_px=24, horizon_fraction=0.2,
                          contrast_min_distance=30.0)


def _floor(bgr: tuple[int, int, int]) -> np.ndarray:
    return np.full((HEIGHT, WIDTH, 3), bgr, np.uint8)


def _vertical_tape(image: np.ndarray, centre: int, width: int, bgr: tuple[int, int, int]) -> np.ndarray:
    image[:, centre - width // 2:centre - width // 2 + width] = bgr
    return image


def _columns_found(image: np.ndarray, params: PreprocessParams = PARAMS) -> np.ndarray:
    edges = Preprocessor(params)(image)
    return np.flatnonzero(edges[200])


@pytest.mark.parametrize(("floor", "tape"), [
    ((60, 60, 60), (230, 230, 230)),  # white tape on grey carpet
    ((200, 205, 210), (20, 20, 20)),  # black tape on pale tiles
    ((40, 140, 200), (90, 80, 60)),  # blue-grey painter's tape on orange wood
    ((150, 150, 150), (40, 200, 220)),  # yellow line on concrete
])
def test_tape_of_any_colour_on_any_floor_gives_its_centreline(floor: tuple[int, int, int],
                                                               tape: tuple[int, int, int]) -> None:
    image = _vertical_tape(_floor(floor), 160, 16, tape)
    found = _columns_found(image)
    assert len(found) == 1 and abs(int(found[0]) - 160) <= 1, found


def test_a_step_between_two_floors_is_not_a_line() -> None:
    image = _floor((60, 60, 60))
    image[:, 160:] = (220, 220, 220)
    assert len(_columns_found(image)) == 0


def test_a_grout_line_much_thinner_than_tape_is_left_out() -> None:
    image = _vertical_tape(_floor((200, 205, 210)), 100, 2, (60, 60, 60))
    image = _vertical_tape(image, 220, 16, (20, 20, 20))
    found = _columns_found(image)
    assert len(found) == 1 and abs(int(found[0]) - 220) <= 1, found


def test_a_faint_band_below_the_threshold_is_not_a_line() -> None:
    image = _vertical_tape(_floor((100, 100, 100)), 160, 16, (110, 110, 110))
    assert len(_columns_found(image)) == 0


def test_tape_crossing_the_frame_is_found_down_the_columns() -> None:
    image = _floor((60, 60, 60))
    image[190:196, :] = (230, 230, 230)
    edges = contrast_lines(image[120:], 120, HEIGHT, PARAMS)
    rows = np.flatnonzero(edges[:, 160]) + 120
    assert len(rows) == 1 and 191 <= rows[0] <= 194, rows


def test_widths_follow_the_perspective_to_the_bottom_row() -> None:
    widths = tape_widths(120, 120, HEIGHT, PARAMS)
    horizon = 0.2 * HEIGHT
    assert widths[-1] == pytest.approx(24.0)
    assert widths[0] == pytest.approx(24.0 * (120 - horizon) / (HEIGHT - 1 - horizon))
    flat = tape_widths(120, 120, HEIGHT, PreprocessParams(features="contrast", line_max_width_px=24))
    assert np.all(flat == 24.0)


def test_the_horizon_must_lie_above_the_roi() -> None:
    with pytest.raises(ValueError, match="horizon_fraction"):
        PreprocessParams(features="contrast", roi_top_fraction=0.5, horizon_fraction=0.6)


def test_a_light_mirrored_in_the_floor_is_a_spot_not_tape() -> None:
    image = _floor((90, 90, 90))
    cv2.circle(image, (80, 200), 9, (250, 250, 250), -1)
    image = _vertical_tape(image, 220, 16, (230, 230, 230))
    found = _columns_found(image)
    assert len(found) == 1 and abs(int(found[0]) - 220) <= 1, found


def test_a_piece_of_tape_the_frame_cuts_is_kept_where_a_spot_like_it_is_dropped() -> None:
    """A tape leaving the frame through a corner shows only a short piece (a tight turn, a low camera):
    as short and round as a spot, but cut by the frame's side or the ROI's top, so it stays tape."""
    image = _floor((90, 90, 90))
    cv2.line(image, (-6, 138), (24, 120), (230, 230, 230), 14)  # into the top-left corner
    cv2.circle(image, (200, 180), 10, (250, 250, 250), -1)  # the same size, whole in the frame
    edges = contrast_lines(image[120:], 120, HEIGHT, PARAMS)
    ys, xs = np.nonzero(edges)
    assert xs.size > 0 and np.all(xs < 40), sorted(set(xs.tolist()))


def test_a_near_dash_is_tape_where_a_spot_as_big_is_dropped() -> None:
    """A centre line's near dash, foreshortened by a low camera, is as short and fat as a spot of glare
    (shorter than two tape widths, its bounding box about square); its straight sides tell it from one."""
    row, width = 190, float(tape_widths(190, 1, HEIGHT, PARAMS)[0])
    half_h = int(round(0.65 * width))
    top, bottom = row - half_h, row + half_h
    top_half, bottom_half = (0.45 * float(tape_widths(y, 1, HEIGHT, PARAMS)[0]) for y in (top, bottom))
    dash = [(90 - top_half, top), (90 + top_half, top), (90 + bottom_half, bottom), (90 - bottom_half, bottom)]
    image = _floor((90, 90, 90))
    cv2.fillPoly(image, [np.round(np.array(dash)).astype(np.int32)], (230, 230, 230))  # narrower far away
    cv2.circle(image, (230, row), half_h, (230, 230, 230), -1)
    edges = contrast_lines(image[120:], 120, HEIGHT, PARAMS)
    ys, xs = np.nonzero(edges)
    assert np.any(xs < 140), "the dash was dropped"
    assert not np.any(xs > 180), "the spot was kept"


def test_a_spot_on_the_rois_top_row_is_judged_whole() -> None:
    """Glare straddling the ROI's top row is cut by the ROI, as tape running out of view is; the map
    is built a tape's width above the ROI too, so the spot is seen whole there and dropped."""
    image = _floor((90, 90, 90))
    top = Preprocessor(PARAMS).roi_top(HEIGHT)
    cv2.circle(image, (80, top + 1), 3, (250, 250, 250), -1)  # under a tape wide there
    image = _vertical_tape(image, 220, 16, (230, 230, 230))
    edges = Preprocessor(PARAMS)(image)
    xs = np.flatnonzero(edges[top:].any(axis=0))
    assert xs.size > 0 and np.all(np.abs(xs - 220) <= 2), sorted(set(xs.tolist()))
    cut = contrast_lines(image[top:], top, HEIGHT, PARAMS)  # no rows above: the ROI cuts the spot
    assert np.any(np.flatnonzero(cut.any(axis=0)) < 120), "without the rows above, the cut spot is kept"


@pytest.mark.parametrize(("floor", "piece"), [
    ((140, 148, 155), (40, 175, 215)),  # a worn piece of yellow line on concrete
    ((200, 205, 210), (20, 20, 20)),  # of black tape on pale tiles
    ((40, 140, 200), (160, 110, 60)),  # of blue painter's tape on orange wood
])
def test_a_worn_piece_of_coloured_or_dark_tape_is_kept_where_a_white_spot_is_dropped(
        floor: tuple[int, int, int], piece: tuple[int, int, int]) -> None:
    """Glare adds the light's white to the floor: it brightens and hardly moves the hue. A worn piece of
    tape as short and round as a spot, but of another hue or darker than the floor, is not glare."""
    image = _floor(floor)
    cv2.circle(image, (80, 200), 9, piece, -1)
    cv2.circle(image, (230, 200), 9, (250, 250, 250), -1)
    xs = np.flatnonzero(contrast_lines(image[120:], 120, HEIGHT, PARAMS).any(axis=0))
    assert np.any(np.abs(xs - 80) <= 9), "the worn piece was dropped as glare"
    assert not np.any(np.abs(xs - 230) <= 12), "the white spot was kept"
