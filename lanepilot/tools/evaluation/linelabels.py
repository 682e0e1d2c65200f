"""Single-line labels (issue 17): a JSON file mapping each image name to points along one line.

``{"12.jpg": [[x, y], [x, y], ...]}``, the points in image pixels, nearest the car first. A folder
holds one file per line it labels, named for the line: ``centre_line.json`` (the line the car follows,
or a road's centre line) and ``edge_line.json`` (the edge line right of the car's lane, on a
Duckietown road). Image names are relative to the file's folder. Any such file below the data folder
is a labelled source, named as its folder is (``source_of``), or as the ``source.toml`` beside it
says (its ``name``, and the ``camera`` profile its frames are read with), as for pair labels.

The project also labels frames of its own, kept here beside the held-out labels: ``line_labels/<folder>``
holds the line files of the data folder's ``<folder>`` (its images stay where they are; nothing is
copied), and they join whenever that folder is below the data folder being scored.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import os
import tomllib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from .labels import LINE_LABEL_FILES, SOURCE_FILE, source_of

__all__ = ["LINE_FILES", "LINE_LABELS_DIR", "LineLabel", "discover_lines", "load_line_file", "split_lines"]

log = logging.getLogger(__name__)

LINE_FILES = dict(zip(LINE_LABEL_FILES, ("centre", "edge"), strict=True))
"""File name -> the line it labels."""
LINE_LABELS_DIR = Path(__file__).with_name("line_labels")


@dataclass(frozen=True)
class LineLabel:
    """One frame's labelled line: where its image is, its source, which line, and the points."""

    image: Path
    source: str
    line: str
    width: int
    height: int
    points: tuple[tuple[float, float], ...]
    label_file: str = ""
    camera: str = ""
    """The camera profile the folder's ``source.toml`` names, or empty: the source's default."""

    @property
    def key(self) -> tuple[str, str]:
        """One label per image and line."""
        return str(self.image.resolve()), self.line


def _points(value: object, where: str) -> tuple[tuple[float, float], ...]:
    if not isinstance(value, list) or not value:
        raise ValueError(f"{where}: expected a non-empty list of [x, y] points, got {value!r}")
    points = []
    for point in value:
        if (not isinstance(point, list | tuple) or len(point) != 2
                or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in point)
                or not all(math.isfinite(v) for v in point)):
            raise ValueError(f"{where}: expected [x, y] numbers, got {point!r}")
        points.append((float(point[0]), float(point[1])))
    return tuple(points)


def load_line_file(
    path: Path, images: Path, source: str, size_of: Callable[[Path], tuple[int, int] | None]
) -> list[LineLabel]:
    """Every frame a line file labels whose image exists below ``images``; errors name file and image."""
    line = LINE_FILES.get(path.name)
    if line is None:
        raise ValueError(f"{path}: a line label file is named {' or '.join(LINE_FILES)}")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as error:
        raise ValueError(f"{path}: not a JSON line label file: {error}") from None
    if not isinstance(data, dict):
        raise ValueError(f"{path}: expected an object mapping image names to points")
    labels = []
    for name, value in sorted(data.items()):
        points = _points(value, f"{path}: {name!r}")
        image = images / name
        size = size_of(image)
        if size is None:
            log.warning("%s: image %s is missing; skipped", path, image)
            continue
        labels.append(LineLabel(image, source, line, size[0], size[1], points, str(path)))
    return labels


def _line_files(root: Path) -> list[Path]:
    found = [Path(folder) / name for folder, _, names in os.walk(root, followlinks=True)
             for name in names if name in LINE_FILES]
    return sorted(found)


def _described(folder: Path, default: str) -> tuple[str, str]:
    """(source name, camera profile) of a folder: its ``source.toml``'s (as the simulator's label
    export writes one beside its frames), else ``default`` and the source's default camera."""
    meta_path = folder / SOURCE_FILE
    if not meta_path.is_file():
        return default, ""
    try:
        meta = tomllib.loads(meta_path.read_text(encoding="utf-8"))
        return str(meta["name"]), str(meta.get("camera", ""))
    except (OSError, KeyError, tomllib.TOMLDecodeError) as error:
        raise ValueError(f"{meta_path}: not a source description: {error}") from None


def discover_lines(root: Path, size_of: Callable[[Path], tuple[int, int] | None]) -> list[LineLabel]:
    """Every single-line label below ``root``: its own line files first, then the project's own."""
    chosen: dict[tuple[str, str], LineLabel] = {}
    for path in _line_files(root):
        relative = path.parent.relative_to(root)
        source, camera = _described(path.parent, source_of(relative) if relative.parts else root.resolve().name)
        for label in load_line_file(path, path.parent, source, size_of):
            chosen.setdefault(label.key, dataclasses.replace(label, camera=camera))
    for path in _line_files(LINE_LABELS_DIR) if LINE_LABELS_DIR.is_dir() else []:
        relative = path.parent.relative_to(LINE_LABELS_DIR)
        images = root / relative
        if not images.is_dir() and root.resolve().name == relative.name:
            images = root  # that folder scored on its own
        if images.is_dir():
            for label in load_line_file(path, images, source_of(relative), size_of):
                chosen.setdefault(label.key, label)
    labels = sorted(chosen.values(), key=lambda lab: (lab.source, str(lab.image), lab.line))
    if labels:
        log.info("%d single-line labels below %s", len(labels), root)
    return labels


def split_lines(labels: list[LineLabel], split: str) -> list[LineLabel]:
    """``--split`` for line labels: each source's images in path order, the first half (rounded up)
    to tune on, the rest to report on, as ``runner.split_frames``; an image's lines stay together."""
    if split == "all":
        return list(labels)
    if split not in ("tune", "report"):
        raise ValueError(f"split must be one of all, tune, report, got {split!r}")
    chosen = []
    for source in sorted({label.source for label in labels}):
        images = sorted({str(label.image) for label in labels if label.source == source})
        half = set(images[: (len(images) + 1) // 2])
        chosen += [lab for lab in labels if lab.source == source and (str(lab.image) in half) == (split == "tune")]
    return chosen
