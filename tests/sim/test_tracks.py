"""Tracks as data: the ten built-in tracks, the loader's checks, a user's file, and the geometry."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from lanepilot.sim.centreline import Centreline
from lanepilot.sim.texture import TILE, FloorTexture
from lanepilot.sim.track import Gap
from lanepilot.sim.trackfile import TrackError, builtin_tracks, load_track, parse_track

CONDITIONS = ("S-bends", "bumps", "faint/worn tape", "uneven light", "glare", "exposure changes", "gaps one side",
              "gaps both sides")


def test_ten_builtin_tracks_two_km_covering_the_papers_conditions() -> None:
    tracks = builtin_tracks()
    assert len(tracks) == 10 and len({t.name for t in tracks}) == 10
    total = sum(t.length_m for t in tracks)
    assert 1950 <= total <= 2200, total
    found = {c for t in tracks for c in t.conditions()}
    assert all(c in found for c in CONDITIONS), found
    radii = {s.radius_m for t in tracks for s in t.segments if s.angle_deg}
    assert len(radii) >= 5 and min(radii) <= 2.0
    for track in tracks:
        assert track.lane_width_m == 0.50 and track.tape_width_m == 0.05
        assert load_track(track.name).length_m == track.length_m


def test_a_loop_that_does_not_close_is_refused_with_file_and_numbers() -> None:
    data = {"closed": True, "segments": [{"straight": 10.0}, {"arc": 180.0, "radius": 2.0}, {"straight": 9.0},
                                         {"arc": 180.0, "radius": 2.0}]}
    with pytest.raises(TrackError, match=r"mine.toml: closed = true but the segments end 1.000 m"):
        parse_track(data, "mine.toml")


@pytest.mark.parametrize(("data", "needle"), [
    ({"segments": [{"straight": 5.0}], "lane_width": 0.5}, "unknown key 'lane_width'"),
    ({"segments": [{"curve": 5.0}]}, "segments[0]"),
    ({"segments": [{"straight": -1.0}]}, "expected a number > 0"),
    ({"segments": [{"straight": 5.0}], "hazards": [{"type": "gap", "side": "middle", "from": 1.0, "to": 2.0}]},
     "side = 'middle'"),
    ({"segments": [{"straight": 5.0}], "hazards": [{"type": "gap", "side": "left", "from": 1.0, "to": 9.0}]},
     "the lap length"),
    ({"segments": [{"straight": 5.0}], "hazards": [{"type": "bump", "at": 1.0, "size": 2}]}, "unknown key 'size'"),
    ({"segments": [{"straight": 5.0}], "laps": 3}, "laps = 3"),
])
def test_bad_track_data_names_the_key(data: dict, needle: str) -> None:  # type: ignore[type-arg]
    with pytest.raises(TrackError, match=needle.replace("[", r"\[").replace("]", r"\]")):
        parse_track(data, "t.toml")


def test_a_users_json_track_loads_by_path(tmp_path: Path) -> None:
    path = tmp_path / "square.json"
    seg = [{"straight": 4.0}, {"arc": 90.0, "radius": 1.5}]
    path.write_text(json.dumps({"title": "Square", "closed": True, "laps": 2, "segments": seg * 4,
                                "hazards": [{"type": "gap", "side": "both", "from": 1.0, "to": 1.3}]}))
    track = load_track(str(path))
    assert track.name == "square" and track.laps == 2
    assert track.length_m == pytest.approx(2 * 4 * (4.0 + math.pi / 2 * 1.5))
    assert isinstance(track.hazards[0], Gap)
    with pytest.raises(TrackError, match="unknown track 'nope'"):
        load_track("nope")
    with pytest.raises(TrackError, match="not found"):
        load_track(str(tmp_path / "missing.toml"))


def test_centreline_locates_points_and_wraps_a_loop() -> None:
    track = load_track("oval")
    line = Centreline(track)
    assert line.s[-1] < track.lap_length_m <= line.s[-1] + 0.011
    loc = line.locate(5.0, 0.1)
    assert loc.s == pytest.approx(5.0, abs=0.01) and loc.lateral == pytest.approx(0.1, abs=1e-6)
    # the top straight runs west, 6 m north: a point north of it is on its right
    loc = line.locate(6.0, 6.05)
    assert loc.lateral == pytest.approx(-0.05, abs=1e-3)
    assert math.cos(loc.heading) == pytest.approx(-1.0, abs=1e-6)
    near_end = line.locate(-0.02, 0.0, hint=line.n - 3)
    assert near_end.index in range(line.n - 5, line.n) or near_end.index < 3


def test_texture_tiles_join_without_seams() -> None:
    track = parse_track({"closed": False, "segments": [{"straight": 3.0}, {"arc": 60.0, "radius": 2.0}],
                         "hazards": [{"type": "faint", "side": "left", "from": 0.5, "to": 2.5, "contrast": 0.5,
                                      "wear": 0.4},
                                     {"type": "light", "from": 0.0, "to": 3.0, "gain": 1.6, "softness_m": 0.3}]},
                        "t")
    tex = FloorTexture(track, Centreline(track))
    a = tex.render_tile(1, 1)
    b = tex.render_tile(1, 2)
    across = np.abs(a[:, -1].astype(int) - b[:, 0].astype(int))
    within = np.abs(a[:, -2].astype(int) - a[:, -1].astype(int))
    assert across.mean() <= within.mean() + 2.0, "the seam between tiles is no sharper than within a tile"
    assert tex.shape[0] % TILE == 0 and tex.shape[1] % TILE == 0
    assert tex.tiles_rendered == 0, "render_tile alone does not mark tiles done"
