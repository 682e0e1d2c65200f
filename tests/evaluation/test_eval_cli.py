"""``lanepilot eval`` end to end: the labelled mode on one source, the video mode on a real clip."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import pytest

from lanepilot.cli import build_parser, main
from lanepilot.tools.evaluation.video import summarize_video


def test_eval_is_a_subcommand() -> None:
    args = build_parser().parse_args(["eval", "some/folder", "--preset", "paper", "--no-track"])
    assert args.command == "eval" and args.path == Path("some/folder") and not args.track


def test_labelled_mode_writes_the_folder(lane_data: Path, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "out"
    code = main(["eval", str(lane_data), "--source", "tusimple", "--out", str(out)])
    assert code == 0
    table = capsys.readouterr().out
    assert "tusimple" in table and "both lanes" in table
    results = json.loads((out / "results.json").read_text())
    assert results["preset"] == "lanepilot" and results["camera"] == {"tusimple": "tusimple"}
    summary = results["summary"]["tusimple"]
    assert summary["frames"] == 10 and summary["both_lanes"]["n"] == 10
    assert 0.0 <= summary["both_lanes"]["low"] <= summary["both_lanes"]["rate"] <= summary["both_lanes"]["high"]
    records = results["frames"]
    assert len(records) == 10
    for record in records:
        assert (lane_data / record["image"]).is_file()
        assert set(record["rows"]) == {"259", "216"}
        for row in record["rows"].values():
            assert {"x_left", "x_right"} <= row.keys()
    failures = [r for r in records if r["all_labelled_found"] is False]
    overlays = list((out / "failures").rglob("*.jpg")) if failures else []
    assert len(overlays) == len(failures)
    assert (out / "errors.png").stat().st_size > 0


def test_paper_preset_stays_selectable(lane_data: Path, tmp_path: Path) -> None:
    out = tmp_path / "paper"
    assert main(["eval", str(lane_data), "--preset", "paper", "--camera", "paper", "--source", "tusimple",
                 "--out", str(out)]) == 0
    results = json.loads((out / "results.json").read_text())
    assert results["camera"] == {"tusimple": "paper"}


def test_video_mode(lane_data: Path, tmp_path: Path) -> None:
    video = lane_data / "udacity_p1" / "test_videos" / "solidWhiteRight.mp4"
    if not video.is_file():
        pytest.skip(f"{video} is missing")
    out = tmp_path / "video"
    assert main(["eval", "--video", str(video), "--out", str(out)]) == 0
    data = json.loads((out / "video.json").read_text())
    (result,) = data["videos"]
    assert result["frames"] == 221 and len(result["frames_detail"]) == 221
    # The targets for these clips: both lanes in 98 % of frames, no lost run over 8 frames.
    assert result["both_rate"] >= 0.98
    assert result["longest_lost_run"] <= 8
    annotated = cv2.VideoCapture(str(out / "solidWhiteRight_annotated.mp4"))
    try:
        assert int(annotated.get(cv2.CAP_PROP_FRAME_COUNT)) == 221
    finally:
        annotated.release()


def test_video_summary_on_hand_made_outcomes() -> None:
    ok = [True, True, False, False, False, True, False, True]
    positions = [100.0, 104.0, None, None, None, 110.0, None, 108.0]
    summary = summarize_video("clip", ok, positions, [1.0] * 8, width=200)
    assert summary.both == 4 and summary.frames == 8
    assert summary.longest_lost == 3
    assert summary.jitter_mean_pct == pytest.approx(2.0)  # only 100 -> 104 is frame to frame: 4 px of 200


def test_missing_data_folder_is_a_clean_error(tmp_path: Path) -> None:
    assert main(["eval", str(tmp_path / "nowhere"), "--out", str(tmp_path / "o")]) == 2
