"""``lanepilot bench-detector``: argument parsing only; the benches are imported when the command runs,
so the CLI stays quick to start (``lanepilot`` builds every subcommand's parser on each start)."""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

from lanepilot.base.config import ConfigError, available, parse_override

from .settings import BENCHES, Settings, default_data_dir

__all__ = ["cmd_bench", "register", "settings_from_args"]


def register(subparsers: Any) -> None:
    """Add ``bench-detector`` to the ``lanepilot`` command's subparsers."""
    p = subparsers.add_parser(
        "bench-detector",
        help="every detector benchmark of issue 14 in one run: tables with targets, results.json",
        description="Run the detector's benches (real dev frames, sim-labelled frames, the closed-loop grid, the "
        "real-time cases, the real tape sequence, cost) and write tables.md (markdown, a target and a pass mark "
        "on each row) and results.json. The full run takes about an hour (the 30 fps lockstep runs go at about "
        "real time); --quick runs a small version in a few minutes. Exit code: 0 every target met, 3 a target "
        "missed (listed), 1 a bench failed, 2 bad arguments.")
    p.add_argument("--preset", help=f"algorithm values (default: the config's; {', '.join(available('preset'))})")
    p.add_argument("--camera", help="camera profile of the car for the simulator and cost benches (default: the "
                   "preset's, else the config's); real frames are read at each source's own profile")
    p.add_argument("--quick", action="store_true", help="a small version of each bench (CI, tests)")
    p.add_argument("--only", metavar="BENCH,...", help=f"only these benches: {','.join(BENCHES)}")
    p.add_argument("--out", type=Path, help="output folder (default runs/bench-detector/<time>)")
    p.add_argument("--data", type=Path, help="shared lane data (default $LANEPILOT_DATA or ../shared/data/lanes)")
    p.add_argument("--labels", type=Path, metavar="DIR",
                   help="score this sim-labelled data set (lanepilot simlabels) instead of writing one")
    p.add_argument("--tracks", metavar="NAME|FILE,...", help="closed loop: these tracks instead of the ten built in")
    p.add_argument("--worlds", metavar="NAME,...", help="closed loop: these worlds instead of every world")
    p.add_argument("--jobs", type=int, default=1, help="closed-loop runs at once (default 1: one sim at a time)")
    p.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help="override a config key for the chosen detector (repeatable)")
    p.set_defaults(func=cmd_bench)


def _only(text: str | None) -> tuple[str, ...]:
    if not text:
        return BENCHES
    chosen = [name.strip() for name in text.split(",") if name.strip()]
    unknown = [name for name in chosen if name not in BENCHES]
    if unknown or not chosen:
        raise ConfigError(f"--only: unknown bench {', '.join(unknown) or '(none given)'}; have {','.join(BENCHES)}")
    return tuple(name for name in BENCHES if name in chosen)


def settings_from_args(args: argparse.Namespace) -> Settings:
    overrides: dict[str, dict[str, Any]] = {}
    for text in args.set:
        section, key, value = parse_override(text)
        overrides.setdefault(section, {})[key] = value
    if args.jobs < 1:
        raise ConfigError("--jobs must be >= 1")
    out = args.out or Path("runs") / "bench-detector" / time.strftime("%Y%m%d-%H%M%S")
    tracks = tuple(t.strip() for t in (args.tracks or "").split(",") if t.strip())
    worlds = tuple(w.strip() for w in (args.worlds or "").split(",") if w.strip())
    settings = Settings(out=out, preset=args.preset, camera=args.camera, quick=args.quick, only=_only(args.only),
                        data=args.data or default_data_dir(), labels=args.labels, tracks=tracks, worlds=worlds,
                        jobs=args.jobs,
                        overrides=overrides)
    settings.config()  # a bad preset, camera or --set fails here, before any bench starts
    from .worlds import world_names

    world_names(worlds)  # and so does an unknown world
    return settings


def cmd_bench(args: argparse.Namespace) -> int:
    """Run the benches; returns the exit code."""
    from .bench import run_benches

    return run_benches(settings_from_args(args))
