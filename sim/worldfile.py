"""World files: the TOML format, its checks, and the built-in worlds (``sim/worlds``).

A world is chosen per track (``world = "wood"`` in the track file) or by ``lanepilot sim --world
NAME|FILE``; its ``seed`` varies the floor, the lights and the room (``--world-seed`` overrides it).
Every key is checked and errors name the file and the key, as the track loader's do. Colours are
[B, G, R] (0..255); ranges are [low, high] or one number.

::

    name = "wood"                      # what --world takes; defaults to the file name
    title = "Glossy wood floor, blue painter's tape"
    reference = ["deeppicar/frames"]   # real footage it imitates, below the shared lane data
    seed = 0

    [floor]                            # kind: plain | wood | carpet | tiles | concrete (FLOOR_KEYS)
    kind = "wood"
    colour = [20, 120, 200]
    [tape]                             # colour, left_colour, right_colour, wear, grain
    colour = [75, 85, 70]
    [gloss]                            # reflect, blur_m, spread_deg, streak, halo
    reflect = 0.5
    [[lights]]                         # kind: lamp | strip (LightSpec)
    kind = "lamp"
    height_m = 2.4
    [backdrop]                         # kind: flat | room; wall, ceiling, baseboard, items
    kind = "room"
    [[backdrop.items]]                 # kind: box | window | curtain | door (ItemSpec)
    kind = "window"
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from pathlib import Path
from typing import Any

from .worldspec import (
    FLOOR_KINDS,
    ITEM_KINDS,
    LIGHT_KINDS,
    BackdropSpec,
    FloorSpec,
    GlossSpec,
    ItemSpec,
    LightSpec,
    TapeSpec,
    WorldSpec,
)

WORLDS_DIR = Path(__file__).resolve().parent / "worlds"
DEFAULT_WORLD = "studio"

_COMMON_FLOOR = ("kind", "colour", "grain", "blotch", "tone", "hue")
FLOOR_KEYS: dict[str, tuple[str, ...]] = {
    "plain": _COMMON_FLOOR,
    "wood": (*_COMMON_FLOOR, "angle_deg", "plank_width_m", "plank_length_m", "seam", "seam_width_m", "rings",
             "ring_period_m", "figure"),
    "carpet": (*_COMMON_FLOOR, "pile", "fleck", "tile_m"),
    "tiles": (*_COMMON_FLOOR, "angle_deg", "tile_m", "offset_m", "seam", "seam_width_m", "seam_colour"),
    "concrete": (*_COMMON_FLOOR, "angle_deg", "tile_m", "offset_m", "seam", "seam_width_m", "stains",
                 "stain_size_m"),
}
_TOP_KEYS = ("name", "title", "description", "reference", "seed", "floor", "tape", "gloss", "lights", "backdrop")
_UNIT = {"tone", "hue", "seam", "rings", "wear", "fill", "stains", "reflect", "halo"}
"""Keys that are a fraction: 0..1 (wear below 1)."""
_SIGNED = ("angle_deg", "offset_m")
"""Keys that may be negative; every other number is >= 0, and a length (``*_m``) > 0 (but a jitter)."""


class WorldError(ValueError):
    """A world file problem, phrased for the user: file, key, what was expected."""


def _number(where: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise WorldError(f"{where} = {value!r}: expected a number")
    return float(value)


def _colour(where: str, value: Any) -> tuple[float, float, float]:
    if not isinstance(value, list) or len(value) != 3:
        raise WorldError(f"{where} = {value!r}: expected a colour [B, G, R] of three numbers 0..255")
    out = tuple(_number(where, v) for v in value)
    if not all(0 <= v <= 255 for v in out):
        raise WorldError(f"{where} = {value!r}: expected a colour [B, G, R] of three numbers 0..255")
    return out  # type: ignore[return-value]


def _range(where: str, value: Any) -> tuple[float, float]:
    if isinstance(value, list):
        if len(value) != 2:
            raise WorldError(f"{where} = {value!r}: expected [low, high] or one number")
        low, high = _number(where, value[0]), _number(where, value[1])
    else:
        low = high = _number(where, value)
    if low > high or low < 0:
        raise WorldError(f"{where} = {value!r}: expected 0 <= low <= high")
    return low, high


def _value(where: str, key: str, annotation: str, value: Any) -> Any:
    """One key's value, converted and checked by its field's annotation."""
    kind = annotation.replace(" | None", "")
    if kind == "str":
        if not isinstance(value, str):
            raise WorldError(f"{where} = {value!r}: expected a string")
        return value
    if kind == "int":
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise WorldError(f"{where} = {value!r}: expected an integer >= 1")
        return value
    if kind == "Colour":
        return _colour(where, value)
    if kind == "tuple[float, float]":
        return _range(where, value)
    number = _number(where, value)
    if key in _UNIT and not 0 <= number <= 1:
        raise WorldError(f"{where} = {value!r}: expected a number in 0..1")
    if key == "wear" and number >= 1:
        raise WorldError(f"{where} = {value!r}: expected a number below 1 (1 would remove the tape)")
    if key.endswith("_m") and key not in _SIGNED and key != "jitter_m" and number <= 0:
        raise WorldError(f"{where} = {value!r}: expected a length > 0")
    if key not in _SIGNED and number < 0:
        raise WorldError(f"{where} = {value!r}: expected a number >= 0")
    return number


def _build(cls: type, where: str, data: Any, allowed: tuple[str, ...] | None = None, **extra: Any) -> Any:
    """A dataclass from a TOML table: every key must be one of its fields (or of ``allowed``)."""
    if not isinstance(data, dict):
        raise WorldError(f"{where}: expected a table, got {data!r}")
    fields = {f.name: str(f.type) for f in dataclasses.fields(cls)}
    valid = allowed if allowed is not None else tuple(k for k in fields if k not in extra)
    kwargs = dict(extra)
    for key, value in data.items():
        if key not in valid:
            raise WorldError(f"{where}: unknown key {key!r}; valid keys: {', '.join(valid)}")
        kwargs[key] = _value(f"{where} {key}", key, fields[key], value)
    return cls(**kwargs)


def _kind(where: str, data: Any, kinds: tuple[str, ...], default: str) -> str:
    if not isinstance(data, dict):
        raise WorldError(f"{where}: expected a table, got {data!r}")
    kind = data.get("kind", default)
    if kind not in kinds:
        raise WorldError(f"{where} kind = {kind!r}: expected one of {', '.join(kinds)}")
    return kind


def _array(where: str, value: Any) -> list[Any]:
    if not isinstance(value, list):
        raise WorldError(f"{where}: expected an array of tables ([[...]])")
    return value


def parse_world(data: dict[str, Any], origin: str, default_name: str = "world") -> WorldSpec:
    """Validate a world's data into a ``WorldSpec``; errors name ``origin`` and the key."""
    for key in data:
        if key not in _TOP_KEYS:
            raise WorldError(f"{origin}: unknown key {key!r}; valid keys: {', '.join(_TOP_KEYS)}")
    raw_floor = data.get("floor", {})
    floor_kind = _kind(f"{origin}: [floor]", raw_floor, FLOOR_KINDS, "plain")
    floor = _build(FloorSpec, f"{origin}: [floor]", raw_floor, FLOOR_KEYS[floor_kind])
    if floor.kind != "plain" and floor.colour is None:
        raise WorldError(f"{origin}: [floor] colour: a {floor.kind} floor needs a colour [B, G, R]")
    tape = _build(TapeSpec, f"{origin}: [tape]", data.get("tape", {}))
    gloss = _build(GlossSpec, f"{origin}: [gloss]", data.get("gloss", {}))
    lights = []
    for i, raw in enumerate(_array(f"{origin}: lights", data.get("lights", []))):
        where = f"{origin}: lights[{i}]"
        _kind(where, raw, LIGHT_KINDS, "lamp")
        lights.append(_build(LightSpec, where, raw))
    raw_backdrop = dict(data.get("backdrop", {})) if isinstance(data.get("backdrop", {}), dict) else None
    if raw_backdrop is None:
        raise WorldError(f"{origin}: [backdrop]: expected a table")
    _kind(f"{origin}: [backdrop]", raw_backdrop, ("flat", "room"), "flat")
    items = []
    for i, raw in enumerate(_array(f"{origin}: backdrop.items", raw_backdrop.pop("items", []))):
        where = f"{origin}: backdrop.items[{i}]"
        _kind(where, raw, ITEM_KINDS, "box")
        items.append(_build(ItemSpec, where, raw))
    backdrop = _build(BackdropSpec, f"{origin}: [backdrop]", raw_backdrop, items=tuple(items))
    for key in ("name", "title", "description"):
        if not isinstance(data.get(key, ""), str):
            raise WorldError(f"{origin}: {key}: expected a string")
    reference = data.get("reference", [])
    if not isinstance(reference, list) or not all(isinstance(r, str) for r in reference):
        raise WorldError(f"{origin}: reference: expected an array of paths (strings)")
    seed = data.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise WorldError(f"{origin}: seed = {seed!r}: expected an integer")
    name = data.get("name", default_name)
    return WorldSpec(name=name, title=data.get("title", name), description=data.get("description", ""),
                     reference=tuple(reference), seed=seed, floor=floor, tape=tape, gloss=gloss,
                     lights=tuple(lights), backdrop=backdrop, source=origin)


def read_world_file(path: Path) -> WorldSpec:
    try:
        text = path.read_bytes()
    except FileNotFoundError:
        raise WorldError(f"{path}: world file not found") from None
    try:
        data = tomllib.loads(text.decode())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as error:
        raise WorldError(f"{path}: not valid TOML: {error}") from None
    return parse_world(data, str(path), default_name=path.stem)


def _builtin_files() -> dict[str, Path]:
    return {p.stem: p for p in sorted(WORLDS_DIR.glob("*.toml"))}


def names() -> list[str]:
    """The built-in worlds' names, in alphabetical order."""
    return list(_builtin_files())


def load(name_or_path: str) -> WorldSpec:
    """A built-in world by name, or a user's world file by path (.toml)."""
    if name_or_path.endswith(".toml") or "/" in name_or_path:
        return read_world_file(Path(name_or_path))
    files = _builtin_files()
    if name_or_path not in files:
        raise WorldError(f"unknown world {name_or_path!r}; built-in worlds: {', '.join(files)} "
                         "(or give a .toml world file)")
    return read_world_file(files[name_or_path])


def with_seed(spec: WorldSpec, seed: int | None) -> WorldSpec:
    """The world with another seed for its variations (None keeps the file's)."""
    return spec if seed is None else dataclasses.replace(spec, seed=seed)
