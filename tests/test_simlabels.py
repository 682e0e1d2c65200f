"""``lanepilot simlabels`` and ``--export-labels``: folders eval reads as sources of their own.

A small data set is generated for real (two seeds, two tracks) and read back by eval's own discovery
and scored by ``lanepilot eval``; the split rule, determinism and the closed loop's export hook
(driven by a world without the pipeline) are checked on the files written.
"""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
import tomllib
from pathlib import Path

import cv2
import pytest

from lanepilot.base.config import ConfigError
from lanepilot.cli import build_parser
from lanepilot.sim.labels import place
from lanepilot.sim.trackfile import load_track
from lanepilot.sim.world import World
from lanepilot.tools import simlabels
from lanepilot.tools.evaluation.cli import own_camera
from lanepilot.tools.evaluation.labelled import image_size
from lanepilot.tools.evaluation.labels import discover, source_folders
from lanepilot.tools.labelwriter import DriveExporter
from lanepilot.tools.simcatalog import DEFAULT_PROFILE, camera_names, source_name, split_of, world_names, world_params

TRACKS = ("oval", "hairpins")
FRAMES = 8


@pytest.fixture(scope="module")
def dataset(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, object]]:
    out = tmp_path_factory.mktemp("simlabels") / "set"
    specs = simlabels.plan(FRAMES, world_names()[:1], camera_names()[:1], [0, 1])
    summary = simlabels.generate(out, specs, [load_track(n) for n in TRACKS], cluster=2)
    return out, summary


def _digest(folder: Path) -> str:
    h = hashlib.sha256()
    for path in sorted(folder.rglob("*")):
        if path.is_file() and path.name != "dataset.toml":
            h.update(path.relative_to(folder).as_posix().encode())
            h.update(path.read_bytes())
    return h.hexdigest()


def test_the_split_is_by_seed_and_every_set_is_the_same_size() -> None:
    assert [split_of(s) for s in range(4)] == ["tune", "report", "tune", "report"]
    specs = simlabels.plan(2000, ["a", "b", "c"], ["x", "y"], [0, 1, 2, 3])
    assert len(specs) == 24 and {s.frames for s in specs} == {84} and sum(s.frames for s in specs) >= 2000
    assert {s.folder.split("/")[0] for s in specs if s.seed % 2 == 0} == {"1-tune"}
    assert {s.folder.split("/")[0] for s in specs if s.seed % 2} == {"2-report"}


def test_a_data_set_is_source_folders_with_their_camera_profile(dataset: tuple[Path, dict[str, object]]) -> None:
    out, summary = dataset
    world, camera = world_names()[0], camera_names()[0]
    assert summary["frames"] == FRAMES and summary["tune_frames"] == summary["report_frames"] == FRAMES // 2
    meta = tomllib.loads((out / "dataset.toml").read_text())
    assert meta["frames"] == FRAMES and "even seed" in meta["split_rule"] and len(meta["set"]) == 2
    folders = source_folders(out)
    assert sorted(f.relative_to(out).as_posix() for f in folders) == [
        f"1-tune/{world}-{camera}-s0", f"2-report/{world}-{camera}-s1"]
    info = tomllib.loads((folders[0] / "source.toml").read_text())
    assert info["name"] == source_name(world, camera) and info["camera"] == DEFAULT_PROFILE
    assert (info["seed"], info["split"], info["mode"], info["tracks"]) == (0, "tune", "poses", list(TRACKS))
    frames = discover(out, image_size)
    assert len(frames) == FRAMES
    assert {f.source for f in frames} == {source_name(world, camera)} and {f.camera for f in frames} == {"smallcar"}
    for frame in frames:
        image = cv2.imread(str(frame.image))
        assert image is not None and image.shape == (240, 320, 3), "the working size, as capture gets it"
        assert [r.y for r in frame.rows] == [156, 126], "30 % and 5 % down the smallcar profile's ROI (rows 120..239)"
    records = [json.loads(line) for line in (folders[0] / "ego_lanes.jsonl").read_text().splitlines()]
    assert [r["track"] for r in records] == ["oval", "oval", "hairpins", "hairpins"], "clusters of 2, track by track"
    for a, b in (records[:2], records[2:]):
        assert abs(a["pose"]["s_m"] - b["pose"]["s_m"]) <= simlabels.CLUSTER_SPAN_M + 0.01
    for r in records:
        assert abs(r["pose"]["lateral_m"]) <= simlabels.LATERAL_M + 1e-3
        assert abs(r["pose"]["heading_deg"]) <= simlabels.HEADING_DEG + 0.6
        assert r["labelled_by"] == "lanepilot-sim"


def test_the_same_plan_writes_the_same_frames_and_labels(dataset: tuple[Path, dict[str, object]],
                                                         tmp_path: Path) -> None:
    out, _ = dataset
    again = tmp_path / "again"
    specs = simlabels.plan(FRAMES, world_names()[:1], camera_names()[:1], [0, 1])
    simlabels.generate(again, specs, [load_track(n) for n in TRACKS], cluster=2)
    assert _digest(again) == _digest(out)


def test_eval_reads_the_folder_with_the_profile_it_names(dataset: tuple[Path, dict[str, object]],
                                                         tmp_path: Path) -> None:
    out, _ = dataset
    assert own_camera("auto", out) == "smallcar"
    assert own_camera("paper", out) == "paper", "the user's --camera wins"
    mixed = tmp_path / "mixed"
    mixed.mkdir()
    (mixed / "sim").symlink_to(out, target_is_directory=True)
    (mixed / "road.lines.txt").write_text("")
    assert own_camera("auto", mixed) == "auto", "mixed folders: each source read with its own profile"
    args = build_parser().parse_args(["eval", str(out), "--preset", "robust", "--out", str(tmp_path / "eval"),
                                      "--no-track"])
    assert args.func(args) == 0
    results = json.loads((tmp_path / "eval" / "results.json").read_text())
    text = json.dumps(results)
    assert source_name(world_names()[0], camera_names()[0]) in text and "smallcar" in text


def test_the_drive_exporter_writes_every_nth_frame_at_the_cars_pose(tmp_path: Path) -> None:
    world = World(load_track("oval"), world_params(world_names()[0], camera_names()[0], 3), None)
    exporter = DriveExporter(tmp_path / "drive", every=3, details={"fps": 30.0})
    poses = []
    for k in range(7):
        place(world, 1.0 + 0.3 * k, 0.01 * k, k - 3.0)
        poses.append(world.progress.lateral)
        exporter(k, world.render(k), world)
    exporter.close()
    records = [json.loads(line) for line in (tmp_path / "drive" / "ego_lanes.jsonl").read_text().splitlines()]
    assert [r["frame"] for r in records] == [1, 4, 7]
    assert [r["pose"]["lateral_m"] for r in records] == [round(poses[k], 4) for k in (0, 3, 6)]
    info = tomllib.loads((tmp_path / "drive" / "source.toml").read_text())
    assert (info["mode"], info["seed"], info["split"], info["every"], info["tracks"]) == (
        "drive", 3, "report", 3, ["oval"])
    with pytest.raises(ConfigError, match="already holds"):
        DriveExporter(tmp_path / "drive", every=3)
    with pytest.raises(ConfigError, match="--every"):
        DriveExporter(tmp_path / "other", every=0)


def test_the_command_is_registered_and_checks_its_seeds(tmp_path: Path) -> None:
    args = build_parser().parse_args(["simlabels", "--out", str(tmp_path / "x"), "--seeds", "0,2"])
    with pytest.raises(ConfigError, match="odd one"):
        args.func(args)
    args = build_parser().parse_args(["sim", "--export-labels", str(tmp_path / "y"), "--every", "5"])
    assert args.export_labels == tmp_path / "y" and args.every == 5
    assert not (tmp_path / "x").exists()



@pytest.mark.slow
@pytest.mark.timeout(900)
def test_lanepilot_sim_exports_labels_at_the_pose_of_each_exported_frame(tmp_path: Path) -> None:
    """The closed loop for real (stages, pty, firmware): every 10th frame, labelled at its own pose."""
    track = Path(__file__).resolve().parent / "sim" / "tracks" / "ci-short.toml"
    labels, run = tmp_path / "labels", tmp_path / "run"
    cmd = [sys.executable, "-m", "lanepilot.cli", "sim", "--track", str(track), "--no-video", "--out", str(run),
           "--export-labels", str(labels), "--every", "10"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600, check=False,
                          env={**os.environ, "XDG_RUNTIME_DIR": str(tmp_path)})
    assert proc.returncode == 0, proc.stderr[-3000:]
    records = {r["frame"]: r for r in map(json.loads, (run / "frames.jsonl").read_text().splitlines())}
    exported = [json.loads(line) for line in (labels / "ego_lanes.jsonl").read_text().splitlines()]
    assert [r["frame"] for r in exported] == [k for k in sorted(records) if (k - 1) % 10 == 0]
    for label in exported:
        driven = records[label["frame"]]
        assert label["pose"]["lateral_m"] == pytest.approx(driven["lateral_m"], abs=2e-4), label["frame"]
        assert label["t_s"] == pytest.approx(driven["t_s"], abs=1e-3)
    info = tomllib.loads((labels / "source.toml").read_text())
    assert info["mode"] == "drive" and info["every"] == 10 and info["tracks"] == ["ci-short"]
    assert len(discover(labels, image_size)) == len(exported)
