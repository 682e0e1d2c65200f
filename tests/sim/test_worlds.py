"""Worlds: the files load (and bad ones say which file and key), each renders the same per seed and
differently for another seed, studio stays grey, tape colours land where the world's geometry says,
and the lights' mirror images move with the car as reflections do."""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np
import pytest

from lanepilot.cli import build_parser
from lanepilot.sim import worldfile
from lanepilot.sim.camera import View
from lanepilot.sim.sensor import SensorParams
from lanepilot.sim.trackfile import TrackError, parse_track
from lanepilot.sim.world import World, WorldParams
from lanepilot.sim.worldfile import WorldError, parse_world
from lanepilot.tools.simulate import _options

BUILTIN = ("carpet", "hall", "studio", "tiles", "wood")
SHORT = {"closed": False, "segments": [{"straight": 4.0}, {"arc": 60.0, "radius": 2.0}], "seed": 3}


def _track(**extra: object):  # type: ignore[no-untyped-def]
    return parse_track({**SHORT, **extra}, "t")


def _world(name: str, seed: int | None = None, **params: object) -> World:
    return World(_track(), WorldParams(world=name, world_seed=seed, world_from_track=False, **params), None)  # type: ignore[arg-type]


def _frames(world: World) -> list[np.ndarray]:
    out = []
    for k, (x, y, psi) in enumerate(((0.5, 0.02, 0.0), (2.0, -0.04, 0.08), (3.6, 0.0, 0.3))):
        world.place(x, y, psi)
        out.append(world.render(k))
    return out


def test_the_builtin_worlds_are_listed_and_load() -> None:
    assert set(BUILTIN) <= set(worldfile.names())
    for name in worldfile.names():
        spec = worldfile.load(name)
        assert spec.name == name and spec.title
        assert spec.source.endswith(f"{name}.toml")
    assert worldfile.load("studio").grey, "studio is the grey look of before"
    assert not any(worldfile.load(n).grey for n in BUILTIN if n != "studio")


@pytest.mark.parametrize("name", BUILTIN)
def test_a_world_renders_the_same_for_its_seed_and_differently_for_another(name: str) -> None:
    first = _frames(_world(name))
    again = _frames(_world(name))
    other = _frames(_world(name, seed=5))
    for a, b, c in zip(first, again, other, strict=True):
        assert a.shape == (480, 640, 3) and a.dtype == np.uint8
        assert np.array_equal(a, b), "same world, same seed: the same frame, bit for bit"
        assert np.abs(a.astype(int) - c.astype(int)).mean() > 0.5, "another seed varies the world"


def test_studio_is_grey_and_the_others_are_coloured() -> None:
    noiseless = SensorParams(read_noise=0.0, shot_noise=0.0)
    studio = _frames(_world("studio", sensor=noiseless))[1]
    assert np.array_equal(studio[..., 0], studio[..., 1]) and np.array_equal(studio[..., 1], studio[..., 2])
    for name in ("wood", "carpet", "tiles", "hall"):
        frame = _frames(_world(name))[1]
        saturation = cv2.cvtColor(frame, cv2.COLOR_BGR2HSV)[..., 1]
        assert np.percentile(saturation, 90) > 20, f"{name} has colour"


def _tape_pixels(world: World, row_work: int) -> dict[str, np.ndarray]:
    """The rendered BGR at each tape's true centre at one working-size row (2x at 640x480)."""
    half = 0.5 * world.track.lane_width_m + 0.5 * world.track.tape_width_m
    left, right = world.lines_at_row(row_work, (half, -half))
    frame = world.render(0)
    assert left is not None and right is not None
    out = {}
    for side, x in (("left", left), ("right", right)):
        u, v = int(round(2 * x + 0.5)), int(round(2 * row_work + 0.5))
        out[side] = np.median(frame[v - 1:v + 2, u - 1:u + 2].reshape(-1, 3), axis=0)
    return out


def test_tape_colours_land_where_the_geometry_puts_the_tape() -> None:
    raw = SensorParams(read_noise=0.0, shot_noise=0.0, auto_exposure=False)
    hall = _world("hall", sensor=raw)
    hall.place(1.0, 0.0, 0.0)
    spec = worldfile.load("hall").tape
    seen = _tape_pixels(hall, 140)
    hsv = {s: cv2.cvtColor(seen[s].astype(np.uint8)[None, None], cv2.COLOR_BGR2HSV)[0, 0] for s in seen}
    assert 15 <= hsv["left"][0] <= 35 and hsv["left"][1] > 80, f"the left line is yellow: {seen['left']}"
    assert hsv["right"][1] < 60 and hsv["right"][2] > 150, f"the right line is white: {seen['right']}"
    assert spec.left_colour != spec.right_colour
    tiles = _world("tiles", sensor=raw)
    tiles.place(1.0, 0.0, 0.0)
    for side, bgr in _tape_pixels(tiles, 140).items():
        assert bgr.max() < 90, f"black tape on the {side}, darker than the tiles: {bgr}"


def test_ceiling_lights_are_mirrored_in_the_floor_and_move_as_the_car_moves() -> None:
    world = _world("wood")
    renderer = world.renderer
    spec = renderer.highlights.lights[0]
    for x in np.arange(0.0, 3.0, 0.1):
        world.place(float(x), 0.0, 0.0)
        view = View.of(world.pose(), world.mount, renderer.k)
        lamps = renderer.highlights.positions(spec, float(view.centre[0]), float(view.centre[1]))
        uv, depth = view.project(np.column_stack([lamps, np.full(len(lamps), -spec.height_m)]))
        seen = (depth > 0.5) & (uv[:, 0] > 60) & (uv[:, 0] < 580) & (uv[:, 1] > 150) & (uv[:, 1] < 420)
        if seen.any():
            break
    else:
        pytest.skip("no lamp in view along this stretch for this seed")
    target = lamps[np.flatnonzero(seen)[0]]

    def highlight_at(x: float) -> tuple[np.ndarray, np.ndarray]:
        world.place(x, 0.0, 0.0)
        view = View.of(world.pose(), world.mount, renderer.k)
        with_lights = renderer.scene(view).astype(int)
        lights, renderer.highlights.lights = renderer.highlights.lights, ()
        without = renderer.scene(view).astype(int)
        renderer.highlights.lights = lights
        added = (with_lights - without).sum(axis=2)
        bulbs = renderer.highlights._bulbs(spec, float(target[0]), float(target[1]))
        expected, _ = view.project(np.column_stack([bulbs, np.full(len(bulbs), -spec.height_m)]))
        centre = expected.mean(axis=0)
        u, v = np.round(centre).astype(int)
        u0, v0 = max(0, u - 60), max(0, v - 60)
        box = added[v0:v + 60, u0:u + 60].astype(float)
        ys, xs = np.mgrid[0:box.shape[0], 0:box.shape[1]]
        at = np.array([(box * xs).sum() / box.sum() + u0, (box * ys).sum() / box.sum() + v0])
        return at, float(np.linalg.norm(centre - at))

    x0 = world.vehicle.state.x
    at_a, miss_a = highlight_at(x0)
    at_b, miss_b = highlight_at(x0 + 0.25)
    assert miss_a < 4 and miss_b < 4, "the highlight is centred on the lamp's mirror image below the floor"
    assert at_b[1] - at_a[1] > 4, "driving towards it, its reflection comes down the image (nearer)"


def test_the_room_turns_with_the_car() -> None:
    world = _world("wood")
    world.place(1.0, 0.0, 0.0)
    a = world.render(0)[:60]
    world.place(1.0, 0.0, math.radians(20))
    b = world.render(0)[:60]
    assert np.abs(a.astype(int) - b.astype(int)).mean() > 3, "the backdrop is the room, not a fixed picture"


def test_a_track_names_its_world_and_the_flag_overrules_it(tmp_path: Path) -> None:
    track = _track(world="carpet")
    assert track.world == "carpet"
    assert World(track, WorldParams(), None).scenery.name == "carpet"
    assert World(track, WorldParams(world="tiles", world_from_track=False), None).scenery.name == "tiles"
    assert World(_track(), WorldParams(), None).scenery.name == "studio", "the default world"
    args = build_parser().parse_args(["sim", "--world", "hall", "--world-seed", "4"])
    params = _options(args).world
    assert (params.world, params.world_from_track, params.world_seed) == ("hall", False, 4)
    assert _options(build_parser().parse_args(["sim"])).world.world_from_track
    with pytest.raises(TrackError, match=r"t: world = 'marble': unknown world 'marble'; built-in worlds: .*wood"):
        _track(world="marble")


def test_a_users_world_file_loads_by_path(tmp_path: Path) -> None:
    path = tmp_path / "mine.toml"
    path.write_text('title = "Mine"\n[floor]\nkind = "tiles"\ncolour = [200, 200, 200]\ntile_m = 0.3\n'
                    '[tape]\ncolour = [0, 0, 200]\n')
    spec = worldfile.load(str(path))
    assert spec.name == "mine" and spec.floor.tile_m == 0.3 and spec.tape.colour == (0.0, 0.0, 200.0)
    raw = SensorParams(read_noise=0.0, shot_noise=0.0, auto_exposure=False)
    world = World(_track(), WorldParams(world=str(path), world_from_track=False, sensor=raw), None)
    world.place(1.0, 0.0, 0.0)
    red = _tape_pixels(world, 140)["left"]
    assert red[2] > 120 and red[0] < 60, f"the file's red tape is drawn: {red}"


@pytest.mark.parametrize(("data", "needle"), [
    ({"flor": {}}, "w.toml: unknown key 'flor'; valid keys: name, title"),
    ({"floor": {"kind": "marble"}}, "w.toml: [floor] kind = 'marble': expected one of plain, wood"),
    ({"floor": {"kind": "wood"}}, "w.toml: [floor] colour: a wood floor needs a colour"),
    ({"floor": {"kind": "tiles", "colour": [1, 2, 3], "plank_width_m": 0.1}},
     "w.toml: [floor]: unknown key 'plank_width_m'; valid keys: kind, colour"),
    ({"floor": {"kind": "wood", "colour": [1, 2]}}, "w.toml: [floor] colour = [1, 2]: expected a colour [B, G, R]"),
    ({"floor": {"kind": "wood", "colour": [1, 2, 300]}}, "expected a colour [B, G, R] of three numbers 0..255"),
    ({"tape": {"wear": 1.0}}, "w.toml: [tape] wear = 1.0: expected a number below 1"),
    ({"tape": {"grain": "lots"}}, "w.toml: [tape] grain = 'lots': expected a number"),
    ({"gloss": {"reflect": 2}}, "w.toml: [gloss] reflect = 2: expected a number in 0..1"),
    ({"lights": [{"kind": "laser"}]}, "w.toml: lights[0] kind = 'laser': expected one of lamp, strip"),
    ({"lights": [{"spacing_m": 0}]}, "w.toml: lights[0] spacing_m = 0: expected a length > 0"),
    ({"lights": [{"bulbs": 0}]}, "w.toml: lights[0] bulbs = 0: expected an integer >= 1"),
    ({"lights": {"kind": "lamp"}}, "w.toml: lights: expected an array of tables"),
    ({"backdrop": {"kind": "room", "items": [{"kind": "sofa"}]}},
     "w.toml: backdrop.items[0] kind = 'sofa': expected one of box, window"),
    ({"backdrop": {"kind": "room", "items": [{"top_m": [2, 1]}]}},
     "w.toml: backdrop.items[0] top_m = [2, 1]: expected 0 <= low <= high"),
    ({"seed": 1.5}, "w.toml: seed = 1.5: expected an integer"),
])
def test_bad_world_data_names_the_file_and_key(data: dict, needle: str) -> None:  # type: ignore[type-arg]
    with pytest.raises(WorldError) as error:
        parse_world(data, "w.toml")
    assert needle in str(error.value)


def test_unknown_and_broken_world_files_say_so(tmp_path: Path) -> None:
    known = "carpet, duckietown, hall, studio, tiles, wood"
    with pytest.raises(WorldError, match=f"unknown world 'marble'; built-in worlds: {known}"):
        worldfile.load("marble")
    with pytest.raises(WorldError, match="missing.toml: world file not found"):
        worldfile.load(str(tmp_path / "missing.toml"))
    bad = tmp_path / "bad.toml"
    bad.write_text("[floor\n")
    with pytest.raises(WorldError, match="bad.toml: not valid TOML"):
        worldfile.load(str(bad))


def test_the_side_by_side_measurements_read_a_known_frame() -> None:
    from lanepilot.tools.worldshots import Stats, measure

    frame = np.zeros((240, 320, 3), np.uint8)
    frame[:] = (10, 130, 210)
    frame[:, 100:121] = (62, 82, 70)
    frame[150:152, 40:44] = 255
    stats = Stats()
    measure(frame, stats, [(216, 110.0), (216, None)])
    assert stats.tape_px == [21.0], "the tape's run of pixels across the row"
    assert stats.floor_bgr == [(10.0, 130.0, 210.0)]
    assert stats.saturated[0] == pytest.approx(8 / (240 * 320 - int(0.45 * 240) * 320))
    assert stats.texture[0] < 1e-3, "a flat floor has no fine texture"


def test_the_far_floor_levels_are_block_means_at_the_same_world_places() -> None:
    texture = _world("tiles").texture
    assert len(texture.mips) == 2 and not _world("studio").texture.mips, "the studio floor has one level"
    rect = (0.3, -0.6, 1.9, 0.7)
    full, to_world = texture.region_level(0, *rect)
    for level in (1, 2):
        crop, to_level = texture.region_level(level, *rect)
        k = 1 << level
        corner = np.linalg.solve(to_world, to_level @ np.array([1.0, 1.0, 1.0]))[:2] - (k - 1) / 2
        u0, v0 = np.round(corner).astype(int)
        assert np.allclose(corner, (u0, v0), atol=1e-6), "a level pixel is centred on its block"
        n_v, n_u = (full.shape[0] - v0) // k - 1, (full.shape[1] - u0) // k - 1
        blocks = full[v0:v0 + n_v * k, u0:u0 + n_u * k].reshape(n_v, k, n_u, k, 3).mean(axis=(1, 3))
        assert np.abs(blocks - crop[1:1 + n_v, 1:1 + n_u]).max() <= 1.0, f"level {level} is the floor's block means"
