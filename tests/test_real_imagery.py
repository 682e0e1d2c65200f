"""Real imagery: preprocess + hough with the dashcam camera profile on the six Udacity test images.

Single frames, no tracking: each image alone must give both lanes, on their own sides, with the lane
centre in the middle half of the frame. The images are read from the shared data folder
(``../shared/data/lanes`` beside the repository, or ``$LANEPILOT_DATA``), never copied into the repo.
"""

from __future__ import annotations

import os
import tomllib
from pathlib import Path

import cv2
import pytest

from lanepilot.stages.hough.core import HoughParams, detect_lanes
from lanepilot.stages.preprocess.core import Preprocessor, PreprocessParams, roi_top_row

REPO = Path(__file__).resolve().parents[1]
PROFILE = REPO / "lanepilot" / "cameras" / "dashcam.toml"
IMAGES = (
    "solidWhiteCurve.jpg",
    "solidWhiteRight.jpg",
    "solidYellowCurve.jpg",
    "solidYellowCurve2.jpg",
    "solidYellowLeft.jpg",
    "whiteCarLaneSwitch.jpg",
)


def _data_root() -> Path:
    env = os.environ.get("LANEPILOT_DATA")
    return Path(env) if env else REPO.parent / "shared" / "data" / "lanes"


IMAGE_DIR = _data_root() / "udacity_p1" / "test_images"


@pytest.fixture(scope="module")
def profile() -> tuple[tuple[int, int], Preprocessor, HoughParams]:
    with PROFILE.open("rb") as f:
        data = tomllib.load(f)
    size = (data["capture"]["width"], data["capture"]["height"])
    return size, Preprocessor(PreprocessParams(**data["preprocess"])), HoughParams(**data["hough"])


@pytest.mark.skipif(not IMAGE_DIR.is_dir(), reason=f"lane images not found at {IMAGE_DIR}")
@pytest.mark.parametrize("name", IMAGES)
def test_dashcam_profile_finds_both_lanes(
    name: str, profile: tuple[tuple[int, int], Preprocessor, HoughParams]
) -> None:
    (width, height), pre, hough = profile
    path = IMAGE_DIR / name
    image = cv2.imread(str(path))
    if image is None:
        pytest.skip(f"{path} is missing or unreadable")
    image = cv2.resize(image, (width, height), interpolation=cv2.INTER_AREA)

    found = detect_lanes(pre(image), hough)

    assert found.left is not None, f"{name}: no left lane ({found.n_segments} segments)"
    assert found.right is not None, f"{name}: no right lane ({found.n_segments} segments)"
    top = roi_top_row(height, pre.params)
    bottom = height - 1
    left_bottom, right_bottom = found.left.x_at(bottom), found.right.x_at(bottom)
    assert left_bottom < width / 2 < right_bottom, f"{name}: lanes on the wrong sides"
    assert found.left.x_at(top) < found.right.x_at(top) + 0.05 * width, f"{name}: lanes cross in the ROI"
    for row in (top, bottom):
        centre = 0.5 * (found.left.x_at(row) + found.right.x_at(row))
        assert width / 4 <= centre <= 3 * width / 4, f"{name}: lane centre {centre:.0f} at row {row}"
