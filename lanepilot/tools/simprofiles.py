"""``python -m lanepilot.tools.simprofiles``: a detector camera profile for every simulated camera model.

Each camera model in ``sim/cameras`` (lens, mount, sensor) needs a detector profile (horizon, ROI,
lane and tape widths, bands). Rather than deriving them by hand, this drives the car a few metres
down the simulator's straight in the plain ``studio`` world, a few poses with small offsets and
yaws as a user's calibration drive would, and runs ``lanepilot calibrate``'s own measurement
(``--car``) on the frames at the working size, as capture resizes them. The feature map is the
default detector's floor-free ``contrast``, not one calibration picks: a camera model is driven on
every floor, and a map chosen on the studio's white tape (bright ridges) finds nothing of the tiles'
black tape or the wood's blue. The
result is written to ``lanepilot/cameras/sim-<model>.toml``; a test measures one camera again and
compares, so the committed profiles cannot drift from what calibrate measures.
"""

from __future__ import annotations

import argparse
import logging
import math
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from lanepilot.base.config import AppConfig, load_config
from lanepilot.tools.calibrate import Suggestion, calibrate_images, segments_of, toml_profile

log = logging.getLogger("simprofiles")

REPO = Path(__file__).resolve().parents[2]
STRAIGHT = REPO / "tests" / "sim" / "tracks" / "straight.toml"
PROFILES = REPO / "lanepilot" / "cameras"
WORLD = "studio"
PRESET = "lanepilot"
START_PROFILE = "paper"
"""Calibration starts knowing nothing about the camera: the paper's profile (half-frame ROI)."""
POSES: tuple[tuple[float, float, float], ...] = (
    (1.0, 0.0, 0.0), (2.0, 0.03, 1.5), (3.0, -0.03, -1.5), (4.0, 0.015, 0.0), (5.0, -0.015, 0.8),
    (6.0, 0.0, -0.8), (7.0, 0.02, 1.0), (8.0, -0.02, -1.0))
"""(x along the straight m, lateral offset m, yaw degrees): a drive that wobbles a little in the lane."""
COMMAND = "python -m lanepilot.tools.simprofiles"


@dataclass(frozen=True)
class Measured:
    """One camera model's calibration: the suggestion and the config it was measured with."""

    camera: str
    result: Suggestion
    config: AppConfig


def camera_names() -> list[str]:
    """The simulator's built-in camera models."""
    from lanepilot.sim.camerafile import names

    return names()


def drive_frames(camera: str, poses: tuple[tuple[float, float, float], ...] = POSES) -> list[np.ndarray]:
    """Frames of the straight through one camera model, at the working size (INTER_AREA, as capture)."""
    from lanepilot.sim.trackfile import load_track
    from lanepilot.sim.world import World, WorldParams

    world = World(load_track(STRAIGHT), WorldParams(camera=camera, world=WORLD, world_from_track=False), None)
    config = load_config(preset=PRESET, camera=START_PROFILE)
    size = (config.capture.width, config.capture.height)
    frames = []
    for i, (x, y, yaw) in enumerate(poses):
        world.place(x, y, math.radians(yaw))
        frames.append(cv2.resize(world.render(i), size, interpolation=cv2.INTER_AREA))
    return frames


def measure(camera: str, poses: tuple[tuple[float, float, float], ...] = POSES) -> Measured:
    """Calibrate's measurement (``--car``, the preset's own feature map) on one camera model's drive."""
    config = load_config(preset=PRESET, camera=START_PROFILE)
    frames = drive_frames(camera, poses)
    result, _ = calibrate_images(config, frames, segments_of(config, frames), car=True, auto_features=False)
    return Measured(camera, result, config)


def profile_text(measured: Measured) -> str:
    """The profile file: a header saying how it was made, then calibrate's own profile."""
    body = toml_profile(measured.result, measured.config, f"(the simulator's straight, camera model "
                                                          f"{measured.camera})")
    header = (f'# Camera profile "sim-{measured.camera}": the simulator\'s camera model "{measured.camera}" '
              f"(sim/cameras/{measured.camera}.toml),\n"
              f"# made by `lanepilot calibrate --car --features config` (its measurement, in process) from "
              f"{len(POSES)} frames of the\n"
              f"# simulator's straight in the {WORLD} world, poses with small offsets and yaws. Made by "
              f"`{COMMAND}`;\n"
              "# edit nothing here by hand: run it again (tests/test_simprofiles.py checks it agrees).\n")
    return header + body


def profile_path(camera: str) -> Path:
    return PROFILES / f"sim-{camera}.toml"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="simprofiles", description=__doc__.splitlines()[0])
    parser.add_argument("cameras", nargs="*", help="camera models (default: every built-in one)")
    parser.add_argument("--out", type=Path, default=PROFILES, help="folder to write sim-<model>.toml into")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(name)s: %(message)s")
    failed = 0
    for camera in args.cameras or camera_names():
        measured = measure(camera)
        fit = measured.result.fit
        if fit is None:
            log.error("%s: no camera fit (%s); no profile written", camera, "; ".join(measured.result.notes))
            failed += 1
            continue
        path = args.out / f"sim-{camera}.toml"
        path.write_text(profile_text(measured))
        log.info("%s: horizon row %.1f, lane %.1f px, tape %s px, features %s, %d/%d frames -> %s", camera,
                 fit.horizon_row, fit.lane_width_px, f"{fit.tape_width_px:.1f}" if fit.tape_width_px else "-",
                 measured.result.features, fit.frames_used, fit.frames, path)
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
