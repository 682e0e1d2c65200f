"""``lanepilot calibrate`` for a centre-line car measures where its line is while the car is centred on it,
checked against the simulator's geometry (``World.lines_at_row``) on a straight of a centre-line track."""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from lanepilot.base.config import AppConfig, load_config
from lanepilot.sim.trackfile import load_track
from lanepilot.sim.world import World, WorldParams
from lanepilot.tools.centrecalib import fit_centre
from lanepilot.tools.evaluation.detector import Detector

TRACK = Path(__file__).parent / "sim" / "tracks" / "centre-straight.toml"
WORKING = (320, 240)
STEPS = (0.6, 1.2, 1.8, 2.4, 3.0, 3.6, 4.2)
"""Metres along the straight; a calibration drive wanders a centimetre or so."""


def _config() -> AppConfig:
    config = load_config(preset="lanepilot", camera="sim-pi-v1")
    return dataclasses.replace(config, lanes=dataclasses.replace(config.lanes, model="centre"))


def _drive(lateral_m: float) -> tuple[list[np.ndarray], float]:
    """Frames of the straight with the car ``lateral_m`` left of the line, and the true offset."""
    world = World(load_track(TRACK), WorldParams(), None)
    row = Detector(_config()).roi_top()
    frames, truths = [], []
    for i, x in enumerate(STEPS):
        wobble = 0.01 * math.sin(1.7 * i)
        world.place(x, lateral_m + wobble, math.radians(0.6 * math.cos(1.3 * i)))
        frames.append(cv2.resize(world.render(i), WORKING, interpolation=cv2.INTER_AREA))
        (seen,) = world.lines_at_row(float(row), (0.0,))
        assert seen is not None
        truths.append(seen / WORKING[0] - 0.5)
    return frames, float(np.median(truths))


@pytest.mark.parametrize("lateral_m", [0.0, 0.06])
def test_the_measured_offset_is_where_the_geometry_puts_the_line(lateral_m: float) -> None:
    frames, truth = _drive(lateral_m)
    fit = fit_centre(_config(), frames)
    assert fit is not None and fit.frames_used >= len(frames) - 1
    assert abs(fit.centre_offset - truth) <= 0.015, (fit, truth)
    if lateral_m:
        assert truth >= 0.05, "a car left of its line sees it right of the image centre"


def test_calibrate_writes_the_offset_into_the_profile(tmp_path: Path) -> None:
    frames, truth = _drive(0.06)
    video = tmp_path / "straight.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 10, WORKING)
    for frame in frames:
        writer.write(frame)
    writer.release()
    profile = tmp_path / "centre-car.toml"
    result = subprocess.run([sys.executable, "-m", "lanepilot.cli", "calibrate", str(video), "--car",
                             "--camera", "sim-pi-v1", "--set", "lanes.model=centre", "--samples", str(len(frames)),
                             "--out", str(tmp_path / "overlay.png"), "--write-profile", str(profile)],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    assert "lanes.centre_offset = " in result.stdout, result.stdout
    written = load_config(preset="lanepilot", camera=str(profile)).lanes.centre_offset
    assert abs(written - truth) <= 0.02, (written, truth, result.stdout)
