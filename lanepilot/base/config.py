"""One TOML config, a section per stage, validated into dataclasses at start-up.

Layers, later wins: the preset (algorithm values; ``paper`` is the paper's), the camera profile
(working size, ROI, angle bands), the user's file, then command-line flags. Every key remembers which
layer set it, so an error names the file and the key and says what was expected. There is no global
config object: ``load_config`` returns an ``AppConfig`` that is passed down.
"""

from __future__ import annotations

import dataclasses
import json
import tomllib
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import lanepilot.deploy as deploy
from lanepilot.base.protocol import PROTOCOLS
from lanepilot.base.schema.bus import TOPOLOGIES, BusConfig
from lanepilot.base.schema.hough import METHODS, HoughParams
from lanepilot.base.schema.lanes import LANE_MODELS, LanesConfig
from lanepilot.base.schema.pid import PidParams
from lanepilot.base.schema.preprocess import PreprocessParams
from lanepilot.base.schema.tracking import SMOOTHINGS, TrackingParams

PACKAGE_DIR = Path(__file__).resolve().parents[1]
PRESETS_DIR = PACKAGE_DIR / "presets"
CAMERAS_DIR = PACKAGE_DIR / "cameras"
DEFAULT_PRESET = "lanepilot"
"""The algorithm values `lanepilot run` and `lanepilot sim` use without --preset."""
DEFAULT_CAMERA = "paper"
"""The camera profile used when neither --camera, the config file nor the preset names one."""
PROFILES_DIR = Path(deploy.__file__).resolve().parent / "profiles"


class ConfigError(ValueError):
    """A config problem, phrased for the user: file, key, what was expected."""


@dataclass(frozen=True)
class CaptureConfig:
    source: str = "synthetic"
    width: int = 320
    height: int = 240
    fps: float = 0.0
    """Pacing rate; 0 means the source's own rate (30 for the synthetic road and image folders)."""
    max_rate: bool = False
    loop: bool = False
    seed: int = 0
    max_frames: int = 0
    """Stop after this many frames; 0 runs until the source ends."""


@dataclass(frozen=True)
class SerialConfig:
    port: str = ""
    """A device, a pty path or a pyserial URL. Empty: the launcher's virtual port."""
    protocol: str = "framed"
    baud: int = 115200
    keepalive_ms: int = 100
    ready_timeout_s: float = 2.0
    write_timeout_s: float = 0.05
    reconnect_max_s: float = 0.5
    stale_periods: float = 3.0
    """Tracking's output is stale after this many input periods (the slower of --fps and the measured one)..."""
    stale_min_ms: float = 150.0
    """...but never sooner than this (jitter at high rates)..."""
    stale_max_ms: float = 1000.0
    """...nor later (and this while the rate is still unknown)."""
    armed: bool = False
    """A real port starts disarmed unless this (or --armed) says otherwise; the virtual one is armed."""
    trace: str = ""
    """A file the serial stage appends each frame's trace line to (``lanepilot run --trace`` sets it)."""

    def __post_init__(self) -> None:
        if self.stale_periods <= 0:
            raise ValueError(f"stale_periods must be above 0, got {self.stale_periods}")
        if not 0 < self.stale_min_ms <= self.stale_max_ms:
            raise ValueError(f"need 0 < stale_min_ms <= stale_max_ms, got {self.stale_min_ms} and {self.stale_max_ms}")


@dataclass(frozen=True)
class LauncherConfig:
    start_timeout_s: float = 30.0
    restart_backoff_s: float = 0.5
    restart_backoff_max_s: float = 8.0
    stop_timeout_s: float = 5.0
    status_interval_s: float = 1.0


SCHEDULING_POLICIES = ("nice", "rr")


@dataclass(frozen=True)
class SchedulingConfig:
    """Each stage process's priority, set by the stage itself before its first thread: the pipeline
    runs ahead of whatever else the board runs, and the serial stage (the keepalive and the stale stop)
    ahead of the pipeline. The real-time class, or a nice value below 0, needs CAP_SYS_NICE (root, or
    the systemd unit's grant); without it a stage says so in one line and runs at its normal priority."""

    nice: int = -5
    serial_nice: int = -10
    policy: str = "rr"
    """``rr``: the real-time round-robin class at ``rt_priority`` (the serial stage one above), which no
    normal process can delay: beside a busy process on each core, p99 at 30 fps 24.6 ms with the nice
    values and 11.2 ms with this (``perf/README.md``). The kernel still leaves normal processes 5 % of
    each second (``sched_rt_runtime_us``), so a stage that spins cannot lock the board up. ``nice``: the
    nice values above instead."""
    rt_priority: int = 10

    def __post_init__(self) -> None:
        for name in ("nice", "serial_nice"):
            if not -20 <= getattr(self, name) <= 19:
                raise ValueError(f"{name} must be within -20..19, got {getattr(self, name)}")
        if self.policy not in SCHEDULING_POLICIES:
            raise ValueError(f"policy must be one of {', '.join(SCHEDULING_POLICIES)}, got {self.policy!r}")
        if not 1 <= self.rt_priority <= 98:
            raise ValueError(f"rt_priority must be within 1..98, got {self.rt_priority}")


@dataclass(frozen=True)
class AppConfig:
    vehicle: str = "car"
    preset: str = DEFAULT_PRESET
    camera: str = DEFAULT_CAMERA
    capture: CaptureConfig = field(default_factory=CaptureConfig)
    preprocess: PreprocessParams = field(default_factory=PreprocessParams)
    hough: HoughParams = field(default_factory=HoughParams)
    tracking: TrackingParams = field(default_factory=TrackingParams)
    serial: SerialConfig = field(default_factory=SerialConfig)
    bus: BusConfig = field(default_factory=BusConfig)
    launcher: LauncherConfig = field(default_factory=LauncherConfig)
    scheduling: SchedulingConfig = field(default_factory=SchedulingConfig)
    pid: PidParams = field(default_factory=PidParams)
    lanes: LanesConfig = field(default_factory=LanesConfig)


SECTIONS: dict[str, type] = {
    "capture": CaptureConfig,
    "preprocess": PreprocessParams,
    "hough": HoughParams,
    "tracking": TrackingParams,
    "serial": SerialConfig,
    "bus": BusConfig,
    "launcher": LauncherConfig,
    "scheduling": SchedulingConfig,
    "pid": PidParams,
    "lanes": LanesConfig,
}
TOP_LEVEL = ("vehicle", "preset", "camera")
CHOICES: dict[tuple[str, str], tuple[str, ...]] = {
    ("serial", "protocol"): PROTOCOLS,
    ("bus", "topology"): TOPOLOGIES,
    ("hough", "method"): METHODS,
    ("tracking", "smoothing"): SMOOTHINGS,
    ("lanes", "model"): LANE_MODELS,
}

Layer = tuple[str, dict[str, Any]]


def read_toml(path: Path) -> dict[str, Any]:
    try:
        with path.open("rb") as f:
            return tomllib.load(f)
    except FileNotFoundError:
        raise ConfigError(f"{path}: config file not found") from None
    except tomllib.TOMLDecodeError as error:
        raise ConfigError(f"{path}: not valid TOML: {error}") from None


def _named_file(kind: str, folder: Path, name: str) -> Path:
    candidate = Path(name)
    if candidate.suffix == ".toml" or "/" in name:
        return candidate
    path = folder / f"{name}.toml"
    if not path.exists():
        known = ", ".join(sorted(p.stem for p in folder.glob("*.toml")))
        raise ConfigError(f"unknown {kind} {name!r}; known: {known}")
    return path


def available(kind: str) -> list[str]:
    folder = {"preset": PRESETS_DIR, "camera": CAMERAS_DIR, "profile": PROFILES_DIR}[kind]
    return sorted(p.stem for p in folder.glob("*.toml"))


def load_config(path: Path | None = None, *, preset: str | None = None, camera: str | None = None,
                profile: str | None = None, overrides: dict[str, Any] | None = None) -> AppConfig:
    """Merge preset, camera profile, deployment profile, the user's file and flags, then validate."""
    user: dict[str, Any] = read_toml(path) if path is not None else {}
    flags = overrides or {}
    preset_name = preset or flags.get("preset") or user.get("preset") or DEFAULT_PRESET
    preset_path = _named_file("preset", PRESETS_DIR, str(preset_name))
    preset_data = read_toml(preset_path)
    camera_name = (camera or flags.get("camera") or user.get("camera") or preset_data.get("camera")
                   or DEFAULT_CAMERA)
    camera_path = _named_file("camera profile", CAMERAS_DIR, str(camera_name))
    layers: list[Layer] = [(str(preset_path), preset_data), (str(camera_path), read_toml(camera_path))]
    if profile is not None:
        profile_path = _named_file("deployment profile", PROFILES_DIR, profile)
        layers.append((str(profile_path), read_toml(profile_path)))
    if path is not None:
        layers.append((str(path), user))
    if flags:
        layers.append(("command line", flags))
    merged = build(layers)
    return dataclasses.replace(merged, preset=str(preset_name), camera=str(camera_name))


def build(layers: list[Layer]) -> AppConfig:
    """Validate and merge layers in order; each error names the layer (file) and key."""
    top: dict[str, Any] = {}
    sections: dict[str, dict[str, Any]] = {name: {} for name in SECTIONS}
    origins: dict[tuple[str, str], str] = {}
    for origin, data in layers:
        if not isinstance(data, dict):
            raise ConfigError(f"{origin}: expected a table")
        for key, value in data.items():
            if key in TOP_LEVEL:
                top[key] = _check_value(origin, "", key, value, str)
            elif key in SECTIONS:
                if not isinstance(value, dict):
                    raise ConfigError(f"{origin}: [{key}] must be a table, got {value!r}")
                hints = typing.get_type_hints(SECTIONS[key])
                for sub, subvalue in value.items():
                    if sub not in hints:
                        valid = ", ".join(f.name for f in dataclasses.fields(SECTIONS[key]))
                        raise ConfigError(f"{origin}: [{key}] unknown key {sub!r}; valid keys: {valid}")
                    checked = _check_value(origin, key, sub, subvalue, hints[sub])
                    allowed = CHOICES.get((key, sub))
                    if allowed and checked not in allowed:
                        raise ConfigError(f"{origin}: [{key}] {sub} = {checked!r}: expected one of {allowed}")
                    sections[key][sub] = checked
                    origins[(key, sub)] = origin
            else:
                valid = ", ".join([*TOP_LEVEL, *SECTIONS])
                raise ConfigError(f"{origin}: unknown key {key!r}; valid top-level keys and sections: {valid}")
    built: dict[str, Any] = {}
    for name, cls in SECTIONS.items():
        try:
            built[name] = cls(**sections[name])
        except (ValueError, TypeError) as error:
            where = sorted({origins[(name, k)] for k in sections[name]}) or ["defaults"]
            raise ConfigError(f"{', '.join(where)}: [{name}] {error}") from None
    return AppConfig(**{k: v for k, v in top.items() if k == "vehicle"}, **built)


def _check_value(origin: str, section: str, key: str, value: Any, expected: Any) -> Any:
    where = f"{origin}: [{section}] {key}" if section else f"{origin}: {key}"
    ok, converted = _coerce(value, expected)
    if not ok:
        raise ConfigError(f"{where} = {value!r}: expected {type_name(expected)}")
    return converted


def _coerce(value: Any, expected: Any) -> tuple[bool, Any]:
    origin = typing.get_origin(expected)
    args = typing.get_args(expected)
    if origin in (types.UnionType, typing.Union):
        for arg in args:
            if arg is type(None) and value is None:
                return True, None
            ok, converted = _coerce(value, arg)
            if ok:
                return True, converted
        return False, None
    if expected is bool:
        return isinstance(value, bool), value
    if expected is int:
        return isinstance(value, int) and not isinstance(value, bool), value
    if expected is float:
        ok = isinstance(value, int | float) and not isinstance(value, bool)
        return ok, float(value) if ok else None
    if expected is str:
        return isinstance(value, str), value
    if origin is tuple:
        if not isinstance(value, list | tuple):
            return False, None
        items = args if args[-1] is not Ellipsis else [args[0]] * len(value)
        if len(items) != len(value):
            return False, None
        out = []
        for item, item_type in zip(value, items, strict=True):
            ok, converted = _coerce(item, item_type)
            if not ok:
                return False, None
            out.append(converted)
        return True, tuple(out)
    if origin is list:
        if not isinstance(value, list | tuple):
            return False, None
        out = []
        for item in value:
            ok, converted = _coerce(item, args[0])
            if not ok:
                return False, None
            out.append(converted)
        return True, out
    return False, None


def type_name(expected: Any) -> str:
    """What a key expects, in words: for config errors and the param server's description of a section."""
    origin = typing.get_origin(expected)
    args = typing.get_args(expected)
    if origin in (types.UnionType, typing.Union):
        return " or ".join(type_name(a) for a in args)
    if expected is type(None):
        return "nothing (omit the key)"
    if origin is tuple:
        if args and args[-1] is Ellipsis:
            return f"an array of {type_name(args[0])}"
        return f"an array of {len(args)} ({', '.join(type_name(a) for a in args)})"
    if origin is list:
        return f"an array of {type_name(args[0])}"
    return {bool: "true or false", int: "an integer", float: "a number", str: "a string"}.get(
        expected, str(expected))


def to_dict(config: AppConfig) -> dict[str, Any]:
    return dataclasses.asdict(config)


def from_dict(data: dict[str, Any], origin: str = "launcher") -> AppConfig:
    """Rebuild a config the launcher handed to a stage (already validated, re-checked anyway)."""
    layer = {k: v for k, v in data.items() if k != "preset" and k != "camera"}
    built = build([(origin, layer)])
    return dataclasses.replace(built, preset=data.get("preset", DEFAULT_PRESET),
                               camera=data.get("camera", DEFAULT_CAMERA))


def dumps_json(config: AppConfig) -> str:
    return json.dumps(to_dict(config))


def dumps_toml(config: AppConfig) -> str:
    """The effective config as TOML, for ``lanepilot config``."""
    data = to_dict(config)
    lines = [f"{k} = {json.dumps(data[k])}" for k in TOP_LEVEL]
    for section in SECTIONS:
        lines.append(f"\n[{section}]")
        for key, value in data[section].items():
            if value is None:
                lines.append(f"# {key} is unset")
            else:
                lines.append(f"{key} = {json.dumps(list(value) if isinstance(value, tuple) else value)}")
    return "\n".join(lines) + "\n"


def parse_override(text: str) -> tuple[str, str, Any]:
    """``section.key=value`` from ``--set``; the value is read as TOML so types are checked later."""
    if "=" not in text or "." not in text.split("=", 1)[0]:
        raise ConfigError(f"--set {text!r}: expected section.key=value, e.g. hough.threshold=30")
    dotted, raw = text.split("=", 1)
    section, key = dotted.strip().split(".", 1)
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()
    return section, key, value
