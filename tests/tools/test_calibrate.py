"""``lanepilot calibrate``: bands and ROI suggested from real segments, the overlay, and the profile it writes."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np

from lanepilot.base.config import load_config
from lanepilot.tools.calibrate import segment_angles


def _calibrate(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "lanepilot.cli", "calibrate", *args], capture_output=True, text=True,
                          timeout=120)


def _band(out: str, side: str) -> tuple[float, float]:
    low, high = re.search(rf"hough\.{side}_band_deg = \[(-?[\d.]+), (-?[\d.]+)\]", out).groups()  # type: ignore[union-attr]
    return float(low), float(high)


def test_angles_follow_the_project_convention() -> None:
    angles, lengths = segment_angles(np.array([[0, 100, 100, 0], [100, 0, 0, 100], [0, 0, 100, 100]]))
    assert np.allclose(angles, [-45, -45, 45]) and np.allclose(lengths, 100 * np.sqrt(2))


def test_synthetic_road_bands_roi_overlay_and_profile(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text("[hough]\nleft_band_deg = [-80.0, -70.0]\nright_band_deg = [70.0, 80.0]\n")
    profile, png = tmp_path / "cam.toml", tmp_path / "overlay.png"
    result = _calibrate("synthetic", "--config", str(bad), "--out", str(png), "--write-profile", str(profile))
    assert result.returncode == 0, result.stderr
    left, right = _band(result.stdout, "left"), _band(result.stdout, "right")
    assert left[0] < -37 < left[1] and right[0] < 37 < right[1], result.stdout
    assert -50 <= left[0] and right[1] <= 55, "tight around the road's ~37 degree lines"
    vp_y = float(re.search(r"vanishing point at \(([\d.]+), ([\d.]+)\)", result.stdout).group(2))  # type: ignore[union-attr]
    assert 95 <= vp_y <= 130, "the synthetic horizon is near mid-frame"
    image = cv2.imread(str(png))
    assert image.shape == (240, 320, 3)
    yellow = (image[..., 2] > 200) & (image[..., 1] > 180) & (image[..., 0] < 80)
    assert yellow.sum() > 300, "the ROI outline is drawn"
    config = load_config(camera=str(profile))
    assert config.hough.left_band_deg == left and config.hough.right_band_deg == right
    saved = _calibrate("synthetic", "--config", str(bad), "--out", str(png), "--save")
    assert saved.returncode == 0 and load_config(bad).hough.left_band_deg == left


def test_real_dashcam_image(lane_data: Path, tmp_path: Path) -> None:
    image = lane_data / "udacity_p1" / "test_images" / "solidWhiteRight.jpg"
    result = _calibrate(str(image), "--camera", "dashcam", "--out", str(tmp_path / "o.png"))
    assert result.returncode == 0, result.stderr
    left, right = _band(result.stdout, "left"), _band(result.stdout, "right")
    assert left[0] < -35 < left[1] and right[0] < 31 < right[1], result.stdout
