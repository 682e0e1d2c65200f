"""The config flags every command shares, and the one way from parsed arguments to a validated config.

A process started by the launcher gets ``--config-json`` (the run's effective config, already merged);
a command run by hand gets the layers (preset, camera profile, deployment profile, ``--config``, flags).
Stages, the hub, the tools and the CLI all call ``config_from_args``, so no two of them merge a config
differently.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from lanepilot.base.config import AppConfig, ConfigError, available, from_dict, load_config, parse_override


def add_config_flags(parser: argparse.ArgumentParser) -> None:
    """``--config``, ``--preset``, ``--camera``, the common overrides, and the launcher's ``--config-json``."""
    parser.add_argument("--config", type=Path, help="TOML config file (a section per stage)")
    parser.add_argument("--preset", help=f"algorithm values: {', '.join(available('preset'))}")
    parser.add_argument("--camera", help=f"camera profile: {', '.join(available('camera'))} or a .toml file")
    parser.add_argument("--vehicle", help="vehicle name in the bus keys (lanepilot/<vehicle>/...)")
    parser.add_argument("--source", help="synthetic | picamera | camera:N | video file(s) | image folder/glob")
    parser.add_argument("--serial", metavar="PORT", help="serial port or pyserial URL (default: a virtual port)")
    parser.add_argument("--protocol", choices=("framed", "paper"), help="serial wire format")
    parser.add_argument("--fps", type=float, help="pace the source at this rate")
    parser.add_argument("--max-rate", action="store_true", default=None, help="do not pace the source")
    parser.add_argument("--loop", action="store_true", default=None, help="loop a video or image folder")
    parser.add_argument("--frames", type=int, help="stop after this many frames")
    parser.add_argument("--topology", choices=("router", "peer"), help="Zenoh topology on the board")
    parser.add_argument("--router", metavar="ENDPOINT", help="the board hub's Zenoh endpoint")
    parser.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                        help="override any config key (repeatable)")
    add_config_json_flag(parser)


def add_config_json_flag(parser: argparse.ArgumentParser) -> None:
    """Only the launcher's effective config (processes it starts take nothing else)."""
    parser.add_argument("--config-json", type=Path, help=argparse.SUPPRESS)


def overrides_from_args(args: argparse.Namespace) -> dict[str, Any]:
    """The flags as a config layer (the ``command line`` layer errors name)."""
    flags: dict[str, Any] = {}

    def put(section: str, key: str, value: Any) -> None:
        if value is not None:
            flags.setdefault(section, {})[key] = value

    if getattr(args, "vehicle", None):
        flags["vehicle"] = args.vehicle
    for section, key, attr in (("capture", "source", "source"), ("capture", "fps", "fps"),
                               ("capture", "max_rate", "max_rate"), ("capture", "loop", "loop"),
                               ("capture", "max_frames", "frames"), ("serial", "port", "serial"),
                               ("serial", "protocol", "protocol"), ("bus", "topology", "topology"),
                               ("bus", "router_endpoint", "router"), ("bus", "link_endpoint", "link")):
        put(section, key, getattr(args, attr, None))
    if getattr(args, "armed", False):
        put("serial", "armed", True)
    for text in getattr(args, "set", None) or []:
        section, key, value = parse_override(text)
        put(section, key, value)
    return flags


def read_config_json(path: Path) -> AppConfig:
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError) as error:
        raise ConfigError(f"{path}: cannot read the launcher's config: {error}") from None
    return from_dict(data, origin=str(path))


def config_from_args(args: argparse.Namespace) -> AppConfig:
    """The launcher's config when given one, else every layer merged and validated."""
    config_json = getattr(args, "config_json", None)
    if config_json is not None:
        return read_config_json(config_json)
    return load_config(getattr(args, "config", None), preset=getattr(args, "preset", None),
                       camera=getattr(args, "camera", None), profile=getattr(args, "profile", None),
                       overrides=overrides_from_args(args))
