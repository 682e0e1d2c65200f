"""Accuracy floors on the labelled dev frames, per source, for the default eval preset.

Each floor is the rate the detector achieved when it was last tuned, minus one frame's worth, so any
regression of a frame or more fails here. Raise a floor when the detector gets better; never lower one
without saying why. No timing is asserted (shared machines make times noise).
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from lanepilot.base.config import load_config
from lanepilot.tools.evaluation.cli import DEFAULT_PRESET
from lanepilot.tools.evaluation.labelled import image_size
from lanepilot.tools.evaluation.labels import discover
from lanepilot.tools.evaluation.runner import camera_for, run_sources

# source: (both-lane k achieved, of n frames with both labelled), (all-labelled k, of n)
ACHIEVED = {
    "tusimple": ((10, 10), (10, 10)),
    "culane": ((49, 57), (49, 57)),
    "tape": ((18, 18), (30, 31)),
    "held-out-dashcam": ((7, 8), (7, 8)),  # labelled by the project, never tuned on
}
# The paper's pipeline as it is (preset and camera "paper"), measured for the record: it must not
# improve by accident either, since the paper preset is the paper's.
PAPER_BOTH = {"tusimple": (0, 10), "culane": (0, 57), "tape": (0, 18), "held-out-dashcam": (2, 8)}


def _data_dir() -> Path:
    """As the ``lane_data`` fixture finds it, for a module-scoped run (one detector pass for all tests)."""
    env = os.environ.get("LANEPILOT_DATA")
    path = Path(env) if env else Path(__file__).resolve().parents[2].parent / "shared" / "data" / "lanes"
    if not path.is_dir():
        pytest.skip(f"lane data not found at {path} (set LANEPILOT_DATA)")
    return path


@pytest.fixture(scope="module")
def runs() -> dict:
    frames = discover(_data_dir(), image_size)

    def configure(source: str):
        camera = camera_for(source, None)
        return camera, load_config(None, preset=DEFAULT_PRESET, camera=camera)

    return {run.source: run for run in run_sources(frames, configure)}


@pytest.mark.parametrize("source", sorted(ACHIEVED))
def test_both_lane_floor(runs: dict, source: str) -> None:
    (k, n), _ = ACHIEVED[source]
    summary = runs[source].summary
    assert summary.both.n == n
    floor = (k - 1) / n
    assert summary.both.rate >= floor, f"{source}: both lanes {summary.both.k}/{n}, floor {k - 1}/{n}"


@pytest.mark.parametrize("source", sorted(ACHIEVED))
def test_all_labelled_floor(runs: dict, source: str) -> None:
    _, (k, n) = ACHIEVED[source]
    summary = runs[source].summary
    assert summary.all_found.n == n
    assert summary.all_found.rate >= (k - 1) / n, f"{source}: {summary.all_found.k}/{n}, floor {k - 1}/{n}"


def test_lateral_error_is_recorded_for_every_both_lane_frame(runs: dict) -> None:
    for source in ACHIEVED:
        summary = runs[source].summary
        assert len(summary.errors) >= summary.both.k
        assert summary.error_p90 is not None


def test_paper_pipeline_as_it_is(lane_data: Path) -> None:
    frames = discover(lane_data, image_size)
    runs = {r.source: r for r in run_sources(frames, lambda s: ("paper", load_config(None, preset="paper")))}
    for source, (k, n) in PAPER_BOTH.items():
        both = runs[source].summary.both
        assert (both.k, both.n) == (k, n), f"paper preset on {source}: {both.k}/{both.n}"


# The tape video through the tracking stage: its labelled frames every fourth of the recording
# (``+tracking``, the tracker told they are four frames apart), and every frame (``+sequence``).
TRACKED_ALL_FOUND = {"tape+tracking": (19, 28), "tape+sequence": (24, 28)}


def test_tracking_floors_on_the_tape_video(lane_data: Path) -> None:
    frames = [f for f in discover(lane_data, image_size) if f.source == "tape"]
    camera = camera_for("tape", None)
    config = load_config(None, preset=DEFAULT_PRESET, camera=camera)
    runs = {r.source: r for r in run_sources(frames, lambda s: (camera, config), track=True)}
    for source, (k, n) in TRACKED_ALL_FOUND.items():
        found = runs[source].summary.all_found
        assert found.n == n and found.k >= k - 1, f"{source}: {found.k}/{found.n}, floor {k - 1}/{n}"
