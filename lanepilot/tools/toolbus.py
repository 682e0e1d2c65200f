"""How a tool (top, param, view) joins a car's bus: as a local client, or from another machine.

On the car itself a tool is one more client of the board's router, like a stage. From a laptop it
connects to a board's hub over ``--connect tls/HOST:PORT`` with a certificate of ``lanepilot certs``:
``--role viewer`` (the default) may only watch, ``--role tuner`` may also change parameters, ``--role
operator`` may also arm, disarm and emergency-stop (``lanepilot arm``); none may ever steer (the hub's
access control, ``bus/session.py``). There is no way in over a bare TCP port: board B's link is TLS.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import zenoh

from lanepilot.base.config import AppConfig
from lanepilot.bus.session import remote_config_dict, stage_config_dict, to_zenoh

REMOTE_ROLES = ("viewer", "tuner", "operator")
"""The certificates a laptop's tool may join with; board certificates stay on the boards."""


def add_remote_flags(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--connect", metavar="ENDPOINT",
                        help="join a car's hub from another machine, e.g. tls/board-b.local:7448")
    parser.add_argument("--certs", type=Path, metavar="DIR",
                        help="with --connect: folder of `lanepilot certs` (ca.pem and the role's .pem and .key)")
    parser.add_argument("--role", choices=REMOTE_ROLES, default=None,
                        help="with --connect: whose certificate to use (default: tuner for `param set`, operator "
                        "for arm/disarm/stop, else viewer)")


def open_tool_session(args: argparse.Namespace, config: AppConfig, timeout_s: float = 5.0,
                      default_role: str = "viewer") -> zenoh.Session:
    """A session that gives up after ``timeout_s`` (a stage waits for its router forever; a tool run by
    hand against a car that is not running must say so)."""
    endpoint = getattr(args, "connect", None)
    if endpoint:
        certs: Path | None = getattr(args, "certs", None)
        role = getattr(args, "role", None) or default_role
        files = (str(certs / "ca.pem"), str(certs / f"{role}.pem"), str(certs / f"{role}.key")) if certs \
            else ("", "", "")
        conf = remote_config_dict(endpoint, *files, timeout_ms=int(timeout_s * 1000))
    else:
        endpoint = config.bus.router_endpoint
        conf = stage_config_dict(config.bus)
        conf["connect"].update({"timeout_ms": int(timeout_s * 1000), "exit_on_failure": True})
    try:
        return zenoh.open(to_zenoh(conf))
    except zenoh.ZError as error:
        raise RuntimeError(f"cannot reach the car's Zenoh hub at {endpoint} (is lanepilot running?): "
                           f"{str(error).splitlines()[0] if str(error) else type(error).__name__}") from None
