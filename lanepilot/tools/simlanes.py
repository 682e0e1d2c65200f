"""The lane model a simulator run's track needs, handed to the pipeline as a ``--set`` override.

A track file says which lane model it is painted for (``lane_model``: a pair of side lines, one centre
line, or a Duckietown centre and edge line), so ``lanepilot sim --track centre-yellow`` must run the
pipeline with ``lanes.model = "centre"`` without the user having to know. The track's choice goes in
as one more ``--set lanes.model=...`` (the config's own override path, checked like any flag: a
config without that key is refused with the loader's error rather than ignored), and only when the
user has not chosen a model, with ``--set`` or in their ``--config`` file: a user's choice wins.
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

from lanepilot.base.config import parse_override, read_toml

log = logging.getLogger("sim")

KEY = ("lanes", "model")


def user_lane_model(sets: list[str], config: Path | None) -> str | None:
    """The lane model the user chose (the last ``--set lanes.model``, else their config file's), or None."""
    chosen = None
    for text in sets:
        section, key, value = parse_override(text)
        if (section, key) == KEY:
            chosen = str(value)
    if chosen is None and config is not None:
        lanes = read_toml(config).get(KEY[0])
        if isinstance(lanes, dict) and KEY[1] in lanes:
            chosen = str(lanes[KEY[1]])
    return chosen


def with_track_lane_model(args: argparse.Namespace, lane_model: str, track_name: str) -> list[str]:
    """``args.set`` plus the track's lane model unless the user chose one (then a warning if they differ)."""
    chosen = user_lane_model(args.set, args.config)
    if chosen is None:
        return [*args.set, f"{KEY[0]}.{KEY[1]}={lane_model}"]
    if chosen != lane_model:
        log.warning("track %s is painted for lane model %r; running with %r as you set it", track_name, lane_model,
                    chosen)
    return list(args.set)


def all_lane_model(args: argparse.Namespace) -> str:
    """The lane model whose built-in tracks ``--all`` drives: the user's choice, else pair (the ten)."""
    return user_lane_model(args.set, args.config) or "pair"
