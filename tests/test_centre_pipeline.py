"""``--set lanes.model=centre`` end to end through the stage steps (issue 17): drawn frames of a centre
line that swings left and right, in Frame messages, through the very steps the stage processes run
(preprocess, hough, tracking), to the 1..99 value the serial stage writes.

The synthetic road source draws a lane pair only, so these frames are drawn here (centreline_scenes).
"""

from __future__ import annotations

import math

import pytest

from lanepilot.base.codec import Header
from lanepilot.base.config import AppConfig, load_config, parse_override
from lanepilot.base.messages import Frame, Steering
from lanepilot.base.protocol import position_to_value
from lanepilot.stages.hough.step import HoughStep
from lanepilot.stages.preprocess.step import PreprocessStep
from lanepilot.stages.tracking.step import TrackingStep
from tests.centreline_scenes import YELLOW, H, Painted, W, draw, horizon


def _config(*sets: str) -> AppConfig:
    overrides: dict[str, dict[str, object]] = {}
    for text in sets:
        section, key, value = parse_override(text)
        overrides.setdefault(section, {})[key] = value
    return load_config(camera="paper", overrides=overrides)


def _run(config: AppConfig, frames: int = 60) -> list[tuple[float, Steering]]:
    """(true line x at the ROI's top row, Steering) per frame; the line swings as when the car yaws."""
    pre = PreprocessStep(config.preprocess)
    hough = HoughStep(config.hough, config.lanes.model, config.lanes.centre_offset)
    track = TrackingStep(config.tracking, config.lanes.centre_offset)
    out = []
    for k in range(frames):
        swing = math.sin(2 * math.pi * k / 40)
        truth = Painted(160 + 40 * swing, 160 + 30 * swing, YELLOW, dash=(0.1, 0.08), phase=0.02 * k)
        image = draw([truth], config, seed=k)
        frame = Frame(header=Header(frame_id=k), width=W, height=H, channels=3, pixels=image.tobytes())
        edges = pre(Frame.decode(frame.encode()))
        steering = track(hough(edges))
        out.append((truth.x_at(edges.roi_top, horizon(config)), Steering.decode(steering.encode())))
    return out


def test_a_dashed_centre_line_steers_the_car() -> None:
    config = _config("lanes.model=centre")
    run = _run(config)
    driven = [(x, s) for x, s in run if not s.stop]
    assert len(driven) >= len(run) - 5  # stopped only until the line has been seen for 3 frames
    for x, steering in driven:
        assert steering.model == 1 and steering.position is not None
        assert steering.position_raw == pytest.approx(x, abs=2.0)  # the tracked line
        assert steering.position == pytest.approx(x, abs=4.0)  # the pair's position filter lags a swing as much
    values = [position_to_value(s.position, W) for _, s in driven]  # type: ignore[arg-type]
    assert min(values) < 45 < 55 < max(values)  # the command follows the line both ways


def test_the_offset_moves_the_command_not_the_line() -> None:
    offset = -0.01  # keep the line 3.2 px left of the image centre
    plain, shifted = _run(_config("lanes.model=centre"), 20), _run(_config("lanes.model=centre",
                                                                          f"lanes.centre_offset={offset}"), 20)
    for (_, a), (_, b) in zip(plain[5:], shifted[5:], strict=True):
        assert b.position == pytest.approx(a.position - offset * W, abs=0.5)  # type: ignore[operator]
        assert b.centre_offset == pytest.approx(offset * W)


def test_the_pair_model_finds_no_lane_in_a_centre_line_frame() -> None:
    """The default model looks for a pair: one line down the middle is no lane, so the car stays stopped."""
    run = _run(_config(), 20)
    assert all(s.stop and s.model == 0 and s.centre_slope is None for _, s in run)


def test_the_stage_processes_get_the_lane_model_and_offset_from_the_config() -> None:
    """The stage shells build their steps from the wiring table: ``[lanes]`` must reach hough and tracking."""
    from lanepilot.bus.wiring import BY_NAME

    config = _config("lanes.model=centre", "lanes.centre_offset=0.1")
    hough = BY_NAME["hough"].build_step(config)
    tracking = BY_NAME["tracking"].build_step(config)
    assert hough.lane_model == "centre" and hough.centre_offset == 0.1
    assert tracking.centre_offset == 0.1
