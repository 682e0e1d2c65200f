"""Camera files: a simulated camera as data (lens, mount, sensor), and the built-in ones in ``sim/cameras``.

Every key is checked and errors name the file and the key, as the track loader's do. A user's file is
loaded by path; a built-in one by name (``names()`` lists them).

::

    name = "wide-low"                  # defaults to the file name
    title = "..."
    description = "..."
    profile = ""                       # the detector's camera profile (lanepilot/cameras/<profile>.toml)

    [lens]                             # OpenCV's radial model on normalised coordinates; k1 < 0 is barrel
    width = 640
    height = 480
    hfov_deg = 120.0                   # edge to edge across the frame, through the lens
    k1 = -0.1019
    k2 = 0.00618
    render_scale = 1.0                 # the pinhole render's focal length, as a fraction of the lens's

    [mount]                            # as ``camera.Mount``
    height_m = 0.10
    pitch_deg = 13.4
    roll_deg = 0.0
    forward_m = 0.0

    [sensor]                           # as ``sensor.SensorParams``; every key optional
    exposure_time_s = 0.0167
    jpeg_quality = 60
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from .camera import Intrinsics, Mount
from .lens import Lens
from .sensor import SensorParams

CAMERAS_DIR = Path(__file__).resolve().parent / "cameras"
DEFAULT_CAMERA = "pi-v1"


class CameraFileError(ValueError):
    """A camera file problem, phrased for the user: file, key, what was expected."""


@dataclass(frozen=True)
class CameraModel:
    """One simulated camera: what it is, its lens, where it sits, its sensor's flaws."""

    name: str
    title: str
    description: str
    profile: str
    """The detector camera profile it goes with; "" while none has been made for it."""
    intrinsics: Intrinsics
    mount: Mount
    sensor: SensorParams
    render_scale: float
    path: Path

    def lens(self) -> Lens:
        """The renderer's view of the lens (its maps are computed here: keep it)."""
        return Lens(self.intrinsics, self.render_scale)


_TOP_KEYS = {"name", "title", "description", "profile", "lens", "mount", "sensor"}
_LENS_KEYS = {"width", "height", "hfov_deg", "k1", "k2", "render_scale"}
_MOUNT_KEYS = {f.name for f in fields(Mount)}
_SENSOR_FIELDS = {f.name: f for f in fields(SensorParams)}


def names() -> list[str]:
    """The built-in cameras' names."""
    return sorted(p.stem for p in CAMERAS_DIR.glob("*.toml"))


def load(name_or_path: str | Path) -> CameraModel:
    """A built-in camera by name, or a camera file by path."""
    text = str(name_or_path)
    path = Path(name_or_path)
    if not (text.endswith(".toml") or path.is_file()):
        path = CAMERAS_DIR / f"{text}.toml"
        if not path.is_file():
            raise CameraFileError(f"no camera {text!r}: expected one of {', '.join(names())} or a .toml file")
    if not path.is_file():
        raise CameraFileError(f"{path}: no such camera file")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise CameraFileError(f"{path}: not valid TOML: {exc}") from exc
    return parse_camera(data, path)


def parse_camera(data: dict[str, Any], path: Path) -> CameraModel:
    where = str(path)
    _known(where, "", data, _TOP_KEYS)
    for key in ("lens", "mount"):
        if key not in data:
            raise CameraFileError(f"{where}: missing table [{key}]")
    name = _string(where, "name", data.get("name", path.stem))
    profile = _string(where, "profile", data.get("profile", ""))
    lens = _table(where, "lens", data["lens"])
    _known(where, "lens.", lens, _LENS_KEYS)
    for key in ("width", "height", "hfov_deg"):
        if key not in lens:
            raise CameraFileError(f"{where}: missing key 'lens.{key}'")
    width = _integer(where, "lens.width", lens["width"], minimum=16)
    height = _integer(where, "lens.height", lens["height"], minimum=16)
    hfov = _number(where, "lens.hfov_deg", lens["hfov_deg"])
    if not 1 <= hfov < 180:
        raise CameraFileError(f"{where}: key 'lens.hfov_deg' = {hfov:g}: expected 1 <= hfov_deg < 180")
    k1 = _number(where, "lens.k1", lens.get("k1", 0.0))
    k2 = _number(where, "lens.k2", lens.get("k2", 0.0))
    render_scale = _number(where, "lens.render_scale", lens.get("render_scale", 1.0), positive=True)
    try:
        intrinsics = Intrinsics.from_hfov(hfov, width, height, k1, k2)
        Lens(intrinsics, render_scale)
    except ValueError as exc:
        raise CameraFileError(f"{where}: [lens]: {exc}") from exc
    mount_data = _table(where, "mount", data["mount"])
    _known(where, "mount.", mount_data, _MOUNT_KEYS)
    for key in ("height_m", "pitch_deg"):
        if key not in mount_data:
            raise CameraFileError(f"{where}: missing key 'mount.{key}'")
    mount = Mount(**{k: _number(where, f"mount.{k}", v) for k, v in mount_data.items()})
    if not 0.02 <= mount.height_m <= 1.0:
        raise CameraFileError(f"{where}: key 'mount.height_m' = {mount.height_m:g}: expected 0.02..1.0 m")
    if not -30 <= mount.pitch_deg <= 80:
        raise CameraFileError(f"{where}: key 'mount.pitch_deg' = {mount.pitch_deg:g}: expected -30..80 degrees")
    return CameraModel(name, _string(where, "title", data.get("title", name)),
                       _string(where, "description", data.get("description", "")), profile, intrinsics, mount,
                       _sensor(where, data.get("sensor", {})), render_scale, path)


def _sensor(where: str, raw: Any) -> SensorParams:
    data = _table(where, "sensor", raw)
    _known(where, "sensor.", data, set(_SENSOR_FIELDS))
    kwargs: dict[str, Any] = {}
    for key, value in data.items():
        full = f"sensor.{key}"
        kind = _SENSOR_FIELDS[key].type
        if kind == "bool":
            if not isinstance(value, bool):
                raise CameraFileError(f"{where}: key {full!r} = {value!r}: expected true or false")
            kwargs[key] = value
        elif kind == "int":
            kwargs[key] = _integer(where, full, value, minimum=0)
        else:
            kwargs[key] = _number(where, full, value, minimum=0.0)
    params = SensorParams(**kwargs)
    if params.jpeg_quality > 100:
        raise CameraFileError(f"{where}: key 'sensor.jpeg_quality' = {params.jpeg_quality}: expected 0..100")
    if not 0 <= params.vignette < 1:
        raise CameraFileError(f"{where}: key 'sensor.vignette' = {params.vignette:g}: expected 0 <= vignette < 1")
    if not 0 < params.ae_min_gain <= params.ae_max_gain:
        raise CameraFileError(f"{where}: keys 'sensor.ae_min_gain', 'sensor.ae_max_gain': expected "
                              f"0 < min <= max, got {params.ae_min_gain:g}, {params.ae_max_gain:g}")
    if not 0 <= params.awb_strength <= 1:
        raise CameraFileError(f"{where}: key 'sensor.awb_strength' = {params.awb_strength:g}: expected 0..1")
    return params


def _known(where: str, prefix: str, data: dict[str, Any], valid: set[str]) -> None:
    for key in data:
        if key not in valid:
            raise CameraFileError(f"{where}: unknown key '{prefix}{key}'; valid keys: {', '.join(sorted(valid))}")


def _table(where: str, key: str, value: Any) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise CameraFileError(f"{where}: key {key!r} = {value!r}: expected a table")
    return value


def _string(where: str, key: str, value: Any) -> str:
    if not isinstance(value, str):
        raise CameraFileError(f"{where}: key {key!r} = {value!r}: expected a string")
    return value


def _number(where: str, key: str, value: Any, *, positive: bool = False, minimum: float | None = None) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise CameraFileError(f"{where}: key {key!r} = {value!r}: expected a number")
    if positive and value <= 0:
        raise CameraFileError(f"{where}: key {key!r} = {value!r}: expected a number > 0")
    if minimum is not None and value < minimum:
        raise CameraFileError(f"{where}: key {key!r} = {value!r}: expected a number >= {minimum:g}")
    return float(value)


def _integer(where: str, key: str, value: Any, *, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise CameraFileError(f"{where}: key {key!r} = {value!r}: expected a whole number")
    if value < minimum:
        raise CameraFileError(f"{where}: key {key!r} = {value}: expected >= {minimum}")
    return value
