"""Scoring on hand-made cases: perfect, off by a known amount, one side missing, unscorable points."""

from __future__ import annotations

from pathlib import Path

import pytest

from lanepilot.tools.evaluation.labels import FrameLabel, RowLabel
from lanepilot.tools.evaluation.scoring import Prediction, score_frame, summarize, wilson

WIDTH, HEIGHT = 1000, 500


def _label(rows: tuple[RowLabel, ...]) -> FrameLabel:
    return FrameLabel(Path("frame.png"), "test", "ego_lanes", WIDTH, HEIGHT, rows)


LABEL = _label(
    (
        RowLabel(450, 200.0, 800.0, lane_center_x=500.0),
        RowLabel(375, 300.0, 700.0, lane_center_x=500.0),
    )
)


def _shifted(dx_left: float, dx_right: float) -> Prediction:
    return Prediction(x_left=(200.0 + dx_left, 300.0 + dx_left), x_right=(800.0 + dx_right, 700.0 + dx_right))


def test_perfect_prediction() -> None:
    score = score_frame(LABEL, _shifted(0, 0))
    assert score.found_left and score.found_right and score.both and score.all_found
    assert score.error_pct == pytest.approx(0.0)
    assert not score.failed


def test_off_by_a_known_amount_within_tolerance() -> None:
    score = score_frame(LABEL, _shifted(20, 20))  # 2 % of the width, both lanes the same way
    assert score.both
    assert score.error_pct == pytest.approx(2.0)


def test_off_by_more_than_the_tolerance() -> None:
    score = score_frame(LABEL, _shifted(31, 0))  # 3.1 % > 3 %
    assert score.found_left is False and score.found_right is True
    assert score.both is False and score.failed
    assert score.error_pct == pytest.approx(1.55)


def test_tolerance_applies_at_every_row() -> None:
    prediction = Prediction(x_left=(200.0, 340.0), x_right=(800.0, 700.0))  # fine below, 4 % off above
    assert score_frame(LABEL, prediction).found_left is False


def test_one_side_missing() -> None:
    score = score_frame(LABEL, Prediction(x_left=(200.0, 300.0), x_right=(None, None)))
    assert score.found_left is True and score.found_right is False
    assert score.both is False
    assert score.error_pct is None


def test_points_extrapolated_outside_the_image_are_not_scored() -> None:
    label = _label(
        (
            RowLabel(450, -40.0, 800.0, left_extrapolated=True, lane_center_x=380.0),
            RowLabel(375, 60.0, 700.0, lane_center_x=380.0),
        )
    )
    score = score_frame(label, Prediction(x_left=(123.0, 60.0), x_right=(800.0, 700.0)))
    assert score.found_left is True  # only the row inside the image is scored


def test_single_labelled_side_counts_for_all_found_not_both() -> None:
    label = _label((RowLabel(450, None, 800.0), RowLabel(375, None, 700.0)))
    score = score_frame(label, Prediction(x_left=(None, None), x_right=(800.0, 700.0)))
    assert score.found_left is None and score.found_right is True
    assert score.both is None and score.all_found is True


def test_wilson_interval() -> None:
    assert wilson(0, 0).rate is None
    zero = wilson(0, 10)
    assert zero.low == 0.0 and zero.high == pytest.approx(0.2775, abs=1e-4)
    full = wilson(10, 10)
    assert full.low == pytest.approx(0.7225, abs=1e-4) and full.high == 1.0 >= full.rate
    half = wilson(5, 10)
    assert (half.low, half.high) == (pytest.approx(0.2366, abs=1e-4), pytest.approx(0.7634, abs=1e-4))
    with pytest.raises(ValueError):
        wilson(3, 2)


def test_summarize() -> None:
    scores = [
        score_frame(LABEL, _shifted(0, 0)),
        score_frame(LABEL, _shifted(10, 10)),
        score_frame(LABEL, _shifted(100, 0)),
        score_frame(LABEL, Prediction(x_left=(None, None), x_right=(800.0, 700.0))),
    ]
    summary = summarize("test", scores, ms=[1.0, 2.0, 3.0, 4.0])
    assert summary.frames == 4
    assert (summary.both.k, summary.both.n) == (2, 4)
    assert (summary.left.k, summary.right.k) == (2, 4)
    assert summary.errors == pytest.approx((0.0, 1.0, 5.0))
    assert summary.error_max == pytest.approx(5.0)
    assert summary.ms_per_frame == pytest.approx(2.5)
