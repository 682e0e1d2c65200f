"""The board's Zenoh hub process: the seed peer of the one-board peer mesh (default), or a router.

The launcher starts it before any stage, so stages always have something to connect to.
"""

from __future__ import annotations

import argparse
import logging

from lanepilot.base.config import ConfigError
from lanepilot.base.lifecycle import StopFlag, die_with_parent, setup_logging
from lanepilot.base.options import add_config_flags, config_from_args
from lanepilot.base.priority import raise_priority
from lanepilot.bus.session import open_hub_session
from lanepilot.bus.topics import alive_key

log = logging.getLogger("hub")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="lanepilot-hub", description="lanepilot Zenoh router")
    add_config_flags(parser)
    args = parser.parse_args(argv)
    setup_logging("hub")
    die_with_parent()
    stop = StopFlag()
    try:
        config = config_from_args(args)
    except ConfigError as error:
        log.error("%s", error)
        return 2
    raise_priority("hub", config.scheduling)
    try:
        session = open_hub_session(config.bus)
    except Exception as error:  # noqa: BLE001 - zenoh raises its own error type with the reason
        log.error("cannot start the Zenoh %s on %s: %s", config.bus.topology, config.bus.router_endpoint,
                  str(error).splitlines()[0] if str(error) else type(error).__name__)
        return 2
    with session:
        token = session.liveliness().declare_token(alive_key(config.vehicle, "hub"))
        # Every hub's token is "hub", so on two boards one hub's restart is hidden by the other's; the
        # board's own name tells them apart (the soak waits for it after killing one).
        board_token = session.liveliness().declare_token(alive_key(config.vehicle, f"hub-{config.bus.board}"))
        log.info("zenoh %s listening on %s", "router" if config.bus.topology == "router" else "seed peer",
                 ", ".join([config.bus.router_endpoint, *config.bus.extra_listen]))
        stop.wait(None)
        board_token.undeclare()
        token.undeclare()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
