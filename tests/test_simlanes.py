"""A centre-line track's lane model reaches the pipeline's config; its frames get single-line label files.

``lanepilot sim --track centre-yellow`` must run the pipeline with ``lanes.model = "centre"`` (through
the config's own ``--set`` path) unless the user chose a model; ``--all`` drives the tracks of one
model. ``simlabels --lane-model centre`` and the closed loop's exporter write ``centre_line.json``
(and ``edge_line.json`` for the Duckietown road) beside the frames, keyed as ``ego_lanes.jsonl`` names
them, with the points ``linelabels`` gives for the frame's pose.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from lanepilot.cli import build_parser
from lanepilot.sim.labels import place
from lanepilot.sim.linelabels import frame_labels
from lanepilot.sim.trackfile import builtin_tracks, load_track
from lanepilot.sim.world import World
from lanepilot.tools import simlabels, simulate
from lanepilot.tools.labelwriter import DriveExporter
from lanepilot.tools.linewriter import DriveLineExporter
from lanepilot.tools.simcatalog import camera_names, world_params
from lanepilot.tools.simlanes import all_lane_model


def _config(argv: list[str]) -> object:
    args = build_parser().parse_args(["sim", *argv])
    track = load_track(args.track)
    return simulate.track_config(args, track.lane_model, track.name)


@pytest.mark.parametrize(("track", "model"), [("centre-yellow", "centre"), ("centre-dashed", "centre"),
                                              ("centre-worn", "centre"), ("duckietown", "centre+edge"),
                                              ("oval", "pair")])
def test_the_tracks_lane_model_reaches_the_config(track: str, model: str) -> None:
    assert _config(["--track", track]).lanes.model == model  # type: ignore[attr-defined]


def test_the_users_lane_model_wins_over_the_tracks(tmp_path: Path) -> None:
    assert _config(["--track", "centre-yellow", "--set", "lanes.model=pair"]).lanes.model == "pair"  # type: ignore[attr-defined]
    mine = tmp_path / "mine.toml"
    mine.write_text('[lanes]\nmodel = "centre+edge"\n')
    config = _config(["--track", "centre-yellow", "--config", str(mine)])
    assert config.lanes.model == "centre+edge"  # type: ignore[attr-defined]
    other = _config(["--track", "centre-yellow", "--set", "lanes.centre_offset=0.1"])
    assert other.lanes.model == "centre" and other.lanes.centre_offset == pytest.approx(0.1)  # type: ignore[attr-defined]


def test_all_drives_the_tracks_of_one_lane_model() -> None:
    args = build_parser().parse_args(["sim", "--all"])
    assert all_lane_model(args) == "pair" and len(builtin_tracks(all_lane_model(args))) == 10
    args = build_parser().parse_args(["sim", "--all", "--set", "lanes.model=centre"])
    assert {t.name for t in builtin_tracks(all_lane_model(args))} == {"centre-yellow", "centre-dashed",
                                                                      "centre-worn"}


def test_simlabels_writes_the_line_labels_of_centre_line_frames(tmp_path: Path) -> None:
    out = tmp_path / "set"
    tracks = builtin_tracks("centre+edge")
    specs = simlabels.plan(4, ["duckietown"], camera_names()[:1], [0, 1])
    summary = simlabels.generate(out, specs, tracks, cluster=2)
    folder = out / specs[0].folder
    centre = json.loads((folder / "centre_line.json").read_text())
    edge = json.loads((folder / "edge_line.json").read_text())
    records = [json.loads(line) for line in (folder / "ego_lanes.jsonl").read_text().splitlines()]
    assert sorted(centre) == sorted(edge) == sorted(r["image"] for r in records)
    assert all(centre.values()) and all(edge.values()), "no empty labels"
    assert all((folder / image).exists() for image in centre)
    assert all(len(points) >= 3 for points in centre.values())
    world = World(tracks[0], world_params("duckietown", camera_names()[0], specs[0].seed), None)
    first = records[0]
    place(world, first["pose"]["s_m"], first["pose"]["lateral_m"], first["pose"]["heading_deg"])
    again = frame_labels(world)["centre"]
    assert [y for _, y in again] == [y for _, y in centre[first["image"]]]
    assert max(abs(a[0] - b[0]) for a, b in zip(again, centre[first["image"]], strict=True)) < 0.5
    assert summary["frames"] == 4


def test_the_drive_exporter_adds_the_line_labels_of_its_frames(tmp_path: Path) -> None:
    world = World(load_track("centre-dashed"), world_params("carpet", camera_names()[0], 1), None)
    exporter = DriveLineExporter(DriveExporter(tmp_path / "drive", every=2))
    for k in range(5):
        place(world, 1.0 + 0.2 * k, 0.02 * k, 2.0 * k)
        exporter(k, world.render(k), world)
    exporter.close()
    centre = json.loads((tmp_path / "drive" / "centre_line.json").read_text())
    assert sorted(centre) == ["frames/000001.png", "frames/000003.png", "frames/000005.png"]
    assert all((tmp_path / "drive" / name).exists() for name in centre)
    assert not (tmp_path / "drive" / "edge_line.json").exists()
    assert centre["frames/000005.png"] == frame_labels(world)["centre"]
