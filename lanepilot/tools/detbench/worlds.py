"""The simulator's worlds as the closed-loop benches see them: names, the run's params, the hardest track.

Worlds are the simulator's (``sim.worldfile``); before it had any, there is one, its own floor,
called ``default`` here. A world is handed to a run the way ``lanepilot simlabels`` does it, through
``WorldParams.world`` when the simulator has that field.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

from lanepilot.base.config import ConfigError

__all__ = ["DEFAULT_WORLD", "HARDEST_TRACK", "hardest_track", "world_names", "world_params"]

DEFAULT_WORLD = "default"
HARDEST_TRACK = "grand-tour"
"""Every world's hardest track unless the world names another (``hardest_track`` in its file)."""


def _worldfile() -> Any:
    try:
        from lanepilot.sim import worldfile  # type: ignore[attr-defined]
    except ImportError:
        return None
    return worldfile


def world_names() -> list[str]:
    """Every world the simulator has, or ``default`` before it had world files."""
    module = _worldfile()
    names = list(module.names()) if module is not None else []
    return names or [DEFAULT_WORLD]


def world_params(world: str) -> Any:
    """``WorldParams`` for a run in ``world`` (the simulator's defaults otherwise)."""
    from lanepilot.sim.world import WorldParams

    params = WorldParams()
    if world == DEFAULT_WORLD:
        return params
    if "world" not in {f.name for f in dataclasses.fields(params)}:
        raise ConfigError(f"this simulator has no WorldParams.world: cannot drive in world {world!r}")
    return dataclasses.replace(params, world=world)


def hardest_track(world: str, tracks: Sequence[str]) -> str:
    """The world's own hardest track if it names one and it is run, else grand-tour, else the last track."""
    module = _worldfile()
    named = None
    if module is not None and world != DEFAULT_WORLD:
        named = getattr(module.load(world), "hardest_track", None)
    for choice in (named, HARDEST_TRACK):
        if choice and (choice in tracks or not tracks):
            return str(choice)
    return tracks[-1]
