"""Gray frames on the bus only when no preprocess option reads colour."""

from __future__ import annotations

from dataclasses import replace

from lanepilot.base.config import load_config
from lanepilot.base.schema.preprocess import PreprocessParams
from lanepilot.stages.capture.luma import colour_needed, gray_on_bus


def test_the_paper_pipeline_gets_gray_frames() -> None:
    assert gray_on_bus(load_config(None, preset="paper", camera="paper"))


def test_every_colour_reading_option_keeps_colour() -> None:
    assert colour_needed(PreprocessParams(features="color"))
    assert colour_needed(PreprocessParams(features="ridge", yellow_weight=1.0))
    # Ridges of the yellow channel are found only in a colour frame; on gray they would be skipped.
    assert colour_needed(PreprocessParams(features="ridge", yellow_ridge=True))
    assert colour_needed(PreprocessParams(features="ridge+canny", yellow_ridge=True))
    assert not colour_needed(PreprocessParams(features="canny", yellow_ridge=True))
    assert not colour_needed(PreprocessParams(features="ridge"))


def test_robust_and_tape_keep_colour_and_a_config_can_ask_for_it() -> None:
    assert not gray_on_bus(load_config(None, preset="robust", camera="dashcam"))
    assert not gray_on_bus(load_config(None, preset="robust", camera="tape"))
    paper = load_config(None, preset="paper", camera="paper")
    assert not gray_on_bus(replace(paper, bus=replace(paper.bus, gray_frames=False)))
