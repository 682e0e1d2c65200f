"""Centre-line tracks: their files, their paint where the geometry puts it, and their departures.

The four built-in centre-line tracks (a solid yellow line, a dashed white one, a worn green one, and
the Duckietown road with its yellow dashes and white edge) must load, render the same frame for a
seed and another for another seed, and put their paint on the floor where the track says; a car on
one departs when its centre is further than the track's ``departure_m`` from the path it should drive.
"""

from __future__ import annotations

import numpy as np
import pytest

from lanepilot.sim.centreline import Centreline
from lanepilot.sim.labels import Labeller, place
from lanepilot.sim.markings import dash_on, marking_state
from lanepilot.sim.trackfile import TrackError, builtin_tracks, load_track, parse_track
from lanepilot.sim.world import World, WorldParams

CENTRE_TRACKS = ("centre-yellow", "centre-dashed", "centre-worn", "duckietown")
STRAIGHT = {"name": "line", "closed": False, "segments": [{"straight": 12.0}], "lane_model": "centre",
            "markings": [{"role": "centre", "colour": "yellow"}]}


def test_the_centre_line_tracks_are_built_in_apart_from_the_ten_pair_tracks() -> None:
    every = {t.name: t for t in builtin_tracks(None)}
    assert set(CENTRE_TRACKS) <= set(every)
    assert {t.name for t in builtin_tracks()} == {n for n, t in every.items() if t.lane_model == "pair"}
    assert len(builtin_tracks()) == 10
    assert [t.name for t in builtin_tracks("centre+edge")] == ["duckietown"]
    for name in CENTRE_TRACKS:
        track = load_track(name)
        assert track.lane_model in ("centre", "centre+edge") and track.world is not None
        assert track.marking("centre") is not None and track.departure_m > 0
    styles = {name: every[name].marking("centre") for name in CENTRE_TRACKS}
    assert styles["centre-dashed"].dash_m > 0 and styles["centre-yellow"].dash_m == 0  # type: ignore[union-attr]
    assert styles["centre-worn"].wear > 0  # type: ignore[union-attr]
    duckie = every["duckietown"]
    edge, centre = duckie.marking("edge"), duckie.marking("centre")
    assert edge is not None and centre is not None
    assert centre.offset_m - edge.offset_m == pytest.approx(duckie.lane_width_m + duckie.tape_width_m)
    assert duckie.lane_width_m == pytest.approx(0.21)


@pytest.mark.parametrize("name", CENTRE_TRACKS)
def test_a_centre_line_track_renders_the_same_for_its_seed_and_differently_for_another(name: str) -> None:
    track = load_track(name)

    def frame(world_seed: int) -> np.ndarray:
        world = World(track, WorldParams(seed=0, world_seed=world_seed), None)
        place(world, 2.0, 0.02, 3.0)
        return world.render(0)

    first, again, other = frame(0), frame(0), frame(1)
    assert np.array_equal(first, again)
    assert np.mean(np.abs(first.astype(np.int16) - other)) > 0.5


@pytest.mark.parametrize(("data", "needle"), [
    ({**STRAIGHT, "lane_model": "middle"}, "lane_model = 'middle'"),
    ({**STRAIGHT, "markings": [{"role": "edge"}]}, "needs a [[markings]] table with role = 'centre'"),
    ({**STRAIGHT, "lane_model": "centre+edge"}, "role = 'edge'"),
    ({**STRAIGHT, "markings": [{"role": "centre", "colour": "purple"}]}, "colour = 'purple'"),
    ({**STRAIGHT, "markings": [{"role": "centre", "dash_m": 0.3}]}, "dash_m and gap_m go together"),
    ({**STRAIGHT, "markings": [{"role": "centre", "width": 0.05}]}, "unknown key 'width'"),
    ({"segments": [{"straight": 5.0}], "departure_m": 0.1}, "belong to a centre-line track"),
])
def test_bad_lane_model_data_names_the_key(data: dict, needle: str) -> None:  # type: ignore[type-arg]
    with pytest.raises(TrackError, match=needle.replace("[", r"\[").replace("]", r"\]")):
        parse_track(data, "t.toml")


def test_dashes_repeat_from_their_phase_and_gaps_are_bare_floor() -> None:
    track = parse_track({**STRAIGHT, "markings": [{"role": "centre", "dash_m": 0.3, "gap_m": 0.2,
                                                     "phase_m": 0.1}]}, "t.toml")
    marking = track.marking("centre")
    assert marking is not None
    on = dash_on(marking, np.array([0.05, 0.1, 0.39, 0.41, 0.59, 0.61, -0.15]))
    assert on.tolist() == [False, True, True, False, False, True, True]
    line = Centreline(track)
    present = marking_state(track, line, marking)[:, 0]
    assert abs(present.mean() - 0.6) < 0.02


def _straight_world(**marking: object) -> World:
    data = {**STRAIGHT, "markings": [{"role": "centre", "colour": "yellow", **marking}],
            "floor": {"grain": 0.0, "blotch": 0.0}}
    return World(parse_track(data, "t.toml"), WorldParams(world="studio"), None)


def test_the_paint_is_in_its_colour_on_the_line_and_the_floor_is_grey_beside_it() -> None:
    world = _straight_world()
    texture = world.texture
    assert texture.channels == 3
    crop, to_world = texture.region_bgr(2.0, -0.3, 2.2, 0.3)
    ys = to_world[1, 2] + to_world[1, 1] * np.arange(crop.shape[0])
    on = crop[np.abs(ys) < 0.015].reshape(-1, 3).mean(axis=0)
    beside = crop[np.abs(ys - 0.15) < 0.02].reshape(-1, 3).mean(axis=0)
    assert on[2] > on[0] + 80 and on[1] > on[0] + 60  # yellow: red and green well over blue
    assert abs(beside[2] - beside[0]) < 5  # the studio floor stays grey


def test_a_centre_line_departure_is_the_cars_centre_beyond_departure_m() -> None:
    world = _straight_world()
    assert world.departure_limit == pytest.approx(0.15)
    place(world, 3.0, 0.14, 0.0)
    assert not world.progress.departed and world.progress.departures == 0
    place(world, 3.0, -0.16, 0.0)
    assert world.progress.departed and world.progress.departures == 1
    assert world.progress.wheel_excess == pytest.approx(0.01, abs=1e-3)


def test_a_centre_line_track_has_null_pair_labels() -> None:
    world = _straight_world()
    place(world, 3.0, 0.0, 0.0)
    record = Labeller(world).record("frames/x.png")
    assert all(r["x_left"] is None and r["x_right"] is None for r in record["rows"].values())
    assert record["n_lanes"] == 0
