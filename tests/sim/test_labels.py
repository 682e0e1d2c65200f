"""Labels from the world's geometry: they must be where the tape is, in the frame the capture stage gets.

On a straight, clean floor (no sensor noise, blur, vignetting or auto exposure) the label of each
tape at a row is checked, for every camera model (the wide ones with barrel distortion too), against
(a) the tape's centre found in the rendered frame itself, after the same resize the capture stage
does, and (b) a projection worked out here from the mount, focal length and distortion coefficients,
independent of ``View``. Then the rules of the format: null out of view and in gaps, flagged past
the edge.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from lanepilot.sim.camerafile import names as camera_names
from lanepilot.sim.labels import Labeller, place, scoring_rows
from lanepilot.sim.render import CameraLook
from lanepilot.sim.sensor import SensorParams
from lanepilot.sim.trackfile import parse_track
from lanepilot.sim.world import World, WorldParams
from lanepilot.stages.capture.source import resize_to

CLEAN = CameraLook(noise_sigma=0.0, blur_sigma_px=0.0, vignette=0.0)
BARE = SensorParams(vignette=0.0, blur_sigma_px=0.0, read_noise=0.0, shot_noise=0.0, auto_exposure=False,
                    auto_white_balance=False, jpeg_quality=0)
SIDE_MARGIN_PX = 40.0
"""Under a wide lens, the label's centre is compared with the frame's only this far from its sides."""
POSES = [(0.0, 0.0), (0.06, 4.0), (-0.08, -6.0), (0.03, -10.0), (-0.05, 10.0)]
"""(lateral m, heading deg): a centred car, and off-centre and turned ones as a real car drives."""


def _straight(camera: str = "pi-v1", **extra: object) -> World:
    data = {"name": "straight", "closed": False, "segments": [{"straight": 12.0}],
            "floor": {"grain": 0.0, "blotch": 0.0}, **extra}
    return World(parse_track(data, "test"), WorldParams(look=CLEAN, sensor=BARE, camera=camera, world="studio"),
                 None)


def _frame(world: World, index: int = 0) -> np.ndarray:
    """The frame as the capture stage gets it: rendered, then resized to the working size."""
    k = world.working
    return resize_to(world.render(index), k.width, k.height)[:, :, 0].astype(np.float64)


def _tape_centre_in_image(row: np.ndarray, guess: float) -> float | None:
    """The tape's centre in one image row: the midpoint of its two half-height edges near ``guess``."""
    floor = float(np.median(row))
    lo, hi = max(1, int(guess) - 40), min(len(row) - 2, int(guess) + 40)
    peak = lo + int(np.argmax(row[lo:hi]))
    level = 0.5 * (floor + row[peak])
    if row[peak] - floor < 60:
        return None
    a = peak
    while a > 0 and row[a - 1] >= level:
        a -= 1
    b = peak
    while b < len(row) - 1 and row[b + 1] >= level:
        b += 1
    if a == 0 or b == len(row) - 1:
        return None
    left = a - (row[a] - level) / (row[a] - row[a - 1])
    right = b + (row[b] - level) / (row[b] - row[b + 1])
    return 0.5 * (left + right)


def _hand_x(world: World, lateral: float, heading_deg: float, tape_y: float, row: float) -> float | None:
    """Where the floor line y = tape_y crosses image row ``row`` (working size) for the car at x = 3 m,
    ``lateral`` left of the centre line, turned ``heading_deg``: points along the line taken into the
    camera's frame by hand, through OpenCV's radial model, and the row's crossing interpolated."""
    k, mount = world.working, world.mount
    p, psi = math.radians(mount.pitch_deg), math.radians(heading_deg)
    forward = np.array([math.cos(psi), math.sin(psi), 0.0])
    up = np.array([0.0, 0.0, 1.0])
    right = np.array([math.sin(psi), -math.cos(psi), 0.0])
    axis, down = math.cos(p) * forward - math.sin(p) * up, -math.sin(p) * forward - math.cos(p) * up
    centre = np.array([3.0, lateral, 0.0]) + mount.forward_m * forward + mount.height_m * up
    ahead = np.linspace(2.5, 8.0, 22000)
    d = np.column_stack([ahead, np.full_like(ahead, tape_y), np.zeros_like(ahead)]) - centre
    z = d @ axis
    d, z = d[z > 0.05], z[z > 0.05]
    x, y = (d @ right) / z, (d @ down) / z
    r2 = x * x + y * y
    scale = 1.0 + k.k1 * r2 + k.k2 * r2 * r2
    u, v = k.f * x * scale + k.cx, k.f * y * scale + k.cy
    hits = np.flatnonzero((v[:-1] - row) * (v[1:] - row) <= 0)
    if not len(hits):
        return None
    i = int(hits[0])
    t = (row - v[i]) / (v[i + 1] - v[i])
    return float(u[i] + t * (u[i + 1] - u[i]))


def test_scoring_rows_are_the_shared_readmes() -> None:
    assert scoring_rows(240) == (216, 180)
    assert scoring_rows(720) == (648, 540)


@pytest.mark.parametrize("camera", camera_names())
@pytest.mark.parametrize(("lateral", "heading"), POSES)
def test_labels_are_the_tapes_rendered_centres_and_a_hand_projection_on_a_straight(camera: str, lateral: float,
                                                                                  heading: float) -> None:
    """In-frame labels equal the hand projection (to 0.05 px: the world interpolates between centre-line
    samples 1 cm apart). The frame shows the tape's edges where they project (to 0.5 px), and its centre
    within a pixel of the label; beside the frame's sides a wide lens squeezes a tape's outer half more
    than its inner half, so there only the edges are compared (their midpoint is then up to 0.8 px off
    the centre's projection, which is the label)."""
    world = _straight(camera)
    place(world, 3.0, lateral, heading)
    labeller = Labeller(world)
    image = _frame(world)
    offset = world.track.line_offset_m
    margin = SIDE_MARGIN_PX if world.working.k1 or world.working.k2 else 0.0
    edges = centres = 0
    for row in range(120, 236, 2):
        tapes = labeller.tapes_at(row)
        for side, tape_y in (("left", offset), ("right", -offset)):
            tape = tapes[side]
            if not tape.inside:
                continue
            expected = _hand_x(world, lateral, heading, tape_y, row)
            assert expected is not None and tape.x == pytest.approx(expected, abs=0.05), (side, row)
            seen = _tape_centre_in_image(image[row], tape.x)
            if seen is None:
                continue
            _, inner, outer = world.lines_at_row(row, labeller.offsets[side])
            assert abs(seen - 0.5 * (inner + outer)) < 0.5, f"{side} tape's edges at row {row}"
            edges += 1
            if margin <= tape.x <= world.working.width - 1 - margin:
                assert abs(seen - tape.x) < 1.0, f"{side} tape at row {row}: label {tape.x:.2f}, image {seen:.2f}"
                centres += 1
    assert edges >= 16 and centres >= 6, f"enough rows had a tape fully in view to compare ({edges}, {centres})"


def test_left_is_the_cars_left_and_the_labels_follow_the_car() -> None:
    world = _straight()
    labeller = Labeller(world)
    place(world, 3.0, 0.0, 0.0)
    centred = labeller.tapes_at(150)
    assert centred["left"].x < world.working.cx < centred["right"].x
    assert centred["left"].visible and centred["right"].visible
    place(world, 3.0, 0.05, 0.0)
    moved = labeller.tapes_at(150)
    assert moved["left"].x > centred["left"].x and moved["right"].x > centred["right"].x, \
        "a car left of centre sees the lane shifted right"
    place(world, 3.0, 0.0, 5.0)
    turned = labeller.tapes_at(150)
    assert turned["left"].x > centred["left"].x and turned["right"].x > centred["right"].x, \
        "a car turned left sees the lane to its right"


def test_labels_agree_with_the_worlds_own_truth() -> None:
    world = _straight()
    labeller = Labeller(world)
    place(world, 3.0, -0.04, 7.0)
    offset = world.track.line_offset_m
    for row in (130, 180, 216):
        left, right = world.lines_at_row(row, (offset, -offset))
        tapes = labeller.tapes_at(row)
        assert (tapes["left"].x, tapes["right"].x) == (left, right)


def test_the_record_is_an_ego_lanes_line_with_nulls_flags_and_the_true_centre() -> None:
    world = _straight()
    labeller = Labeller(world)
    place(world, 3.0, 0.0, 0.0)
    record = labeller.record("frames/a.png", {"track": "straight"})
    assert record["image"] == "frames/a.png" and (record["width"], record["height"]) == (320, 240)
    assert set(record["rows"]) == {"216", "180"} and record["track"] == "straight"
    low, high = record["rows"]["216"], record["rows"]["180"]
    # A centred Pi Camera 0.22 m up sees neither tape at the bottom row: both beside the frame.
    assert low["x_left"] is None and low["x_right"] is None and not record["both_ego_lanes_labeled"]
    assert low["lane_center_x"] is None, "no centre where no tape is labelled, as in the real labels"
    # At row 180 the tapes' centres are just past the edges while their inner edges are in view.
    assert high["x_left"] < 0 and high["left_extrapolated"]
    assert high["x_right"] > 319 and high["right_extrapolated"]
    assert high["lane_center_x"] == pytest.approx(world.working.cx, abs=0.01)
    assert high["offset_from_image_center_px"] == pytest.approx(high["lane_center_x"] - 160, abs=0.011)
    place(world, 3.0, 0.08, 10.0)
    turned = labeller.record("frames/b.png")
    row = turned["rows"]["180"]
    assert 0 <= row["x_left"] < 320 and not row["left_extrapolated"] and row["x_right"] is None
    assert row["lane_center_x"] is None
    assert turned["n_lanes"] == 1


def test_no_label_where_the_tape_has_a_gap() -> None:
    world = _straight(hazards=[{"type": "gap", "side": "left", "from": 3.6, "to": 6.0}])
    labeller = Labeller(world)
    place(world, 3.0, 0.06, 0.0)
    image = _frame(world)
    for row in (216, 200, 180, 150):
        tapes = labeller.tapes_at(row)
        assert tapes["left"].x is not None, "the geometry still crosses the row"
        distance = labeller.crossing_sample("left", row)
        s = float(world.line.s[distance])
        assert tapes["left"].visible is (s < 3.6), (row, s)
        if tapes["left"].inside and not tapes["left"].visible:
            assert _tape_centre_in_image(image[row], tapes["left"].x) is None, "and the frame shows no tape there"
    assert labeller.tapes_at(216)["left"].visible, "the tape before the gap is labelled"
    assert not labeller.tapes_at(150)["left"].visible, "the gap is not"


def test_a_label_follows_a_curve_and_the_pose_helper_puts_the_car_where_asked() -> None:
    data = {"name": "bend", "closed": False, "segments": [{"straight": 2.0}, {"arc": 90.0, "radius": 1.0},
                                                          {"straight": 2.0}],
            "floor": {"grain": 0.0, "blotch": 0.0}}
    world = World(parse_track(data, "test"), WorldParams(look=CLEAN, sensor=BARE, world="studio"), None)
    pose = place(world, 2.3, 0.05, -8.0)
    assert pose == {"s_m": pytest.approx(2.3, abs=0.011), "lateral_m": pytest.approx(0.05, abs=1e-3),
                    "heading_deg": pytest.approx(-8.0, abs=0.6)}
    labeller = Labeller(world)
    image = _frame(world)
    found = 0
    for row in range(124, 236, 6):
        for tape in labeller.tapes_at(row).values():
            if tape.inside and tape.visible:
                seen = _tape_centre_in_image(image[row], tape.x)
                if seen is not None:
                    assert abs(seen - tape.x) < 1.0, (row, tape.x, seen)
                    found += 1
    assert found >= 5
