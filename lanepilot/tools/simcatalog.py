"""What the simulator can render for labelled frames: its worlds, its camera models, their profiles.

The worlds (``sim.worldfile``) and camera models (``sim.camerafile``) are data the simulator lists;
before a simulator has them, the one built-in look and the Pi Camera 1.3 stand as ``default``, which
leave ``WorldParams`` as it is. Also the data set's fixed split rule and its source names, so the
generator (``simlabels``) and the closed loop's exporter (``labelwriter``) name frames alike.
"""

from __future__ import annotations

import dataclasses
import logging
from typing import Any

from lanepilot.base.config import ConfigError

log = logging.getLogger("simlabels")

DEFAULT_WORLD = "default"
DEFAULT_CAMERA = "default"
DEFAULT_PROFILE = "smallcar"
"""The camera profile of the simulator's Pi Camera 1.3 mount, and of a camera model naming none."""



def _params_have(name: str) -> bool:
    """Whether ``WorldParams`` can choose this (a catalogue is only used once the world renders it)."""
    from lanepilot.sim.world import WorldParams

    return name in {f.name for f in dataclasses.fields(WorldParams)}


def world_names() -> list[str]:
    """The simulator's worlds (``sim.worldfile``), or the one built-in look before there were files."""
    if not _params_have("world"):
        return [DEFAULT_WORLD]
    try:
        from lanepilot.sim import worldfile  # type: ignore[attr-defined]
    except ImportError:
        return [DEFAULT_WORLD]
    return list(worldfile.names()) or [DEFAULT_WORLD]


def camera_names() -> list[str]:
    """The simulator's camera models (``sim.camerafile``), or the Pi Camera 1.3 before there were files."""
    if not _params_have("camera"):
        return [DEFAULT_CAMERA]
    try:
        from lanepilot.sim import camerafile  # type: ignore[attr-defined]
    except ImportError:
        return [DEFAULT_CAMERA]
    return list(camerafile.names()) or [DEFAULT_CAMERA]


def named_profile(camera: str) -> str:
    """The camera profile the camera model's file names ("" when it names none yet)."""
    if camera == DEFAULT_CAMERA:
        return DEFAULT_PROFILE
    try:
        from lanepilot.sim import camerafile  # type: ignore[attr-defined]
    except ImportError:
        return DEFAULT_PROFILE
    return str(getattr(camerafile.load(camera), "profile", "") or "")


def camera_profile(camera: str) -> str:
    """The camera profile frames of this camera model are read with: the model's own, else smallcar."""
    profile = named_profile(camera)
    if not profile:
        log.warning("camera model %s names no camera profile; its frames are read with %s", camera, DEFAULT_PROFILE)
    return profile or DEFAULT_PROFILE


def world_params(world: str, camera: str, seed: int, base: Any = None) -> Any:
    """``WorldParams`` for one world, camera model and seed (the fields the simulator has so far; the
    fallback names ``default`` leave the simulator's own default).

    The seed is the sensor noise's and the world's variations' (floor, lights, room), and the world
    is this one on every track (not a track's own), so a set is one world and seed throughout.
    """
    from lanepilot.sim.world import WorldParams

    params = base if base is not None else WorldParams()
    names = {f.name for f in dataclasses.fields(params)}
    changes: dict[str, Any] = {"seed": seed}
    for key, value in (("world_seed", seed), ("world_from_track", False)):
        if key in names:
            changes[key] = value
    for key, value, default in (("world", world, DEFAULT_WORLD), ("camera", camera, DEFAULT_CAMERA)):
        if value == default:
            continue
        if key in names:
            changes[key] = value
        else:
            raise ConfigError(f"this simulator has no WorldParams.{key}: cannot render {key} {value!r}")
    return dataclasses.replace(params, **changes)


def split_of(seed: int) -> str:
    """The documented rule: even seeds tune, odd seeds report."""
    return "tune" if seed % 2 == 0 else "report"


def source_name(world: str, camera: str) -> str:
    return f"sim-{world}-{camera}"


def world_of(world: Any) -> tuple[str, str]:
    """(world, camera model) names of a running ``World``, as its params give them."""
    params = world.params
    scenery = getattr(world, "scenery", None)
    name = getattr(scenery, "name", "") or getattr(params, "world", "") or DEFAULT_WORLD
    return str(name), str(getattr(params, "camera", "") or DEFAULT_CAMERA)
