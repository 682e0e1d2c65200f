"""The single-line label files of one folder of simulator frames: ``centre_line.json``, ``edge_line.json``.

Beside ``labelwriter`` (the frames and their pair labels, ``ego_lanes.jsonl``) for frames of a
centre-line track: the same frames get their line's points (``lanepilot.sim.linelabels``) keyed by
the frame's path relative to the folder, as ``ego_lanes.jsonl`` names them. A JSON object cannot be
appended to, so each file is rewritten every ``FLUSH_EVERY`` frames and at the end, through a
temporary file: a cut-short run still leaves valid files.
"""

from __future__ import annotations

import json
import logging
import os
from pathlib import Path

import numpy as np

from lanepilot.sim.linelabels import FILES, frame_labels
from lanepilot.sim.world import World

from .labelwriter import FRAMES_DIR, DriveExporter

log = logging.getLogger("simlabels")

FLUSH_EVERY = 50


class LineLabelWriter:
    """Collects the points of each labelled marking per frame and writes one JSON file per role."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self.labels: dict[str, dict[str, list[list[float]]]] = {}
        self._pending = 0

    def add(self, world: World, image: str) -> dict[str, list[list[float]]]:
        """Label the frame the world sees now, saved at ``image`` (relative to the folder). A line that is
        nowhere in the frame gets no entry (the format has no empty labels: eval refuses them)."""
        found = frame_labels(world)
        for role, points in found.items():
            if points:
                self.labels.setdefault(role, {})[image] = points
        self._pending += 1
        if self._pending >= FLUSH_EVERY:
            self.flush()
        return found

    def flush(self) -> None:
        for role, labels in self.labels.items():
            path = self.folder / FILES[role]
            temporary = path.with_suffix(".json.tmp")
            temporary.write_text(json.dumps(labels, indent=0) + "\n", encoding="utf-8")
            os.replace(temporary, path)
        self._pending = 0

    def close(self) -> None:
        self.flush()
        for role, labels in self.labels.items():
            log.info("%s: %d frames, %d points", self.folder / FILES[role], len(labels),
                     sum(len(p) for p in labels.values()))


class DriveLineExporter:
    """``lanepilot sim --export-labels`` on a centre-line track: the drive exporter's frames and labels,
    and the line labels of the same frames (the exporter names frame k ``frames/<k + 1>.png``)."""

    def __init__(self, drive: DriveExporter) -> None:
        self.drive = drive
        self.lines = LineLabelWriter(drive.folder)

    def __call__(self, k: int, image: np.ndarray, world: World) -> None:
        self.drive(k, image, world)
        if k % self.drive.every or not world.track.markings:
            return
        relative = f"{FRAMES_DIR}/{k + 1:06d}.png"
        if not (self.drive.folder / relative).exists():
            raise RuntimeError(f"{self.drive.folder / relative}: the drive exporter did not write the frame the "
                               "line labels name (its frame names changed?)")
        self.lines.add(world, relative)

    def close(self) -> None:
        self.drive.close()
        self.lines.close()
