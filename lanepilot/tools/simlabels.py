"""``lanepilot simlabels``: a labelled data set from the simulator, with no detector and no closed loop.

The car is placed at seeded poses along every built-in track, off the lane centre and turned as a
real car is while it drives (uniform within +-8 cm and +-10 degrees by default), in every world and
with every camera model, for several seeds; each frame is saved at the working size with its label
from the world's geometry (``lanepilot.sim.labels``). Because no detector drives the car, the poses
(and so the data set) do not change when the detector does. Poses come in clusters of 8 within 2 m
of track, each with its own offset and heading, since drawing the floor is most of a frame's cost.

Split, fixed before any tuning: a (world, camera, seed) set with an **even seed is for tuning**, an
odd seed for reporting. The sets go to ``OUT/1-tune/`` and ``OUT/2-report/``; each is a folder
``<world>-<camera>-s<seed>`` with ``source.toml``, ``ego_lanes.jsonl`` and ``frames/``, and the
frames of one world and camera are one eval source, ``sim-<world>-<camera>``, over both halves:

    lanepilot eval OUT/1-tune     # tune on this
    lanepilot eval OUT/2-report   # report this, untouched until the end
    lanepilot eval OUT            # everything (``eval --split`` picks the same halves: every set
                                  # holds as many frames, and 1-tune sorts first)

``python -m lanepilot.tools.simlabels --out runs/simlabels --frames 2400`` writes 2,400 frames with a
progress line every few seconds and ``OUT/dataset.toml`` with the counts and the rule.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import math
import sys
import time
import zlib
from pathlib import Path
from typing import Any

from lanepilot.base.config import ConfigError
from lanepilot.base.schema.lanes import LANE_MODELS

from .simcatalog import camera_names, camera_profile, named_profile, source_name, split_of, world_names, world_params

log = logging.getLogger("simlabels")

DEFAULT_SEEDS = (0, 1, 2, 3)
LATERAL_M = 0.08
HEADING_DEG = 10.0
CLUSTER = 8
CLUSTER_SPAN_M = 2.0
"""Poses come in clusters of CLUSTER within CLUSTER_SPAN_M along the track, each its own offset and
heading: the floor a frame sees is drawn once for its cluster (drawing it is most of a frame's cost)."""
SPLIT_DIRS = {"tune": "1-tune", "report": "2-report"}
PROGRESS_S = 3.0


# ---- one set ----------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class SetSpec:
    world: str
    camera: str
    seed: int
    frames: int

    @property
    def folder(self) -> str:
        return f"{SPLIT_DIRS[split_of(self.seed)]}/{self.world}-{self.camera}-s{self.seed}"


def pose_rng(spec: SetSpec) -> Any:
    """The poses' random generator: a pure function of world, camera and seed (stable across runs)."""
    import numpy as np

    return np.random.default_rng([spec.seed, zlib.crc32(spec.world.encode()), zlib.crc32(spec.camera.encode())])


def rows_in_roi(profile: str) -> tuple[float, float]:
    """Scoring rows inside a camera profile's ROI, where that camera sees the tapes: 30 % and 5 % of the
    way down from the ROI's top (the row the car's position is measured on), lower first.

    The shared README's rows (0.9 and 0.75 of the height) suit a dashcam; a small car's low camera
    sees a 50 cm lane's tapes leave the frame's sides well above them.
    """
    from lanepilot.base.config import load_config

    top = load_config(camera=profile).preprocess.roi_top_fraction
    return round(top + 0.3 * (1.0 - top), 3), round(top + 0.05 * (1.0 - top), 3)


def write_set(out: Path, spec: SetSpec, tracks: list[Any], lateral_m: float, heading_deg: float,
              rows: tuple[float, ...] | None, progress: Any, cluster: int = CLUSTER, first: int = 0
              ) -> dict[str, Any]:
    """Render and label one (world, camera, seed) set; returns its counts. Its clusters take the tracks
    in turn from the ``first``-th on, so sets too small to visit every track share them out. ``rows``
    None: the rows inside the camera profile's ROI (``rows_in_roi``)."""
    from lanepilot.sim.labels import place
    from lanepilot.sim.world import World

    from .labelwriter import SetInfo, SetWriter
    from .linewriter import LineLabelWriter

    rows = rows or rows_in_roi(camera_profile(spec.camera))
    info = SetInfo(name=source_name(spec.world, spec.camera), profile=camera_profile(spec.camera),
                   world=spec.world, camera=spec.camera, seed=spec.seed, split=split_of(spec.seed), mode="poses",
                   tracks=tuple(t.name for t in tracks), rows=rows,
                   details={"profile_named_by_camera": bool(named_profile(spec.camera)),
                            "lateral_m": [-lateral_m, lateral_m], "heading_deg": [-heading_deg, heading_deg],
                            "cluster": cluster, "cluster_span_m": CLUSTER_SPAN_M})
    params = world_params(spec.world, spec.camera, spec.seed)
    rng = pose_rng(spec)
    worlds: dict[str, World] = {}
    visible = 0
    lines = LineLabelWriter(out / spec.folder) if any(t.markings for t in tracks) else None
    with SetWriter(out / spec.folder, info) as writer:
        base = 0.0
        for j in range(spec.frames):
            track = tracks[(first + j // cluster) % len(tracks)]
            if j % cluster == 0:
                base = float(rng.uniform(0.0, max(0.0, track.lap_length_m - CLUSTER_SPAN_M)))
            world = worlds.get(track.name) or worlds.setdefault(track.name, World(track, params, None))
            s = base + float(rng.uniform(0.0, CLUSTER_SPAN_M))
            lateral = float(rng.uniform(-lateral_m, lateral_m))
            heading = float(rng.uniform(-heading_deg, heading_deg))
            pose = place(world, s, lateral, heading)
            record = writer.add(world.render(j), world, f"{j:05d}-{track.name}", {"track": track.name, "pose": pose})
            if lines is not None:
                visible += sum(len(p) for p in lines.add(world, record["image"]).values())
            visible += sum(1 for r in record["rows"].values() for side in ("left", "right")
                           if r[f"x_{side}"] is not None and not r[f"{side}_extrapolated"])
            progress(f"{spec.world} / {spec.camera} / seed {spec.seed}")
        if lines is not None:
            lines.close()
        counts = {"folder": spec.folder, "frames": writer.frames, "bytes": writer.bytes, "scorable_points": visible}
    return counts


class Progress:
    """A progress line at most every PROGRESS_S and at the end: frames, rate, what is being rendered."""

    def __init__(self, total: int) -> None:
        self.total = total
        self.done = 0
        self.start = time.monotonic()
        self._last = self.start

    def __call__(self, what: str) -> None:
        self.done += 1
        now = time.monotonic()
        if self.done == self.total or now - self._last >= PROGRESS_S:
            self._last = now
            filled = int(20 * self.done / max(1, self.total))
            log.info("[%s%s] %d/%d frames, %.0f s, %.1f frames/s (%s)", "#" * filled, "." * (20 - filled), self.done,
                     self.total, now - self.start, self.rate, what)

    @property
    def rate(self) -> float:
        elapsed = time.monotonic() - self.start
        return self.done / elapsed if elapsed > 0 else 0.0


def _rows(text: str) -> tuple[float, ...]:
    try:
        rows = tuple(float(r) for r in text.split(","))
    except ValueError:
        raise ConfigError(f"--rows: expected comma-separated fractions, got {text!r}") from None
    if not rows or not all(0.0 < r < 1.0 for r in rows) or list(rows) != sorted(rows, reverse=True):
        raise ConfigError(f"--rows: expected fractions in (0, 1), lower rows first, got {text!r}")
    return rows


def plan(frames: int, worlds: list[str], cameras: list[str], seeds: list[int]) -> list[SetSpec]:
    """Every (world, camera, seed) set, each with the same number of frames (at least ``frames`` in all)."""
    n_sets = len(worlds) * len(cameras) * len(seeds)
    each = max(1, math.ceil(frames / n_sets))
    return [SetSpec(w, c, s, each) for w in worlds for c in cameras for s in seeds]


def generate(out: Path, specs: list[SetSpec], tracks: list[Any], *, lateral_m: float = LATERAL_M,
             heading_deg: float = HEADING_DEG, rows: tuple[float, ...] | None = None,
             cluster: int = CLUSTER) -> dict[str, Any]:
    """Write every set below ``out`` and ``out/dataset.toml``; returns the summary."""
    progress = Progress(sum(s.frames for s in specs))
    sets = []
    for spec in specs:
        first = sum(-(-s.frames // cluster) for s in specs[:len(sets)])
        sets.append(write_set(out, spec, tracks, lateral_m, heading_deg, rows, progress, cluster, first))
    wall = time.monotonic() - progress.start
    summary = {"frames": sum(s["frames"] for s in sets), "bytes": sum(s["bytes"] for s in sets),
               "wall_s": round(wall, 1), "frames_per_s": round(progress.rate, 2),
               "split_rule": "a (world, camera, seed) set with an even seed is for tuning, an odd seed for reporting",
               "worlds": sorted({s.world for s in specs}), "cameras": sorted({s.camera for s in specs}),
               "seeds": sorted({s.seed for s in specs}), "tracks": [t.name for t in tracks],
               "tune_frames": sum(s["frames"] for s in sets if s["folder"].startswith(SPLIT_DIRS["tune"])),
               "report_frames": sum(s["frames"] for s in sets if s["folder"].startswith(SPLIT_DIRS["report"]))}
    text = "# lanepilot simlabels: what this data set holds and how it is split\n" + "".join(
        f"{key} = {json.dumps(value)}\n" for key, value in summary.items())
    text += "".join("\n[[set]]\n" + "".join(f"{k} = {json.dumps(v)}\n" for k, v in s.items()) for s in sets)
    (out / "dataset.toml").write_text(text, encoding="utf-8")
    return summary


# ---- command ------------------------------------------------------------------------------------------


def _names(text: str | None, available: list[str], what: str) -> list[str]:
    if not text:
        return available
    chosen = [n.strip() for n in text.split(",") if n.strip()]
    unknown = [n for n in chosen if n not in available]
    if unknown:
        raise ConfigError(f"unknown {what}: {', '.join(unknown)} (have {', '.join(available)})")
    return chosen


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", type=Path, required=True, help="a new folder for the data set (e.g. runs/simlabels)")
    p.add_argument("--frames", type=int, default=2400, help="frames in all, spread evenly over the sets (2400)")
    p.add_argument("--worlds", help="comma-separated worlds (default: every world)")
    p.add_argument("--cameras", help="comma-separated camera models (default: every camera model)")
    p.add_argument("--seeds", default=",".join(str(s) for s in DEFAULT_SEEDS),
                   help="comma-separated seeds; even seeds tune, odd seeds report (default 0,1,2,3)")
    p.add_argument("--tracks", help="comma-separated built-in tracks (default: every built-in track of the lane model)")
    p.add_argument("--lane-model", default="pair", choices=LANE_MODELS,
                   help="the tracks' lane model (default pair, the ten; centre or centre+edge: the centre-line "
                        "tracks, whose sets also get centre_line.json and for centre+edge edge_line.json)")
    p.add_argument("--lateral", type=float, default=LATERAL_M, metavar="M", help="offsets within +-M (0.08)")
    p.add_argument("--heading", type=float, default=HEADING_DEG, metavar="DEG", help="headings within +-DEG (10)")
    p.add_argument("--rows", default="auto", metavar="FRACTIONS",
                   help="scoring rows as fractions of the height, lower first; auto (the default): 30%% and 5%% "
                        "of the way down the camera profile's ROI (the shared README's are 0.9,0.75)")
    p.add_argument("--list", action="store_true", help="list worlds, camera models and their profiles, and exit")


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``lanepilot simlabels``."""
    p = subparsers.add_parser("simlabels", help="write labelled simulator frames (every world and camera) for eval",
                              description=__doc__.splitlines()[0])
    add_arguments(p)
    p.set_defaults(func=cmd_simlabels)


def cmd_simlabels(args: argparse.Namespace) -> int:
    from lanepilot.sim.trackfile import builtin_tracks

    worlds = _names(args.worlds, world_names(), "world")
    cameras = _names(args.cameras, camera_names(), "camera model")
    if args.list:
        for camera in cameras:
            log.info("camera model %-16s profile %s", camera, camera_profile(camera))
        log.info("worlds: %s", ", ".join(worlds))
        return 0
    try:
        seeds = [int(s) for s in args.seeds.split(",") if s.strip()]
    except ValueError:
        raise ConfigError(f"--seeds: expected comma-separated integers, got {args.seeds!r}") from None
    if not {split_of(s) for s in seeds} >= {"tune", "report"}:
        raise ConfigError("--seeds needs an even seed (tuning) and an odd one (reporting)")
    if args.frames < 1:
        raise ConfigError("--frames must be >= 1")
    rows = None if args.rows == "auto" else _rows(args.rows)
    available = {t.name: t for t in builtin_tracks(args.lane_model)}
    tracks = [available[n] for n in _names(args.tracks, list(available), "track")]
    specs = plan(args.frames, worlds, cameras, seeds)
    log.info("%d sets (%d worlds x %d camera models x %d seeds), %d frames each, over %d tracks -> %s", len(specs),
             len(worlds), len(cameras), len(seeds), specs[0].frames, len(tracks), args.out)
    summary = generate(args.out, specs, tracks, lateral_m=args.lateral, heading_deg=args.heading, rows=rows)
    log.info("%d frames (%d tuning, %d reporting), %.1f MB, %.1f frames/s, in %s", summary["frames"],
             summary["tune_frames"], summary["report_frames"], summary["bytes"] / 1e6, summary["frames_per_s"],
             args.out)
    return 0


def main(argv: list[str] | None = None) -> int:
    """``python -m lanepilot.tools.simlabels``: the same command without the main CLI."""
    from lanepilot.base.lifecycle import setup_logging

    parser = argparse.ArgumentParser(prog="python -m lanepilot.tools.simlabels", description=__doc__.splitlines()[0])
    add_arguments(parser)
    args = parser.parse_args(argv if argv is not None else sys.argv[1:])
    setup_logging("simlabels")
    try:
        return cmd_simlabels(args)
    except ConfigError as error:
        log.error("%s", error)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
