"""The simulator's worlds as the closed-loop benches see them: names, the run's params, the hardest track.

Worlds are the simulator's (``sim.worldfile``); before it had any, there was one, its own floor,
called ``default`` here. A run is put in a world through ``WorldParams.world``, with the track's own
``world`` key overruled (``world_from_track``), so every track is driven in every world.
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


def world_names(chosen: Sequence[str] = ()) -> list[str]:
    """The worlds to run: ``chosen`` (checked), else every world the simulator has (``default`` before
    it had world files)."""
    module = _worldfile()
    names = list(module.names()) if module is not None else []
    available = names or [DEFAULT_WORLD]
    unknown = [w for w in chosen if w not in available and not w.endswith(".toml")]
    if unknown:
        raise ConfigError(f"unknown world {', '.join(unknown)}; have {', '.join(available)}")
    return list(chosen) or available


def world_params(world: str) -> Any:
    """``WorldParams`` for a run in ``world`` (the simulator's defaults otherwise)."""
    from lanepilot.sim.world import WorldParams

    params = WorldParams()
    if world == DEFAULT_WORLD:
        return params
    names = {f.name for f in dataclasses.fields(params)}
    if "world" not in names:
        raise ConfigError(f"this simulator has no WorldParams.world: cannot drive in world {world!r}")
    changes: dict[str, Any] = {"world": world}
    if "world_from_track" in names:
        changes["world_from_track"] = False
    return dataclasses.replace(params, **changes)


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
