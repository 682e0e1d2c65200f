"""The board's Zenoh hub process: the seed peer of the one-board peer mesh (default), or a router.

The launcher starts it before any stage, so stages always have something to connect to.
"""

from __future__ import annotations

import argparse
import json
import logging
from pathlib import Path

from lanepilot.bus.session import open_hub_session
from lanepilot.bus.topics import alive_key
from lanepilot.config import ConfigError, from_dict
from lanepilot.lifecycle import StopFlag, die_with_parent, setup_logging

log = logging.getLogger("hub")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="lanepilot-hub", description="lanepilot Zenoh router")
    parser.add_argument("--config-json", type=Path, required=True)
    args = parser.parse_args(argv)
    setup_logging("hub")
    die_with_parent()
    stop = StopFlag()
    try:
        config = from_dict(json.loads(args.config_json.read_text()), origin=str(args.config_json))
    except (OSError, ValueError, ConfigError) as error:
        log.error("%s", error)
        return 2
    try:
        session = open_hub_session(config.bus)
    except Exception as error:  # noqa: BLE001 - zenoh raises its own error type with the reason
        log.error("cannot start the Zenoh %s on %s: %s", config.bus.topology, config.bus.router_endpoint,
                  str(error).splitlines()[0] if str(error) else type(error).__name__)
        return 2
    with session:
        token = session.liveliness().declare_token(alive_key(config.vehicle, "hub"))
        log.info("zenoh %s listening on %s", "router" if config.bus.topology == "router" else "seed peer",
                 ", ".join([config.bus.router_endpoint, *config.bus.extra_listen]))
        stop.wait(None)
        token.undeclare()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
