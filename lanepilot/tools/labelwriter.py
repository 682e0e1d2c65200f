"""One folder of labelled simulator frames, written as ``lanepilot eval`` reads a source of its own.

The folder holds ``source.toml`` (the source's name, the camera profile to read it with, and where
the frames came from: world, camera model, seed, tracks, split), ``ego_lanes.jsonl`` (one label a
frame, ``lanepilot.sim.labels``) and ``frames/*.png``. Each frame is the image the capture stage gets:
the world's camera frame resized to the working size as ``capture`` resizes it (``resize_to``), and
saved losslessly. Lines are flushed as they are written, so a cut-short run leaves usable frames.
"""

from __future__ import annotations

import json
import logging
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

import cv2
import numpy as np

from lanepilot.base.config import ConfigError
from lanepilot.sim.labels import ROW_FRACTIONS, Labeller
from lanepilot.sim.world import World
from lanepilot.stages.capture.source import resize_to

from .simcatalog import camera_profile, source_name, split_of, world_of

log = logging.getLogger("simlabels")

SOURCE_FILE = "source.toml"
EGO_FILE = "ego_lanes.jsonl"
FRAMES_DIR = "frames"


@dataclass(frozen=True)
class SetInfo:
    """What ``source.toml`` says: the eval source and camera profile, then the frames' provenance."""

    name: str
    profile: str
    world: str
    camera: str
    seed: int
    split: str
    mode: str
    tracks: tuple[str, ...]
    rows: tuple[float, ...] = ROW_FRACTIONS
    details: dict[str, Any] = field(default_factory=dict)

    def toml(self) -> str:
        # JSON scalars and arrays of them are valid TOML values, which keeps this writer a few lines.
        lines = [
            "# Labelled simulator frames (lanepilot simlabels / lanepilot sim --export-labels): the labels are",
            "# the world's geometry (the tape centres at the scoring rows), not any detector's output.",
            f"name = {json.dumps(self.name)}  # the source lanepilot eval scores them as",
            f"camera = {json.dumps(self.profile)}  # the camera profile they are read with",
            f"world = {json.dumps(self.world)}",
            f"camera_model = {json.dumps(self.camera)}",
            f"seed = {self.seed}",
            f"split = {json.dumps(self.split)}",
            f"mode = {json.dumps(self.mode)}",
            f"tracks = {json.dumps(list(self.tracks))}",
            f"row_fractions = {json.dumps(list(self.rows))}",
        ]
        lines += [f"{key} = {json.dumps(value)}" for key, value in self.details.items()]
        return "\n".join(lines) + "\n"


class SetWriter:
    """Writes frames and labels into one set folder; ``add`` takes a camera frame of a world placed now."""

    def __init__(self, folder: Path, info: SetInfo) -> None:
        self.folder = folder
        self.info = info
        if (folder / EGO_FILE).exists():
            raise ConfigError(f"{folder}: already holds labelled frames; choose a new folder")
        (folder / FRAMES_DIR).mkdir(parents=True, exist_ok=True)
        (folder / SOURCE_FILE).write_text(info.toml(), encoding="utf-8")
        self._labels: TextIO = (folder / EGO_FILE).open("w", encoding="utf-8")
        self._labellers: dict[int, Labeller] = {}
        self.frames = 0
        self.bytes = 0

    def labeller(self, world: World) -> Labeller:
        key = id(world)
        if key not in self._labellers:
            self._labellers[key] = Labeller(world, self.info.rows)
        return self._labellers[key]

    def add(self, image: np.ndarray, world: World, stem: str, extra: dict[str, Any] | None = None) -> dict[str, Any]:
        """Save ``image`` (the world's camera frame as rendered now) and its label; returns the label."""
        k = world.working
        small = resize_to(image, k.width, k.height)
        relative = f"{FRAMES_DIR}/{stem}.png"
        path = self.folder / relative
        if not cv2.imwrite(str(path), small):
            raise OSError(f"{path}: could not write the frame")
        self.bytes += path.stat().st_size
        record = self.labeller(world).record(relative, extra)
        self._labels.write(json.dumps(record) + "\n")
        self._labels.flush()
        self.frames += 1
        return record

    def close(self) -> None:
        self._labels.close()

    def __enter__(self) -> SetWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class DriveExporter:
    """The closed loop's hook: every ``every``-th rendered frame and its label, with the car's state.

    The set folder is opened at the first frame, from the world as it runs (its world, camera model
    and seed name the source), so it describes what was really rendered.
    """

    def __init__(self, folder: Path, every: int, details: dict[str, Any] | None = None) -> None:
        if every < 1:
            raise ConfigError(f"--every must be >= 1, got {every}")
        if (folder / EGO_FILE).exists():
            raise ConfigError(f"{folder}: already holds labelled frames; choose a new folder")
        self.folder = folder
        self.every = every
        self.details = {"every": every, **(details or {})}
        self.writer: SetWriter | None = None

    def open(self, world: World) -> SetWriter:
        name, camera = world_of(world)
        seed = int(world.params.seed)
        info = SetInfo(name=source_name(name, camera), profile=camera_profile(camera), world=name, camera=camera,
                       seed=seed, split=split_of(seed), mode="drive", tracks=(world.track.name,),
                       details=self.details)
        return SetWriter(self.folder, info)

    def __call__(self, k: int, image: np.ndarray, world: World) -> None:
        if k % self.every:
            return
        if self.writer is None:
            self.writer = self.open(world)
        pr = world.progress
        extra = {"frame": k + 1, "t_s": world.t_ms / 1000.0, "track": world.track.name,
                 "pose": {"s_m": round(pr.s_lap, 3), "lateral_m": round(pr.lateral, 4),
                          "heading_deg": round(float(np.degrees(pr.heading_error)), 2)}}
        self.writer.add(image, world, f"{k + 1:06d}", extra)

    def close(self) -> None:
        if self.writer is not None:
            self.writer.close()
            log.info("%s: %d labelled frames (every %d), %.1f MB", self.folder, self.writer.frames, self.every,
                     self.writer.bytes / 1e6)
