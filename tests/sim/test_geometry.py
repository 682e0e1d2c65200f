"""The simulated camera against the real detector: straight lanes at known poses, curves to each side.

Rendering, preprocess, Hough and tracking run in-process here (their pure cores, with the paper
preset); the closed loop with real processes is in test_closed_loop.py.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from lanepilot.base.config import load_config
from lanepilot.sim.camera import Intrinsics, Mount, Pose, View
from lanepilot.sim.mounting import lane_lines_in_image
from lanepilot.sim.trackfile import parse_track
from lanepilot.sim.world import World, WorldParams
from lanepilot.stages.capture.source import resize_to
from lanepilot.stages.hough.core import detect_lanes
from lanepilot.stages.preprocess.core import preprocess

CONFIG = load_config(preset="paper")
ROI_TOP = 120
LEFT_BAND = CONFIG.hough.left_band_deg
RIGHT_BAND = CONFIG.hough.right_band_deg
MAX_ERROR_PX = 8.0
"""Stated error of the detector's position on a straight lane, per frame: 8 px at 320x240, 2.3 cm at
the ROI's top row 0.88 m ahead (measured: within 4.5 px for offsets up to 3 cm, 7.5 px at 6 cm)."""
MEAN_ERROR_PX = {0.0: 3.0, 0.03: 3.0, 0.06: 7.0}
"""Mean over six frames, by offset: 6 cm off centre the far line is short and its fit pulls the
midpoint towards the centre by up to about 6 px (1.7 cm)."""


def _world(segments: list[dict[str, float]]) -> World:
    return World(parse_track({"name": "t", "closed": False, "segments": segments}, "test"), WorldParams(), None)


def _detect(world: World, index: int):  # type: ignore[no-untyped-def]
    small = resize_to(world.render(index), CONFIG.capture.width, CONFIG.capture.height)
    return detect_lanes(preprocess(small, CONFIG.preprocess), CONFIG.hough)


@pytest.mark.parametrize("lateral", [-0.08, -0.05, 0.0, 0.05, 0.08])
@pytest.mark.parametrize("heading", [-5.0, 0.0, 5.0])
def test_default_mount_puts_the_lines_in_the_papers_bands(lateral: float, heading: float) -> None:
    left, right = lane_lines_in_image(Mount(), 0.275, lateral, heading)
    assert left.angle_deg is not None and LEFT_BAND[0] <= left.angle_deg <= LEFT_BAND[1], left
    assert right.angle_deg is not None and RIGHT_BAND[0] <= right.angle_deg <= RIGHT_BAND[1], right
    if lateral == 0 and heading == 0:
        assert left.rows >= 45 and right.rows >= 45, "centred, both lines span over a third of the ROI"
        assert left.angle_deg == pytest.approx(-right.angle_deg) and 37 < right.angle_deg < 42


def test_camera_model_is_the_pi_camera_and_projects_consistently() -> None:
    k = Intrinsics.pi_camera_v1()
    assert (k.width, k.height) == (640, 480)
    assert 2 * math.degrees(math.atan(320 / k.f)) == pytest.approx(53.5, abs=0.05)
    assert k.vfov_deg == pytest.approx(41.4, abs=0.3)
    view = View.of(Pose(1.0, 2.0, 0.3), Mount(), k)
    floor = np.array([[2.5, 2.4], [1.8, 1.9], [3.0, 3.1]])
    uv, depth = view.project_floor(floor)
    back, hits = view.pixel_to_floor(uv)
    assert np.all(depth > 0) and np.all(hits)
    np.testing.assert_allclose(back, floor, atol=1e-9)
    h = view.floor_homography()
    p = h @ np.column_stack([floor, np.ones(3)]).T
    np.testing.assert_allclose((p[:2] / p[2]).T, uv, atol=1e-6)
    assert Mount().lookahead_m == pytest.approx(0.882, abs=0.005)


@pytest.mark.parametrize("lateral", [-0.06, -0.03, 0.0, 0.03, 0.06])
@pytest.mark.parametrize("heading", [-4.0, 0.0, 4.0])
def test_straight_lane_gives_the_expected_position(lateral: float, heading: float) -> None:
    """The detector's midpoint at the ROI's top row matches the lane centre's projection there."""
    world = _world([{"straight": 12.0}])
    errors = []
    for i in range(6):
        world.place(1.0 + 0.3 * i, lateral, math.radians(heading))
        found = _detect(world, i)
        assert found.left is not None and found.right is not None, (lateral, heading, i)
        position = 0.5 * (found.left.x_at(ROI_TOP) + found.right.x_at(ROI_TOP))
        truth = world.truth_center()
        assert truth is not None
        errors.append(position - truth)
    assert max(abs(e) for e in errors) <= MAX_ERROR_PX, errors
    assert abs(float(np.mean(errors))) <= MEAN_ERROR_PX[abs(lateral)], errors
    expected = 159.5 + 317.43 * math.tan(math.radians(heading)) + lateral * 317.43 * math.sin(math.radians(14)) / 0.22
    assert truth == pytest.approx(expected, abs=3.0), "the truth itself follows the pinhole model"


def test_offsets_move_the_position_the_right_way() -> None:
    world = _world([{"straight": 12.0}])
    positions = []
    for lateral in (-0.06, 0.0, 0.06):
        world.place(2.0, lateral, 0.0)
        found = _detect(world, 0)
        positions.append(0.5 * (found.left.x_at(ROI_TOP) + found.right.x_at(ROI_TOP)))
    assert positions[0] < positions[1] - 10 < positions[2] - 20, "left of centre: lane appears to the right"


@pytest.mark.parametrize(("arc", "side"), [(90.0, "left"), (-90.0, "right")])
def test_curve_gives_the_expected_side(arc: float, side: str) -> None:
    """Driving into a 3 m curve along the lane centre, tracking's position moves to the curve's side."""
    from lanepilot.stages.lanes import Line
    from lanepilot.stages.tracking.core import LaneTracker

    world = _world([{"straight": 4.0}, {"arc": arc, "radius": 3.0}])
    tracker = LaneTracker(CONFIG.tracking, CONFIG.capture.width, CONFIG.capture.height, ROI_TOP)
    out = None
    for i, s in enumerate(np.arange(2.0, 4.6, 0.05)):
        j = world.line.index_of(float(s))
        world.place(float(world.line.x[j]), float(world.line.y[j]), float(world.line.psi[j]))
        found = _detect(world, i)
        out = tracker.update(found.left and Line(found.left.slope, found.left.intercept),
                             found.right and Line(found.right.slope, found.right.intercept))
    assert out is not None and out.position_raw is not None and not out.stop
    truth = world.truth_center()
    assert truth is not None
    if side == "left":
        assert out.position_raw < 140 and truth < 140
    else:
        assert out.position_raw > 180 and truth > 180
