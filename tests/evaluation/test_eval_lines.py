"""Single-line labels (issue 17): the format, the scorer on made-up labels, ``lanepilot eval`` on drawn
centre-line frames, and the project's own Duckietown labels checked against the paint they mark."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from lanepilot.cli import main
from lanepilot.tools.evaluation.labelled import image_size
from lanepilot.tools.evaluation.linelabels import (
    LINE_LABELS_DIR,
    LineLabel,
    discover_lines,
    load_line_file,
    split_lines,
)
from lanepilot.tools.evaluation.linescoring import LineResult, score_line
from lanepilot.tools.evaluation.scoring import FrameScore
from tests.centreline_scenes import GREEN, WHITE, YELLOW, H, Painted, config, draw, horizon

LABEL = LineLabel(Path("12.jpg"), "track", "centre", 640, 480, ((300.0, 470.0), (310.0, 400.0), (330.0, 300.0),
                                                               (350.0, 200.0)))
SCORED = (True, True, True, False)  # the last point lies above the ROI


def test_a_line_within_three_percent_at_every_scored_row_is_found() -> None:
    tol = 0.03 * 640  # 19.2 px
    score = score_line(LABEL, (300 + 19.0, 310 - 19.0, 330.0, None), SCORED)
    assert score.all_found is True and score.error_pct == pytest.approx(100 * 19 / 640)
    assert score_line(LABEL, (300 + tol + 0.5, 310.0, 330.0, 350.0), SCORED).all_found is False
    assert score_line(LABEL, (300.0, 310.0, None, 350.0), SCORED).all_found is False
    nothing = score_line(LABEL, (None,) * 4, SCORED)
    assert nothing.all_found is False and nothing.error_pct is None
    assert score_line(LABEL, (None,) * 4, (False,) * 4).all_found is None  # nothing to score
    assert (score.found_left, score.found_right, score.both) == (None, None, None)


def test_the_record_gives_each_labelled_row_the_predicted_and_labelled_x() -> None:
    score = FrameScore(None, None, None, True, 0.5)
    record = LineResult(LABEL, (301.04, 309.0, 331.0, None), SCORED, score, 1.0, "centre").record(Path("."))
    assert record["rows"]["470"] == {"x_center": 301.0, "label_x_center": 300.0, "scored": True}
    assert record["rows"]["200"] == {"x_center": None, "label_x_center": 350.0, "scored": False}
    assert record["line"] == "centre" and record["found"] is True and record["label_format"] == "centre_line"


@pytest.mark.parametrize(("text", "needle"), [
    ("[1, 2]", "an object"),
    ('{"a.jpg": []}', "'a.jpg'"),
    ('{"a.jpg": [[1, 2, 3]]}', "[x, y]"),
    ('{"a.jpg": [[1, "y"]]}', "[x, y]"),
    ("{", "not a JSON"),
])
def test_a_bad_label_file_names_the_file_and_the_image(tmp_path: Path, text: str, needle: str) -> None:
    path = tmp_path / "centre_line.json"
    path.write_text(text)
    with pytest.raises(ValueError) as info:
        load_line_file(path, tmp_path, "track", image_size)
    assert str(path) in str(info.value) and needle in str(info.value)


def _track(root: Path, lines: list[Painted], shift_px: float = 0.0) -> None:
    """Drawn frames of a centre-line track (640x480 images) and their label file, one wrong by ``shift_px``."""
    cfg = config()
    folder = root / "track"
    folder.mkdir()
    labels = {}
    for k, truth in enumerate(lines):
        image = draw([truth, Painted(truth.x_bottom + 260, truth.vp_x + 20, WHITE, width_px=5)], cfg, seed=k)
        cv2.imwrite(str(folder / f"{k}.png"), cv2.resize(image, (640, 480), interpolation=cv2.INTER_LINEAR))
        rows = np.linspace(H - 3, horizon(cfg) + 20, 6)  # nearest first
        shift = shift_px if k == 0 else 0.0
        labels[f"{k}.png"] = [[2 * truth.x_at(y, horizon(cfg)) + shift, 2 * y] for y in rows]
    (folder / "centre_line.json").write_text(json.dumps(labels))


LINES = [Painted(160, 160, YELLOW), Painted(190, 170, GREEN, dash=(0.1, 0.1)), Painted(130, 150, WHITE)]


def test_eval_scores_drawn_centre_line_frames(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    _track(tmp_path, LINES)
    out = tmp_path / "out"
    assert main(["eval", str(tmp_path), "--camera", "paper", "--out", str(out)]) == 0
    assert "track:centre" in capsys.readouterr().out
    results = json.loads((out / "results.json").read_text())
    assert results["lane_model"] == {"track:centre": "centre"}  # left at pair, the labels ask for centre
    summary = results["summary"]["track:centre"]
    assert summary["frames"] == 3 and summary["all_labelled_found"]["k"] == 3
    assert summary["error_pct"]["p90"] < 1.0
    for record in results["frames"]:
        assert len(record["rows"]) == 6 and record["found"] is True
        for row in record["rows"].values():
            if row["scored"]:
                assert abs(row["x_center"] - row["label_x_center"]) < 0.03 * 640
    assert not (out / "failures").exists() or not list((out / "failures").rglob("*.jpg"))


def test_eval_finds_a_wrong_label_and_draws_it(tmp_path: Path) -> None:
    _track(tmp_path, LINES, shift_px=40.0)
    out = tmp_path / "out"
    assert main(["eval", str(tmp_path), "--camera", "paper", "--set", "lanes.model=centre", "--out", str(out)]) == 0
    results = json.loads((out / "results.json").read_text())
    assert results["summary"]["track:centre"]["all_labelled_found"]["k"] == 2
    assert [p.name for p in (out / "failures").rglob("*.jpg")] == ["0.jpg"]


def test_the_pair_model_finds_no_centre_line_when_asked_for_it(tmp_path: Path) -> None:
    """``--set lanes.model=centre+edge`` is kept (not replaced by the labels' choice): its centre line is
    the left line of a lane, and a lone line right of the image centre is no left line."""
    _track(tmp_path, [Painted(250, 180, YELLOW)])
    out = tmp_path / "out"
    assert main(["eval", str(tmp_path), "--camera", "paper", "--set", "lanes.model=centre+edge",
                 "--out", str(out)]) == 0
    results = json.loads((out / "results.json").read_text())
    assert results["lane_model"]["track:centre"] == "centre+edge"
    assert results["summary"]["track:centre"]["all_labelled_found"]["k"] == 0


def _paint_at(image: np.ndarray, x: float, y: float) -> tuple[float, float]:
    """Saturation and value (HSV) of the pixels around a label point."""
    hsv = cv2.cvtColor(image[int(y) - 1:int(y) + 2, int(x) - 1:int(x) + 2], cv2.COLOR_BGR2HSV)
    return float(hsv[..., 1].mean()), float(hsv[..., 2].mean())


def test_the_duckietown_labels_lie_on_their_paint(lane_data: Path) -> None:
    """Every labelled point is on the paint it marks: yellow (saturated, bright) or white (pale,
    bright) against the mats (grey, dark), judged against the mat between the two lines."""
    folder = lane_data / "duckietown"
    if not folder.is_dir():
        pytest.skip(f"{folder} is missing")
    labels = discover_lines(folder, image_size)
    assert {(lab.image.name, lab.line) for lab in labels} == {
        (name, line) for name in ("dt-core_line_detector_test_image.jpg", "lib-dt-computer-vision_image0.jpg")
        for line in ("centre", "edge")}
    for label in labels:
        image = cv2.imread(str(label.image))
        (xc, yc), = [lab.points[0] for lab in labels if lab.image == label.image and lab.line == "centre"]
        (xe, _), = [lab.points[0] for lab in labels if lab.image == label.image and lab.line == "edge"]
        mat_s, mat_v = _paint_at(image, 0.5 * (xc + xe), yc)
        assert [y for _, y in label.points] == sorted((y for _, y in label.points), reverse=True)  # nearest first
        for x, y in label.points:
            s, v = _paint_at(image, x, y)
            assert v > mat_v + 40, (label.image.name, label.line, x, y)
            if label.line == "centre":
                assert s > mat_s + 60, (label.image.name, x, y)
            else:
                assert s < mat_s + 30, (label.image.name, x, y)  # white: no more colourful than the mat
    assert (LINE_LABELS_DIR / "duckietown" / "centre_line.json").is_file()


def test_eval_scores_the_duckietown_labels_as_a_source(lane_data: Path, tmp_path: Path) -> None:
    if not (lane_data / "duckietown").is_dir():
        pytest.skip("no Duckietown frames in the shared data")
    out = tmp_path / "out"
    assert main(["eval", str(lane_data), "--source", "duckietown", "--out", str(out)]) == 0
    results = json.loads((out / "results.json").read_text())
    assert set(results["summary"]) == {"duckietown:centre", "duckietown:edge"}
    assert results["lane_model"]["duckietown:centre"] == "centre+edge"
    assert all(results["summary"][run]["frames"] == 2 for run in results["summary"])
    assert {r["image"] for r in results["frames"]} == {
        "duckietown/dt-core_line_detector_test_image.jpg", "duckietown/lib-dt-computer-vision_image0.jpg"}


def test_a_source_toml_names_the_source_and_its_camera(tmp_path: Path) -> None:
    """As the simulator's label export writes a folder: ``source.toml`` and the line file, no ego lanes."""
    _track(tmp_path, LINES[:2])
    (tmp_path / "track" / "source.toml").write_text('name = "sim-centre"\ncamera = "tape"\n')
    # The export's pair labels of a centre-line track have no lane in them: no row of their own.
    empty = {"width": 640, "height": 480, "rows": {"432": {"x_left": None, "x_right": None}}}
    (tmp_path / "track" / "ego_lanes.jsonl").write_text(
        "".join(json.dumps({"image": f"{k}.png", **empty}) + "\n" for k in range(2)))
    out = tmp_path / "out"
    assert main(["eval", str(tmp_path), "--out", str(out)]) == 0
    results = json.loads((out / "results.json").read_text())
    assert results["camera"] == {"sim-centre:centre": "tape"}
    assert set(results["summary"]) == {"sim-centre:centre"}
    assert results["summary"]["sim-centre:centre"]["all_labelled_found"]["k"] == 2


def test_the_split_keeps_an_images_lines_together() -> None:
    labels = [LineLabel(Path(f"{k}.jpg"), "dt", line, 640, 480, ((1.0, 2.0),))
              for k in range(3) for line in ("centre", "edge")]
    tune, report = split_lines(labels, "tune"), split_lines(labels, "report")
    assert [(lab.image.name, lab.line) for lab in tune] == [
        ("0.jpg", "centre"), ("0.jpg", "edge"), ("1.jpg", "centre"), ("1.jpg", "edge")]
    assert [(lab.image.name, lab.line) for lab in report] == [("2.jpg", "centre"), ("2.jpg", "edge")]
    assert split_lines(labels, "all") == labels
    with pytest.raises(ValueError, match="split"):
        split_lines(labels, "half")
