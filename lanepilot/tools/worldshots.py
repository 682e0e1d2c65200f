"""``python -m lanepilot.tools.worldshots``: each world beside the real footage it imitates, and the
numbers that matched them.

For every world: the real frames its file names (``reference``, below the shared lane data), three
simulated frames of the world on a track at 320x240, one picture (``docs/worlds/<world>.png``: real
above, simulated below), and one table for all (``docs/worlds/measurements.md``) with the same
measurements on both: the floor's colour (median HSV between the tapes at the bottom of the frame),
its fine texture (the spread of grey levels around a 1.5 px blur there), the tape's colour and width
(at the labelled or true tape centres, rows 0.9 H and 0.75 H), and the share of saturated pixels below the horizon
(specular highlights). The simulated frames are shot through a camera model of ``sim/cameras``
(``--camera``, default ``wide-low``, the DeepPiCar's lens and height) when the simulator has them,
on the s-bends track, or on a built-in track of the world's own name (the Duckietown road).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import math
import os
import sys
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from .worldmeasure import Stats, measure, table
from .worldtiming import timing

log = logging.getLogger("worldshots")

SIZE = (320, 240)
PER_ROW = 3
TAPE_ROWS = (0.9, 0.75)
"""The scoring rows of the labels (y = int(0.9 H) and int(0.75 H)): tapes are measured where they cross them."""
TRACK = "s-bends"
POSES = ((1.0, 0.01, 2.0), (7.5, -0.02, -3.0), (13.0, 0.02, 4.0))
"""(s metres along the track, lateral offset m, heading error degrees) of the simulated frames."""
LANE_WIDTH_M = 0.30
"""The pictures' lane: the DeepPiCar lane seen from its 0.10 m camera (tapes 286 px apart at row 216 of
320x240, the lens's f = 123 px) is about 0.30 m between tape centres, narrower than the tracks' 0.55."""


def fit(image: np.ndarray) -> np.ndarray:
    """Centre-crop to 4:3 and resize to 320x240."""
    h, w = image.shape[:2]
    if w * 3 > h * 4:
        cut = (w - h * 4 // 3) // 2
        image = image[:, cut:w - cut]
    else:
        cut = (h - w * 3 // 4) // 2
        image = image[cut:h - cut]
    return cv2.resize(image, SIZE, interpolation=cv2.INTER_AREA)


def reference_frames(data: Path, refs: tuple[str, ...]) -> list[Path]:
    """The reference images: files as named, and PER_ROW spread evenly through each named folder."""
    out: list[Path] = []
    for ref in refs:
        path = data / ref
        if path.is_dir():
            files = sorted(p for p in path.iterdir() if p.suffix.lower() in (".png", ".jpg", ".jpeg"))
            out += [files[int(i)] for i in np.linspace(0, len(files) - 1, PER_ROW)] if files else []
        elif path.is_file():
            out.append(path)
    return out[:PER_ROW]


def _labels(data: Path) -> dict[str, list[tuple[int, float | None]]]:
    """Labelled tape centres (row, x at 320x240) by image path, from ego_lanes.jsonl (tape tracks only)."""
    path = data / "ego_lanes.jsonl"
    out: dict[str, list[tuple[int, float | None]]] = {}
    if not path.is_file():
        return out
    for line in path.read_text().splitlines():
        rec = json.loads(line)
        if rec.get("labelled_by") != "lanepilot":
            continue
        scale = SIZE[0] / rec["width"]
        tapes: list[tuple[int, float | None]] = []
        for share in TAPE_ROWS:
            row = rec["rows"].get(str(int(share * rec["height"])), {})
            for k in ("x_left", "x_right"):
                ok = row.get(k) is not None and not row.get(f"{k[2:]}_extrapolated")
                tapes.append((int(share * SIZE[1]), row[k] * scale if ok else None))
        out[rec["image"]] = tapes
    return out


class Shooter:
    """Simulated frames of one world on a track, through a camera model when there is one."""

    def __init__(self, world_name: str, camera: str, seed: int | None, lane_width_m: float = LANE_WIDTH_M) -> None:
        from lanepilot.sim.trackfile import load_track
        from lanepilot.sim.world import World, WorldParams

        self.camera_model = _camera_model(camera)
        params = WorldParams(world=world_name, world_seed=seed, world_from_track=False)
        if self.camera_model is not None:
            params = WorldParams(world=world_name, world_seed=seed, world_from_track=False,
                                 mount=self.camera_model.mount)
        self.track_name = own_track(world_name) or TRACK
        track = load_track(self.track_name)
        if self.track_name == TRACK:
            track = dataclasses.replace(track, lane_width_m=lane_width_m - track.tape_width_m)
        self.world = World(track, params, None)
        self.lens = self.camera_model.lens() if self.camera_model is not None else None

    def frame(self, k: int, s: float, lateral: float, heading_deg: float
              ) -> tuple[np.ndarray, list[tuple[int, float | None]]]:
        """The frame at a pose (320x240 BGR) and the tapes' true centres (row, x) at the scoring rows."""
        from lanepilot.sim.camera import View

        w = self.world
        i = w.line.index_of(s)
        x, y = w.line.offset_xy(lateral, np.array([i]))[0]
        w.place(float(x), float(y), float(w.line.psi[i]) + math.radians(heading_deg))
        half = w.track.line_offset_m
        if self.camera_model is None or self.lens is None:
            image = fit(w.render(k))
            view = View.of(w.pose(), w.mount, w.working)
        else:
            image = fit(self._through_camera(k))
            view = View.of(w.pose(), w.mount, self.camera_model.intrinsics.scaled(*SIZE))
        idx = w.line.ahead(w.progress.index, 3.0, behind_m=0.3)
        tapes: list[tuple[int, float | None]] = []
        for share in TAPE_ROWS:
            row = int(share * SIZE[1])
            for lateral_m in (half, -half):
                uv, depth = view.project_floor(w.line.offset_xy(lateral_m, idx))
                tapes.append((row, _crossing(uv, depth, row)))
        return image, tapes

    def _through_camera(self, k: int) -> np.ndarray:
        from lanepilot.sim.camera import View
        from lanepilot.sim.render import Renderer
        from lanepilot.sim.sensor import Sensor

        assert self.camera_model is not None and self.lens is not None
        w = self.world
        render_k = self.lens.render_intrinsics()
        renderer = Renderer(w.texture, render_k, w.params.look, w.params.seed, w.scenery)
        scene = renderer.scene(View.of(w.pose(), w.mount, render_k))
        image = self.lens.remap(scene)
        model_k = self.camera_model.intrinsics
        sensor = Sensor(self.camera_model.sensor, model_k.width, model_k.height, model_k.f, seed=k)
        state = sensor.initial_state()
        for step in range(12):
            out, state = sensor.process(image, state, k, 0.1 * step)
        return out


def own_track(world_name: str) -> str | None:
    """A built-in track named as the world (the Duckietown road): the world is shot on its own road,
    whose lines are its pair's offsets (the centre and edge line of a 21 cm lane), not on s-bends."""
    from lanepilot.sim.trackfile import TrackError, load_track

    try:
        return load_track(world_name).name
    except TrackError:
        return None


def _camera_model(name: str) -> Any:
    """The simulator's camera model ``name``, or None when it has none (then the built-in pinhole)."""
    if name == "pinhole":
        return None
    try:
        from lanepilot.sim import camerafile  # type: ignore[attr-defined]
    except ImportError:
        log.warning("this simulator has no camera models: the pinhole Pi camera instead of %s", name)
        return None
    return camerafile.load(name)


def _crossing(uv: np.ndarray, depth: np.ndarray, row: float) -> float | None:
    v = uv[:, 1] - row
    ok = (depth[:-1] > 0.05) & (depth[1:] > 0.05) & (v[:-1] * v[1:] <= 0) & (v[:-1] != v[1:])
    hits = np.flatnonzero(ok)
    if not len(hits):
        return None
    i = int(hits[0])
    t = -v[i] / (v[i + 1] - v[i])
    return float(uv[i, 0] + t * (uv[i + 1, 0] - uv[i, 0]))


def _caption(image: np.ndarray, text: str) -> np.ndarray:
    out = image.copy()
    cv2.rectangle(out, (0, 0), (out.shape[1], 16), (0, 0, 0), -1)
    cv2.putText(out, text, (4, 12), cv2.FONT_HERSHEY_SIMPLEX, 0.38, (255, 255, 255), 1, cv2.LINE_AA)
    return out


def _strip(images: list[np.ndarray]) -> np.ndarray:
    blank = np.full((SIZE[1], SIZE[0], 3), 32, np.uint8)
    images = (images + [blank] * PER_ROW)[:PER_ROW]
    return np.hstack(images)


def shoot(world_name: str, data: Path, out: Path, camera: str, seed: int | None,
          labels: dict[str, list[tuple[int, float | None]]]) -> tuple[Stats, Stats, list[str]]:
    from lanepilot.sim import worldfile

    spec = worldfile.load(world_name)
    real, real_stats = [], Stats()
    names = []
    for path in reference_frames(data, spec.reference):
        image = cv2.imread(str(path))
        if image is None:
            continue
        small = fit(image)
        rel = path.relative_to(data).as_posix()
        measure(small, real_stats, labels.get(rel, []))
        real.append(_caption(small, f"real: {rel}"[:60]))
        names.append(rel)
    shooter = Shooter(world_name, camera, seed)
    sim, sim_stats = [], Stats()
    for k, pose in enumerate(POSES):
        image, tapes = shooter.frame(k, *pose)
        measure(image, sim_stats, tapes)
        sim.append(_caption(image, f"sim: {world_name}, {camera}, {shooter.track_name} at {pose[0]:g} m"))
    out.mkdir(parents=True, exist_ok=True)
    picture = np.vstack([_strip(real), _strip(sim)])
    cv2.imwrite(str(out / f"{world_name}.png"), picture)
    return real_stats, sim_stats, names


def main(argv: list[str] | None = None) -> int:
    from lanepilot.base.lifecycle import setup_logging
    from lanepilot.sim import worldfile

    parser = argparse.ArgumentParser(prog="python -m lanepilot.tools.worldshots", description=__doc__.split("\n")[0])
    parser.add_argument("--data", type=Path, help="shared lane data (default $LANEPILOT_DATA or ../shared/data/lanes)")
    parser.add_argument("--out", type=Path, default=Path("docs") / "worlds", help="output folder (docs/worlds)")
    parser.add_argument("--worlds", help="comma-separated worlds (default: every built-in world)")
    parser.add_argument("--camera", default="wide-low", help="camera model of sim/cameras, or pinhole (wide-low)")
    parser.add_argument("--seed", type=int, help="the worlds' seed (default: each file's)")
    parser.add_argument("--timing", action="store_true", help="only measure ms a frame (World.render) in each world")
    args = parser.parse_args(argv if argv is not None else sys.argv[1:])
    setup_logging("lanepilot")
    if args.timing:
        for name in args.worlds.split(",") if args.worlds else worldfile.names():
            t = timing(name)
            log.info("%-8s %5.1f ms a frame (median), %5.1f with its %d floor tiles drawn on the way (%.0f ms a tile)",
                     name, t["median_ms"], t["mean_ms"], t["tiles"], t["tile_ms"])
        return 0
    env = os.environ.get("LANEPILOT_DATA")
    data = args.data or (Path(env) if env else Path("..") / "shared" / "data" / "lanes")
    if not data.is_dir():
        log.error("%s: no lane data folder (give --data or set LANEPILOT_DATA)", data)
        return 2
    chosen = args.worlds.split(",") if args.worlds else [n for n in worldfile.names() if worldfile.load(n).reference]
    labels = _labels(data)
    rows: list[tuple[str, str, Stats]] = []
    for name in chosen:
        real, sim, refs = shoot(name, data, args.out, args.camera, args.seed, labels)
        rows += [(name, "real: " + ", ".join(refs), real), (name, f"sim ({args.camera})", sim)]
        log.info("%s: %s", name, args.out / f"{name}.png")
    text = ("# Worlds against the footage they imitate\n\nWritten by `python -m lanepilot.tools.worldshots "
            f"--camera {args.camera}`; sim/README.md (Worlds) says how to read it.\n\n{table(rows)}\n")
    (args.out / "measurements.md").write_text(text)
    for line in table(rows).splitlines():
        log.info("%s", line)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
