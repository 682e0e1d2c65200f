"""``lanepilot eval``: score the detector on labelled frames, or measure it on unlabelled video.

Kept free of OpenCV and matplotlib at import time, since ``lanepilot`` builds every subcommand's
parser on each start; the work is imported when the command runs.
"""

from __future__ import annotations

import argparse
import logging
import os
from pathlib import Path
from typing import Any

from lanepilot.base.config import DEFAULT_PRESET, AppConfig, available, load_config, parse_override

__all__ = ["DEFAULT_PRESET", "cmd_eval", "default_data_dir", "register"]

log = logging.getLogger("lanepilot.eval")

DEFAULT_VIDEO_CAMERA = "dashcam"


def default_data_dir() -> Path:
    """``$LANEPILOT_DATA``, else ``../shared/data/lanes`` from the current folder (the repo root)."""
    env = os.environ.get("LANEPILOT_DATA")
    return Path(env) if env else Path("..") / "shared" / "data" / "lanes"


def register(subparsers: Any) -> None:
    """Add ``eval`` to the ``lanepilot`` command's subparsers."""
    parser = subparsers.add_parser(
        "eval",
        help="score lane detection on labelled frames, or measure it on a video",
        description="Score lane detection per source on labelled frames (TuSimple JSON, CULane .lines.txt, "
        "ego_lanes.jsonl), or measure it on unlabelled video with --video.",
    )
    parser.add_argument("path", nargs="?", type=Path, help="labelled data folder (default: $LANEPILOT_DATA or "
                        "../shared/data/lanes)")
    parser.add_argument("--video", action="append", default=[], metavar="FILE",
                        help="an unlabelled video (parts comma-separated, read in order); repeatable")
    parser.add_argument("--preset", default=DEFAULT_PRESET, help=f"algorithm values: {', '.join(available('preset'))}")
    parser.add_argument("--camera", default="auto", help="camera profile for every source; auto picks each "
                        f"source's own ({', '.join(available('camera'))}); videos default to {DEFAULT_VIDEO_CAMERA}")
    parser.add_argument("--config", type=Path, help="TOML config file laid over preset and camera profile")
    parser.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE", help="override a key")
    parser.add_argument("--source", action="append", default=[], help="only this source (repeatable)")
    parser.add_argument("--split", choices=("all", "tune", "report"), default="all",
                        help="every frame, or one half of each source's frames in path order: the first "
                        "(tune) or the second (report)")
    parser.add_argument("--out", type=Path, default=Path("lanepilot-eval"), help="output folder")
    parser.add_argument("--no-track", dest="track", action="store_false",
                        help="do not also score the tracking stage on frame sequences")
    parser.add_argument("--tolerance", type=float, default=0.03, help="found within this fraction of the width")
    parser.set_defaults(func=cmd_eval)


def _flags(args: argparse.Namespace) -> dict[str, Any]:
    flags: dict[str, Any] = {}
    for text in args.set:
        section, key, value = parse_override(text)
        flags.setdefault(section, {})[key] = value
    return flags


def config_for(args: argparse.Namespace, camera: str) -> AppConfig:
    """The config one source or video runs with."""
    return load_config(args.config, preset=args.preset, camera=camera, overrides=_flags(args))


def cmd_eval(args: argparse.Namespace) -> int:
    """Run eval; returns the process exit code."""
    if args.video:
        from .video import run_videos

        return run_videos(args, config_for)
    from .labelled import run_labelled

    root = args.path or default_data_dir()
    args.camera = own_camera(args.camera, root)
    return run_labelled(args, config_for, root)


def own_camera(camera: str, root: Path) -> str:
    """The camera profile to read ``root`` with: the user's, else the one its source folders name
    (``source.toml``, as ``lanepilot simlabels`` writes) when they all name one, else ``auto``: each source
    its own (the folder's, or the known source's default)."""
    from .labels import own_cameras

    if camera != "auto" or not root.is_dir():
        return camera
    cameras, plain = own_cameras(root)
    if not cameras:
        return camera
    named = sorted(set(cameras.values()))
    if len(named) > 1 or plain:
        log.info("%s: each source read with its own camera profile (%s%s)", root, ", ".join(named),
                 ", or its default" if plain else "")
        return "auto"
    log.info("%s: camera profile %s, as its source.toml names", root, named[0])
    return named[0]
