"""The tuning / reporting split of eval: fixed by path order per source, disjoint, and complete."""

from __future__ import annotations

from pathlib import Path

import pytest

from lanepilot.tools.evaluation.labels import FrameLabel, RowLabel
from lanepilot.tools.evaluation.runner import split_frames


def _frame(source: str, name: str) -> FrameLabel:
    return FrameLabel(Path(source) / name, source, "ego_lanes", 320, 240, (RowLabel(216, 10.0, 300.0),))


def test_each_source_splits_into_its_earlier_and_later_half() -> None:
    frames = [_frame("tape", f"video01_{i:03d}.png") for i in (8, 0, 4, 12, 16)]
    frames += [_frame("culane", f"{i:05d}.jpg") for i in (90, 0, 180, 270)]
    tune = split_frames(frames, "tune")
    report = split_frames(frames, "report")
    names = lambda fs, src: [f.image.name for f in fs if f.source == src]  # noqa: E731
    assert names(tune, "tape") == ["video01_000.png", "video01_004.png", "video01_008.png"]
    assert names(report, "tape") == ["video01_012.png", "video01_016.png"]
    assert names(tune, "culane") == ["00000.jpg", "00090.jpg"]
    assert names(report, "culane") == ["00180.jpg", "00270.jpg"]
    assert sorted(map(str, (f.image for f in tune + report))) == sorted(map(str, (f.image for f in frames)))
    assert split_frames(frames, "all") == frames


def test_unknown_split_is_refused() -> None:
    with pytest.raises(ValueError, match="split"):
        split_frames([], "odd")


def test_consecutive_frames_of_the_deeppicar_video(lane_data: Path) -> None:
    from lanepilot.tools.evaluation.labelled import image_size
    from lanepilot.tools.evaluation.labels import discover
    from lanepilot.tools.evaluation.runner import consecutive_frames

    tape = [f for f in discover(lane_data, image_size) if f.source == "tape"]
    every = consecutive_frames(tape)
    assert len(every) == 109, "the sequence folder's frames from the first labelled (000) to the last (108)"
    assert [p.name for p, _ in every[:2]] == ["video01_000_085.png", "video01_001_080.png"]
    labelled = [label for _, label in every if label is not None]
    assert len(labelled) == 28 and all(p.name == label.image.name for p, label in every if label is not None)
    report = consecutive_frames(split_frames(tape, "report"))
    assert report[0][0].name.startswith("video01_064_") and report[-1][0].name.startswith("video01_108_")
    assert len(report) == 108 - 64 + 1
