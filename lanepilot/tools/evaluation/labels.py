"""Labelled frames: the three label formats read into one shape, each frame from exactly one source.

``ego_lanes.jsonl`` (see ``../shared/data/lanes/README.md``) already gives the ego lanes' x at the two
scoring rows. TuSimple JSON and CULane ``.lines.txt`` give whole lanes; ``ego_rows`` derives the same two
rows from them the way the README describes (the lanes nearest the image centre on each side,
interpolated, or extrapolated linearly where a label stops short), so a frame scores the same whichever
file it came from. ``discover`` reads a folder and keeps one label per image: ``ego_lanes.jsonl`` for the
frames it lists, else the raw format.

A folder that carries a ``source.toml`` beside its ``ego_lanes.jsonl`` is a source of its own (the
simulator's labelled frames are written so): the file names the source and the camera profile its
frames are read with, so a data set says itself how to score it. Its frames join every folder above it.

The project also labels frames of its own (``held_out_labels.jsonl`` here, in the ego_lanes format,
image paths relative to the data folder): frames no setting was tuned on, from another camera on
other days, so a detector fitted to the dev frames shows it. They join a folder's labels whenever
their images are below it.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import os
import tomllib
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = [
    "EGO_FILE",
    "HELD_OUT_FILE",
    "LINE_LABEL_FILES",
    "SOURCE_FILE",
    "FrameLabel",
    "RowLabel",
    "TUSIMPLE_NATIVE_SIZE",
    "discover",
    "ego_rows",
    "finite",
    "group_by_source",
    "load_culane",
    "load_ego_lanes",
    "load_source_folder",
    "own_cameras",
    "load_tusimple",
    "scoring_rows",
    "source_folders",
    "source_of",
]

log = logging.getLogger(__name__)

EGO_FILE = "ego_lanes.jsonl"
SOURCE_FILE = "source.toml"
LINE_LABEL_FILES = ("centre_line.json", "edge_line.json")
"""Single-line label files (``linelabels``): a source folder may hold these instead of ``EGO_FILE``."""
HELD_OUT_FILE = Path(__file__).with_name("held_out_labels.jsonl")
# TuSimple's own frames are 1280x720; a label file whose rows reach past an image's height was written
# for that size (the official labels beside a downscaled copy) and is scaled to the image.
TUSIMPLE_NATIVE_SIZE = (1280, 720)
# Scoring rows, as fractions of the height (the README's y = int(0.9*H) and int(0.75*H)).
ROW_FRACTIONS = (0.9, 0.75)
# Folder-name fragments that name a source, and the source each names; first match wins.
SOURCE_NAMES = (
    ("tusimple", "tusimple"),
    ("culane", "culane"),
    ("deeppicar", "tape"),
    ("tape", "tape"),
    ("udacity_advanced", "held-out-dashcam"),
)
# At least two label points are needed to extrapolate; a few of the nearest give a steadier slope.
_EXTRAPOLATION_POINTS = 5


@dataclass(frozen=True)
class RowLabel:
    """The ego lanes at one scoring row ``y``: x of each (None when not labelled) and the lane centre."""

    y: int
    x_left: float | None
    x_right: float | None
    left_extrapolated: bool = False
    right_extrapolated: bool = False
    lane_center_x: float | None = None


@dataclass(frozen=True)
class FrameLabel:
    """One labelled frame: where its image is, which source it belongs to, and its two scoring rows.

    ``sequence`` names the run of frames it belongs to (frames of one video, in order), or is empty
    for a frame that stands alone; the runner tracks lanes only across a sequence. ``camera`` is the
    camera profile the frame's own folder names (``source.toml``), or empty: the source's default.
    """

    image: Path
    source: str
    label_format: str
    width: int
    height: int
    rows: tuple[RowLabel, ...]
    sequence: str = ""
    camera: str = ""

    @property
    def key(self) -> str:
        """The image's resolved path: one label per key."""
        return str(self.image.resolve())

    def labelled(self, side: str) -> bool:
        """True when this side has a label at some row."""
        return any(getattr(r, f"x_{side}") is not None for r in self.rows)

    @property
    def both_labelled(self) -> bool:
        """True when both ego lanes are labelled (at every scoring row, as ``both_ego_lanes_labeled``)."""
        return all(r.x_left is not None and r.x_right is not None for r in self.rows)


def source_of(relative: str | Path) -> str:
    """The source a frame belongs to, from its path below the data folder (e.g. ``deeppicar/...``: tape)."""
    parts = Path(relative).parts
    top = parts[0].lower() if parts else ""
    for fragment, name in SOURCE_NAMES:
        if fragment in top:
            return name
    return top or "frames"


def scoring_rows(height: int) -> tuple[int, int]:
    """The two scoring rows of a frame this tall, lower first."""
    return int(ROW_FRACTIONS[0] * height), int(ROW_FRACTIONS[1] * height)


def _x_at(lane: np.ndarray, y: float) -> tuple[float, bool] | None:
    """x of a labelled lane (K, 2 points x, y) at row y, and whether it had to be extrapolated."""
    order = np.argsort(lane[:, 1])
    pts = lane[order]
    ys, xs = pts[:, 1], pts[:, 0]
    if ys[0] <= y <= ys[-1]:
        return float(np.interp(y, ys, xs)), False
    if len(pts) < 2:
        return None
    near = pts[:_EXTRAPOLATION_POINTS] if y < ys[0] else pts[-_EXTRAPOLATION_POINTS:]
    if np.ptp(near[:, 1]) == 0:
        return None
    slope, intercept = np.polyfit(near[:, 1], near[:, 0], 1)
    return float(slope * y + intercept), True


def ego_rows(lanes: Sequence[np.ndarray], width: int, height: int) -> tuple[RowLabel, ...]:
    """The ego lanes at the two scoring rows, from whole labelled lanes (each (K, 2) points x, y).

    The ego lanes are the lanes nearest the image centre on each side, judged where they meet the
    image's bottom edge (the car's own position), as ``ego_lanes.jsonl`` was derived.
    """
    rows = scoring_rows(height)
    usable = [lane for lane in lanes if len(lane) >= 2]
    at_lower = [_x_at(lane, float(height)) for lane in usable]
    centre = width / 2.0
    left = right = None
    for lane, hit in zip(usable, at_lower, strict=True):
        if hit is None:
            continue
        x = hit[0]
        if x < centre and (left is None or x > left[0]):
            left = (x, lane)
        elif x >= centre and (right is None or x < right[0]):
            right = (x, lane)
    out = []
    for y in rows:
        xl = _x_at(left[1], y) if left is not None else None
        xr = _x_at(right[1], y) if right is not None else None
        centre_x = 0.5 * (xl[0] + xr[0]) if xl is not None and xr is not None else None
        out.append(
            RowLabel(
                y=y,
                x_left=None if xl is None else round(xl[0], 1),
                x_right=None if xr is None else round(xr[0], 1),
                left_extrapolated=bool(xl and xl[1]),
                right_extrapolated=bool(xr and xr[1]),
                lane_center_x=None if centre_x is None else round(centre_x, 1),
            )
        )
    return tuple(out)


def load_ego_lanes(path: Path, root: Path | None = None) -> list[FrameLabel]:
    """Every frame an ego_lanes file lists; image paths are relative to ``root`` (the file's folder)."""
    root = path.parent if root is None else root
    frames = []
    with path.open(encoding="utf-8") as f:
        for number, line in enumerate(f, 1):
            if not line.strip():
                continue
            try:
                record = json.loads(line)
                rows = tuple(
                    RowLabel(
                        y=int(y),
                        x_left=row.get("x_left"),
                        x_right=row.get("x_right"),
                        left_extrapolated=bool(row.get("left_extrapolated")),
                        right_extrapolated=bool(row.get("right_extrapolated")),
                        lane_center_x=row.get("lane_center_x"),
                    )
                    for y, row in sorted(record["rows"].items(), key=lambda item: -int(item[0]))
                )
                relative = record["image"]
                frames.append(
                    FrameLabel(
                        image=root / relative,
                        source=source_of(relative),
                        label_format="ego_lanes",
                        width=int(record["width"]),
                        height=int(record["height"]),
                        rows=rows,
                        sequence=_sequence_of(relative),
                    )
                )
            except (KeyError, TypeError, ValueError) as error:
                raise ValueError(f"{path}:{number}: not an ego_lanes record: {error}") from None
    return frames


def load_source_folder(folder: Path) -> list[FrameLabel]:
    """The frames of a folder that is a source of its own: ``source.toml`` (``name``, ``camera``) and
    ``ego_lanes.jsonl`` beside it, image paths relative to the folder."""
    meta_path = folder / SOURCE_FILE
    try:
        meta = tomllib.loads(meta_path.read_text(encoding="utf-8"))
        name, camera = str(meta["name"]), str(meta.get("camera", ""))
    except (OSError, KeyError, tomllib.TOMLDecodeError) as error:
        raise ValueError(f"{meta_path}: not a source description: {error}") from None
    ego = folder / EGO_FILE
    if not ego.is_file():
        raise ValueError(f"{meta_path}: no {EGO_FILE} beside it")
    return [dataclasses.replace(f, source=name, camera=camera) for f in load_ego_lanes(ego)]


def _sequence_of(relative: str) -> str:
    """Frames named ``<video>_<index>_...`` in one folder form a sequence (the DeepPiCar frames do)."""
    p = Path(relative)
    stem = p.stem.split("_")
    if len(stem) >= 2 and stem[1].isdigit() and stem[0].startswith("video"):
        return str(p.parent / stem[0])
    return ""


def load_tusimple(path: Path, root: Path, size_of: Callable[[Path], tuple[int, int] | None]) -> list[FrameLabel]:
    """TuSimple JSON lines; ``raw_file`` is relative to the file's folder. ``size_of`` reads an image's size.

    Labels whose rows reach past the image are taken to be in TuSimple's native 1280x720 and scaled.
    """
    frames = []
    with path.open(encoding="utf-8") as f:
        for number, line in enumerate(f, 1):
            if not line.strip():
                continue
            try:
                record = json.loads(line)
                image = path.parent / record["raw_file"]
                ys = np.asarray(record["h_samples"], dtype=np.float64)
                lanes_x = [np.asarray(xs, dtype=np.float64) for xs in record["lanes"]]
            except (KeyError, TypeError, ValueError) as error:
                raise ValueError(f"{path}:{number}: not a TuSimple record: {error}") from None
            size = size_of(image)
            if size is None:
                log.warning("%s:%d: image %s is missing; skipped", path, number, image)
                continue
            width, height = size
            sx = sy = 1.0
            if ys.size and ys.max() >= height:
                sx, sy = width / TUSIMPLE_NATIVE_SIZE[0], height / TUSIMPLE_NATIVE_SIZE[1]
            lanes = []
            for xs in lanes_x:
                keep = xs >= 0
                lanes.append(np.column_stack([xs[keep] * sx, ys[: len(xs)][keep[: len(ys)]] * sy]))
            frames.append(_raw_frame(image, root, "tusimple", width, height, lanes, scaled=sx != 1.0))
    return frames


def load_culane(path: Path, root: Path, size_of: Callable[[Path], tuple[int, int] | None]) -> FrameLabel | None:
    """One CULane ``.lines.txt`` (lanes of ``x y`` pairs, left to right) for the ``.jpg`` beside it."""
    image = path.with_name(path.name.removesuffix(".lines.txt") + ".jpg")
    size = size_of(image)
    if size is None:
        log.warning("%s: image %s is missing; skipped", path, image)
        return None
    lanes = []
    for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        values = line.split()
        if not values:
            continue
        if len(values) % 2:
            raise ValueError(f"{path}:{number}: expected x y pairs, got {len(values)} numbers")
        lanes.append(np.asarray(values, dtype=np.float64).reshape(-1, 2))
    return _raw_frame(image, root, "culane", size[0], size[1], lanes, scaled=False)


def _raw_frame(
    image: Path, root: Path, fmt: str, width: int, height: int, lanes: list[np.ndarray], scaled: bool
) -> FrameLabel:
    try:
        relative = image.relative_to(root)
    except ValueError:
        relative = Path(image.name)
    known = {name for _, name in SOURCE_NAMES}
    return FrameLabel(
        image=image,
        source=source_of(relative) if source_of(relative) in known else fmt,
        label_format=fmt + ("-scaled" if scaled else ""),
        width=width,
        height=height,
        rows=ego_rows(lanes, width, height),
        sequence=_sequence_of(str(relative)),
    )


def _looks_like_tusimple(path: Path) -> bool:
    try:
        with path.open(encoding="utf-8") as f:
            first = f.readline()
        record = json.loads(first)
    except (OSError, ValueError, UnicodeDecodeError):
        return False
    return isinstance(record, dict) and {"lanes", "h_samples", "raw_file"} <= record.keys()


def _files(root: Path, suffix: str) -> list[Path]:
    """Files below ``root`` ending in ``suffix``, sorted, following symlinked folders (unlike rglob)."""
    found = [
        Path(folder) / name
        for folder, _, names in os.walk(root, followlinks=True)
        for name in names
        if name.endswith(suffix)
    ]
    return sorted(found)


def source_folders(root: Path) -> list[Path]:
    """Folders below ``root`` (itself included) that are sources of their own (hold ``source.toml``)."""
    return [p.parent for p in _files(root, SOURCE_FILE) if p.name == SOURCE_FILE]


def own_cameras(root: Path) -> tuple[dict[str, str], bool]:
    """The camera profile each source folder below ``root`` names, and whether ``root`` also holds
    labels of no such folder (an ``ego_lanes.jsonl`` elsewhere, CULane or TuSimple files)."""
    folders = source_folders(root)
    cameras: dict[str, str] = {}
    for folder in folders:
        meta = tomllib.loads((folder / SOURCE_FILE).read_text(encoding="utf-8"))
        if meta.get("camera"):
            cameras[str(meta["name"])] = str(meta["camera"])
    inside = {str(f.resolve()) for f in folders}
    plain = any(str(p.parent.resolve()) not in inside for p in _files(root, EGO_FILE) if p.name == EGO_FILE)
    plain = plain or bool(_files(root, ".lines.txt")) or any(_looks_like_tusimple(p) for p in _files(root, ".json"))
    return cameras, plain


def discover(root: Path, size_of: Callable[[Path], tuple[int, int] | None]) -> list[FrameLabel]:
    """Every labelled frame below ``root``, one label each: ``ego_lanes.jsonl`` first, else the raw format.

    Among raw labels of one image, one in the image's own coordinates beats one that had to be scaled.
    """
    chosen: dict[str, FrameLabel] = {}
    for folder in source_folders(root):
        if not (folder / EGO_FILE).is_file() and any((folder / name).is_file() for name in LINE_LABEL_FILES):
            continue  # a source of single-line labels only: ``linelabels`` reads it
        for frame in load_source_folder(folder):
            chosen.setdefault(frame.key, frame)
    ego = root / EGO_FILE
    if ego.is_file():
        for frame in load_ego_lanes(ego):
            chosen.setdefault(frame.key, frame)
    for frame in load_ego_lanes(HELD_OUT_FILE, root):
        if frame.image.is_file():
            chosen.setdefault(frame.key, frame)
    raw: list[FrameLabel] = []
    for path in _files(root, ".json"):
        if _looks_like_tusimple(path):
            raw.extend(load_tusimple(path, root, size_of))
    for path in _files(root, ".lines.txt"):
        frame = load_culane(path, root, size_of)
        if frame is not None:
            raw.append(frame)
    raw.sort(key=lambda f: f.label_format.endswith("-scaled"))
    for frame in raw:
        chosen.setdefault(frame.key, frame)
    frames = sorted(chosen.values(), key=lambda f: (f.source, str(f.image)))
    log.info("%d labelled frames below %s", len(frames), root)
    return frames


def group_by_source(frames: Iterable[FrameLabel]) -> dict[str, list[FrameLabel]]:
    """Frames per source, in a stable order."""
    out: dict[str, list[FrameLabel]] = {}
    for frame in frames:
        out.setdefault(frame.source, []).append(frame)
    return out


def finite(value: float | None) -> bool:
    """True for a real number (not None, inf or NaN)."""
    return value is not None and math.isfinite(value)
