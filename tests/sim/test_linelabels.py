"""Single-line labels from the world's geometry: where a centre-line track's line (and edge) is in a frame.

On a straight the label's points are checked against a projection worked out here from the camera
model's numbers (focal length, principal point, distortion, mount), independent of ``View``, for the
Pi camera and the distorted wide lens; then against the rendered frame (the points lie on the paint);
then the rules: nearest first, labelled through the gaps between dashes, cut where the line leaves the
frame, an edge line for a centre+edge track, nothing for a pair track.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from lanepilot.sim.camerafile import load as load_camera
from lanepilot.sim.labels import place
from lanepilot.sim.linelabels import ROW_FRACTIONS, frame_labels, label_rows
from lanepilot.sim.render import CameraLook
from lanepilot.sim.sensor import SensorParams
from lanepilot.sim.trackfile import load_track, parse_track
from lanepilot.sim.world import World, WorldParams
from lanepilot.stages.capture.source import resize_to

CLEAN = CameraLook(noise_sigma=0.0, blur_sigma_px=0.0, vignette=0.0)
BARE = SensorParams(vignette=0.0, blur_sigma_px=0.0, read_noise=0.0, shot_noise=0.0, auto_exposure=False,
                    auto_white_balance=False, jpeg_quality=0)
POSES = [(0.0, 0.0), (0.05, 4.0), (-0.07, -6.0), (0.03, -9.0)]


def _straight(camera: str = "pi-v1", **marking: object) -> World:
    data = {"name": "line", "closed": False, "segments": [{"straight": 12.0}], "lane_model": "centre",
            "markings": [{"role": "centre", "offset_m": 0.0, **marking}], "floor": {"grain": 0.0, "blotch": 0.0}}
    return World(parse_track(data, "t.toml"), WorldParams(look=CLEAN, sensor=BARE, camera=camera, world="studio"),
                 None)


def _hand_projection(camera: str, s_m: float, lateral_m: float, heading_deg: float, offset_m: float,
                     row: float) -> float:
    """x at ``row`` (320x240) of the straight line y = ``offset_m`` seen by a car at (s, lateral, heading),
    from the model's numbers: rotate into the camera, divide, distort, scale; the row solved by bisection."""
    model = load_camera(camera)
    k, mount = model.intrinsics, model.mount
    scale = 320 / k.width
    f, cx, cy = k.f * scale, (k.cx + 0.5) * scale - 0.5, (k.cy + 0.5) * scale - 0.5
    psi, pitch = math.radians(heading_deg), math.radians(mount.pitch_deg)
    cam_x = s_m + mount.forward_m * math.cos(psi)
    cam_y = lateral_m + mount.forward_m * math.sin(psi)

    def pixel(x_world: float) -> tuple[float, float]:
        dx, dy = x_world - cam_x, offset_m - cam_y
        ahead = dx * math.cos(psi) + dy * math.sin(psi)
        left = -dx * math.sin(psi) + dy * math.cos(psi)
        xc = -left
        yc = -ahead * math.sin(pitch) + mount.height_m * math.cos(pitch)
        zc = ahead * math.cos(pitch) + mount.height_m * math.sin(pitch)
        xn, yn = xc / zc, yc / zc
        r2 = xn * xn + yn * yn
        d = 1 + k.k1 * r2 + k.k2 * r2 * r2
        return cx + f * xn * d, cy + f * yn * d

    near, far = cam_x + 0.05, cam_x + 4.0
    for _ in range(80):
        mid = 0.5 * (near + far)
        if pixel(mid)[1] > row:
            near = mid
        else:
            far = mid
    return pixel(0.5 * (near + far))[0]


@pytest.mark.parametrize("camera", ["pi-v1", "wide-low"])
@pytest.mark.parametrize(("lateral", "heading"), POSES)
def test_the_points_are_the_lines_hand_projection_on_a_straight(camera: str, lateral: float, heading: float) -> None:
    world = _straight(camera)
    place(world, 3.0, lateral, heading)
    points = frame_labels(world)["centre"]
    assert len(points) >= 5
    ys = [y for _, y in points]
    assert ys == sorted(ys, reverse=True), "nearest (lowest) row first"
    assert set(ys) <= set(label_rows(240))
    for x, y in points:
        assert abs(x - _hand_projection(camera, 3.0, lateral, heading, 0.0, y)) < 1.0, (x, y)


def test_the_points_lie_on_the_paint_in_the_rendered_frame() -> None:
    world = _straight()
    place(world, 3.0, 0.04, 3.0)
    frame = resize_to(world.render(0), 320, 240)[:, :, 0].astype(np.float64)
    points = frame_labels(world)["centre"]
    for x, y in points:
        row = frame[int(y)]
        on = row[int(round(x))]
        assert on > row[int(round(x)) - 25] + 60 and on > row[int(round(x)) + 25] + 60, (x, y)
    bright = [int(round(x)) for x, _ in points]
    centres = [float(np.average(np.arange(b - 8, b + 9), weights=np.clip(frame[int(y), b - 8:b + 9] - 140, 0, None)))
               for b, (_, y) in zip(bright, points, strict=True)]
    assert max(abs(c - x) for c, (x, _) in zip(centres, points, strict=True)) < 1.0


def test_points_in_the_gaps_between_dashes_are_labelled_too() -> None:
    world = _straight(dash_m=0.1, gap_m=0.15)
    place(world, 3.0, 0.0, 0.0)
    frame = resize_to(world.render(0), 320, 240)[:, :, 0].astype(np.float64)
    points = frame_labels(world)["centre"]
    assert len(points) == len(ROW_FRACTIONS)
    on_paint = [frame[int(y), int(round(x))] > frame[int(y), int(round(x)) + 30] + 60 for x, y in points]
    assert any(on_paint) and not all(on_paint), on_paint


def test_the_points_stop_where_the_line_leaves_the_frame() -> None:
    world = _straight()
    place(world, 3.0, -0.2, 45.0)  # turned hard left of the line: it runs out of the frame's right side
    points = frame_labels(world)["centre"]
    rows = label_rows(240)
    assert 1 <= len(points) < len(rows)
    assert all(0 <= x < 320 for x, _ in points)
    assert _hand_projection("pi-v1", 3.0, -0.2, 45.0, 0.0, rows[len(points)]) >= 320


def test_a_centre_and_edge_road_labels_both_lines_and_a_pair_track_none() -> None:
    world = World(load_track("duckietown"), WorldParams(look=CLEAN, sensor=BARE), None)
    place(world, 1.0, 0.0, 0.0)
    labels = frame_labels(world)
    assert set(labels) == {"centre", "edge"}
    for (xc, yc), (xe, ye) in zip(labels["centre"], labels["edge"], strict=False):
        assert yc == ye and xc < 160 < xe, "the yellow line left of the car, the white edge right"
    pair = World(load_track("oval"), WorldParams(), None)
    place(pair, 1.0, 0.0, 0.0)
    assert frame_labels(pair) == {}
