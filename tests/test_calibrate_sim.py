"""``lanepilot calibrate`` makes a camera profile from frames of a straight: checked against the simulator's geometry.

The simulator knows where every tape is (``World.lines_at_row``) and how its camera is mounted, so
the horizon, lane width and tape width that calibrate measures on rendered frames of a straight can
be checked against the truth, and the profile it writes must let the detector find the tapes.
"""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from lanepilot.base.config import load_config
from lanepilot.sim.trackfile import load_track
from lanepilot.sim.world import World, WorldParams
from lanepilot.tools.camerafit import FEATURE_CHOICES, FLOOR_FREE, choose_features, fit_camera, unknown_camera
from lanepilot.tools.evaluation.detector import Detector

STRAIGHT = Path(__file__).parent / "sim" / "tracks" / "straight.toml"
WORKING = (320, 240)
# Poses on the straight a calibration drive would pass through: x along it, lateral offset, yaw.
POSES = ((1.0, 0.0, 0.0), (2.0, 0.03, 1.5), (3.0, -0.03, -1.5), (4.0, 0.015, 0.0), (5.0, -0.015, 0.8),
         (6.0, 0.0, -0.8))


@pytest.fixture(scope="module")
def drive() -> tuple[World, list[np.ndarray], list[tuple[float, float, float]]]:
    """Frames of the straight at the working size (as capture resizes), and the world that made them."""
    world = World(load_track(STRAIGHT), WorldParams(), None)
    frames = []
    for i, (x, y, yaw) in enumerate(POSES):
        world.place(x, y, math.radians(yaw))
        frames.append(cv2.resize(world.render(i), WORKING, interpolation=cv2.INTER_AREA))
    return world, frames, list(POSES)


def _truth_widths(world: World) -> tuple[float, float]:
    """Lane (tape centre to centre) and tape width at the bottom row, on the centred pose, from the geometry."""
    world.place(1.0, 0.0, 0.0)
    track = world.track
    offset, half_tape = track.line_offset_m, 0.5 * track.tape_width_m
    bottom = WORKING[1] - 1.0
    left, right = world.lines_at_row(bottom, (offset, -offset))
    assert left is not None and right is not None
    lane = abs(right - left)
    # The tape's edges cross the frame's side at the bottom row; seen higher up, scaled down to it.
    horizon = _truth_horizon(world)
    row = 0.5 * (horizon + bottom) + 40.0
    inner, outer = world.lines_at_row(row, (offset - half_tape, offset + half_tape))
    assert inner is not None and outer is not None
    return lane, abs(outer - inner) * (bottom - horizon) / (row - horizon)


def _truth_horizon(world: World) -> float:
    """The floor's horizon row at the working size: the principal row, up by the focal length times tan(pitch)."""
    cam = world.working
    mount, _ = world.mount_now()
    return cam.cy - cam.f * math.tan(math.radians(mount.pitch_deg))


def test_fit_measures_horizon_lane_and_tape_width(drive) -> None:
    world, frames, _ = drive
    config = unknown_camera(load_config(preset="lanepilot", camera="paper"))  # nothing known about this camera yet
    fit = fit_camera(config, frames)
    assert fit is not None and fit.frames_used >= len(frames) - 1
    assert fit.horizon_row == pytest.approx(_truth_horizon(world), abs=2.5)
    lane, tape = _truth_widths(world)
    assert fit.lane_width_px == pytest.approx(lane, rel=0.03)
    assert fit.tape_width_px is not None and fit.tape_width_px == pytest.approx(tape, rel=0.15)
    assert fit.vanishing_x == pytest.approx(0.5 * (WORKING[0] - 1), abs=6.0)


def test_calibrated_profile_finds_the_tapes(drive, tmp_path: Path) -> None:
    world, frames, poses = drive
    folder = tmp_path / "straight"
    folder.mkdir()
    for i, frame in enumerate(frames):
        cv2.imwrite(str(folder / f"frame_{i:03d}.png"), frame)
    profile = tmp_path / "newcar.toml"
    result = subprocess.run(
        [sys.executable, "-m", "lanepilot.cli", "calibrate", str(folder), "--preset", "lanepilot", "--car",
         "--samples", str(len(frames)), "--out", str(tmp_path / "overlay.png"), "--write-profile", str(profile)],
        capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert "horizon at row" in result.stdout, result.stdout
    config = load_config(preset="lanepilot", camera=str(profile))
    horizon = _truth_horizon(world) / (WORKING[1] - 1)
    assert config.hough.horizon_fraction == pytest.approx(horizon, abs=0.012)
    lane, tape = _truth_widths(world)
    low, high = config.hough.lane_width_range
    assert low * WORKING[0] < lane < high * WORKING[0]
    assert tape <= config.preprocess.line_max_width_px <= 1.3 * tape
    assert config.hough.lane_model == "curve" and config.hough.curve_max_bow > 0
    # The detector, set up by that profile alone, puts both tapes where the geometry says they are.
    detector = Detector(config)
    offset = world.track.line_offset_m
    for frame, (x, y, yaw) in zip(frames, poses, strict=True):
        world.place(x, y, math.radians(yaw))
        found = detector(frame)
        assert found.left is not None and found.right is not None
        seen = 0
        for row in np.arange(detector.roi_top(), WORKING[1], 10.0):  # a tape beyond the frame's side is not scored
            for line, truth in zip((found.left, found.right), world.lines_at_row(row, (offset, -offset)),
                                   strict=True):
                if truth is not None and 0 <= truth < WORKING[0]:
                    seen += 1
                    assert line.x_at(row) == pytest.approx(truth, abs=0.03 * WORKING[0])
        assert seen >= 6


@pytest.mark.parametrize(("world_name", "features"), [
    ("studio", {"features": "ridge", "ridge_polarity": "bright"}),  # white tape on grey
    ("wood", {"features": "color"}),  # grey-blue tape on orange wood, the DeepPiCar floor
    ("tiles", {"features": "ridge", "ridge_polarity": "dark"}),  # black tape beside dark grout lines
])
def test_calibration_picks_the_feature_map_of_the_floor(world_name: str, features: dict[str, str]) -> None:
    world = World(load_track(STRAIGHT), WorldParams(world=world_name), None)
    frames = []
    for i, (x, y, yaw) in enumerate(POSES):
        world.place(x, y, math.radians(yaw))
        frames.append(cv2.resize(world.render(i), WORKING, interpolation=cv2.INTER_AREA))
    config = unknown_camera(load_config(preset="lanepilot", camera="paper"))
    lane, _ = _truth_widths(world)
    # Of the floor-dependent maps, the one that suits the floor's tape wins.
    floor_maps = tuple(c for c in FEATURE_CHOICES if c != FLOOR_FREE)
    choice, fit = choose_features(config, frames, floor_maps)
    assert choice == features
    assert fit is not None and fit.horizon_row == pytest.approx(_truth_horizon(world), abs=2.5)
    assert fit.lane_width_px == pytest.approx(lane, rel=0.03)
    # With the floor-free contrast map among them, it is preferred where it finds the tapes in as many
    # frames (with and without its perspective); the geometry stays the floor map's, which did as well.
    floor_fit = fit
    choice, fit = choose_features(config, frames)
    assert choice in (FLOOR_FREE, features)
    assert fit == floor_fit
    contrast = fit_camera(dataclasses.replace(config, preprocess=dataclasses.replace(config.preprocess,
                                                                                     **FLOOR_FREE)), frames)
    assert contrast is not None and contrast.frames_used >= len(frames) // 2
    # The contrast map's lines meet a few px above the true horizon (3-4 px with the perspective guessed):
    # why calibrate keeps a floor map's geometry when one does as well.
    assert contrast.horizon_row == pytest.approx(_truth_horizon(world), abs=4.5)
    assert contrast.lane_width_px == pytest.approx(lane, rel=0.03)
    if choice == FLOOR_FREE:
        assert contrast.frames_found == len(frames)
