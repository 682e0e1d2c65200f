"""Label loaders on the real files in ../shared/data/lanes, and ego-row derivation on hand-made lanes."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from lanepilot.tools.evaluation.labelled import image_size
from lanepilot.tools.evaluation.labels import (
    EGO_FILE,
    HELD_OUT_FILE,
    discover,
    ego_rows,
    group_by_source,
    load_culane,
    load_ego_lanes,
    load_tusimple,
    scoring_rows,
    source_of,
)

TUSIMPLE = "tusimple_sergey512"
CULANE_CLIP = Path("culane_sgadgil") / "driver_161_90frame" / "06030819_0755.MP4"


def _by_key(frames):
    return {f.key: f for f in frames}


def _assert_rows_match(raw, reference, tol_px: float) -> None:
    assert [r.y for r in raw.rows] == [r.y for r in reference.rows]
    for got, want in zip(raw.rows, reference.rows, strict=True):
        for side in ("x_left", "x_right"):
            g, w = getattr(got, side), getattr(want, side)
            assert (g is None) == (w is None), f"{raw.image}: {side} at y={got.y}: {g} vs {w}"
            if g is not None:
                assert g == pytest.approx(w, abs=tol_px), f"{raw.image}: {side} at y={got.y}"


def test_ego_lanes_file(lane_data: Path) -> None:
    frames = load_ego_lanes(lane_data / EGO_FILE)
    assert len(frames) == 101
    counts = {source: len(group) for source, group in group_by_source(frames).items()}
    assert counts == {"culane": 60, "tape": 31, "tusimple": 10}
    road = [f for f in frames if f.source in ("culane", "tusimple")]
    assert sum(f.both_labelled for f in road) == 67  # the README: 67 of the 70 road frames
    for frame in frames:
        assert frame.image.is_file(), frame.image
        assert tuple(r.y for r in frame.rows) == scoring_rows(frame.height)
    tape = [f for f in frames if f.source == "tape"]
    in_sequences = [f for f in tape if "frames" in f.image.parts]
    stills = [f for f in tape if "frames" not in f.image.parts]
    assert in_sequences and stills, "tape frames of both kinds, or the two checks below check nothing"
    assert all(f.sequence for f in in_sequences)
    assert not any(f.sequence for f in stills)


def test_tusimple_loader_matches_ego_lanes(lane_data: Path) -> None:
    reference = _by_key(load_ego_lanes(lane_data / EGO_FILE))
    frames = load_tusimple(lane_data / TUSIMPLE / "label_data_512x288.json", lane_data, image_size)
    assert len(frames) == 10
    for frame in frames:
        assert frame.label_format == "tusimple"
        assert (frame.width, frame.height) == (512, 288)
        _assert_rows_match(frame, reference[frame.key], tol_px=0.2)


def test_tusimple_official_labels_are_scaled_to_the_image(lane_data: Path) -> None:
    reference = _by_key(load_ego_lanes(lane_data / EGO_FILE))
    frames = load_tusimple(lane_data / TUSIMPLE / "label_data_1280x720_official.json", lane_data, image_size)
    assert len(frames) == 10
    for frame in frames:
        assert frame.label_format == "tusimple-scaled"
        # The README: official * 0.4 matches the downscaled labels within 0.4 px; rounding adds a little.
        _assert_rows_match(frame, reference[frame.key], tol_px=1.0)


def test_culane_loader_matches_ego_lanes(lane_data: Path) -> None:
    reference = _by_key(load_ego_lanes(lane_data / EGO_FILE))
    paths = sorted((lane_data / CULANE_CLIP).glob("*.lines.txt"))
    assert len(paths) == 60
    empty = 0
    for path in paths:
        frame = load_culane(path, lane_data, image_size)
        assert frame is not None and frame.source == "culane"
        empty += not frame.labelled("left") and not frame.labelled("right")
        _assert_rows_match(frame, reference[frame.key], tol_px=0.2)
    assert empty == 3


def test_discover_keeps_one_label_per_frame(lane_data: Path) -> None:
    frames = discover(lane_data, image_size)
    assert len(frames) == 101 + 8  # the shared labels and the project's held-out ones
    assert len({f.key for f in frames}) == 109
    assert {f.label_format for f in frames} == {"ego_lanes"}
    assert sum(f.source == "held-out-dashcam" for f in frames) == 8


def test_held_out_labels_match_their_images(lane_data: Path) -> None:
    # Each record's size is its image's, both ego lanes at both rows, and the centre is their midpoint.
    frames = load_ego_lanes(HELD_OUT_FILE, lane_data)
    assert len(frames) == 8
    for frame in frames:
        assert image_size(frame.image) == (frame.width, frame.height)
        assert frame.both_labelled
        for row in frame.rows:
            assert row.x_left is not None and row.x_right is not None
            assert 0 < row.x_left < frame.width / 2 < row.x_right < frame.width
            assert row.lane_center_x == pytest.approx(0.5 * (row.x_left + row.x_right), abs=0.06)


def test_discover_without_ego_file_prefers_labels_in_image_coordinates(lane_data: Path, tmp_path: Path) -> None:
    (tmp_path / TUSIMPLE).symlink_to(lane_data / TUSIMPLE, target_is_directory=True)
    frames = discover(tmp_path, image_size)
    assert len(frames) == 10
    assert {f.label_format for f in frames} == {"tusimple"}
    assert {f.source for f in frames} == {"tusimple"}


def test_source_names() -> None:
    assert source_of("tusimple_sergey512/clips/a/20.jpg") == "tusimple"
    assert source_of("culane_sgadgil/x.jpg") == "culane"
    assert source_of("deeppicar/frames/video01_000_085.png") == "tape"
    assert source_of("udacity_advanced/test_images/test1.jpg") == "held-out-dashcam"
    assert source_of("mytrack/0001.png") == "mytrack"


def test_ego_rows_interpolates_extrapolates_and_picks_the_nearest_lanes() -> None:
    width, height = 400, 200  # scoring rows 180 and 150
    ys = np.arange(100.0, 171.0, 10.0)  # labels stop short at y=170: row 180 is extrapolated
    lanes = [
        np.column_stack([20.0 + 0.0 * ys, ys]),  # far left (x=20), not ego
        np.column_stack([300.0 - ys, ys]),  # ego left: x = 300 - y
        np.column_stack([100.0 + ys, ys]),  # ego right: x = 100 + y
        np.column_stack([390.0 + 0.0 * ys, ys]),  # far right, not ego
    ]
    lower, upper = ego_rows(lanes, width, height)
    assert (lower.y, upper.y) == (180, 150)
    assert upper.x_left == pytest.approx(150.0) and upper.x_right == pytest.approx(250.0)
    assert not upper.left_extrapolated and not upper.right_extrapolated
    assert lower.x_left == pytest.approx(120.0) and lower.x_right == pytest.approx(280.0)
    assert lower.left_extrapolated and lower.right_extrapolated
    assert lower.lane_center_x == pytest.approx(200.0)


def test_ego_rows_with_one_side_only() -> None:
    ys = np.arange(100.0, 200.0, 10.0)
    lower, upper = ego_rows([np.column_stack([300.0 - ys, ys])], 400, 200)
    assert lower.x_left is not None and lower.x_right is None and lower.lane_center_x is None
