"""The labelled mode of ``lanepilot eval``: discover, run per source, report, write the folder."""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Callable
from pathlib import Path

import cv2

from lanepilot.base.config import AppConfig, ConfigError

from .labels import discover
from .linelabels import discover_lines, split_lines
from .linerunner import run_line_sources, write_line_overlays
from .plots import error_histogram
from .report import format_table, write_overlays, write_results
from .runner import camera_for, run_sources, split_frames

__all__ = ["image_size", "run_labelled"]

log = logging.getLogger(__name__)


def image_size(path: Path) -> tuple[int, int] | None:
    """(width, height) of an image file, or None when it is missing or unreadable."""
    image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    return None if image is None else (image.shape[1], image.shape[0])


def run_labelled(
    args: argparse.Namespace, config_for: Callable[[argparse.Namespace, str], AppConfig], root: Path
) -> int:
    if not root.is_dir():
        raise ConfigError(f"{root}: no such data folder (give PATH or set LANEPILOT_DATA)")
    frames = discover(root, image_size)
    lines = discover_lines(root, image_size)
    if args.source:
        frames = [f for f in frames if f.source in set(args.source)]
        lines = [f for f in lines if f.source in set(args.source)]
    frames = split_frames(frames, getattr(args, "split", "all"))
    lines = split_lines(lines, getattr(args, "split", "all"))
    if not frames and not lines:
        raise ConfigError(f"{root}: no labelled frames found")

    named = {f.source: f.camera for f in [*frames, *lines] if f.camera}

    def configure(source: str) -> tuple[str, AppConfig]:
        """The user's --camera; with auto, the profile the source's own folder names, else its default."""
        camera = named[source] if args.camera == "auto" and source in named else camera_for(source, args.camera)
        return camera, config_for(args, camera)

    runs = run_sources(frames, configure, track=args.track, tolerance=args.tolerance) if frames else []
    pair_runs = [r for r in runs if "+" not in r.source]
    line_runs, models = run_line_sources(lines, configure, tolerance=args.tolerance) if lines else ([], {})
    # A centre-line track's frames have pair labels with no lane in them: only their lines are scored.
    lined = {label.source for label in lines}
    runs = [r for r in runs if r.summary.all_found.n or r.source.split("+")[0] not in lined] + line_runs
    pair_runs = [r for r in pair_runs if r in runs]
    summaries = [run.summary for run in runs]
    table = format_table(summaries)
    split = getattr(args, "split", "all")
    sys.stdout.write(f"preset {args.preset}, split {split}, tolerance {100 * args.tolerance:g}% of width\n{table}\n")
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    meta = {
        "preset": args.preset,
        "camera": {run.source: run.camera for run in runs},
        "tolerance": args.tolerance,
        "split": split,
        "data": str(root),
        "lane_model": {run.source: models.get(run.source, "pair") for run in runs},
    }
    write_results(out / "results.json", runs, root, meta)
    write_overlays(out / "failures", pair_runs, root)
    if line_runs:
        log.info("%d line failure overlays in %s", write_line_overlays(out / "failures", line_runs), out / "failures")
    error_histogram(out / "errors.png", summaries, f"lateral error, preset {args.preset}")
    (out / "table.txt").write_text(table + "\n", encoding="utf-8")
    log.info("wrote %s (results.json, table.txt, errors.png, failures/)", out)
    return 0
