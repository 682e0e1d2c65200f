"""The thin process shell every stage shares: arguments, config, session, one-line errors.

Each stage module exposes ``main()``, which calls ``run_stage`` with its own loop. The loop gets the
validated config, a ``StageNode`` on an open Zenoh session and the stop flag; it never parses
arguments or opens sessions itself.
"""

from __future__ import annotations

import argparse
import logging
from collections.abc import Callable

from lanepilot.base.config import AppConfig, ConfigError
from lanepilot.base.lifecycle import StartupError, StopFlag, die_with_parent, setup_logging
from lanepilot.base.options import add_config_flags, config_from_args
from lanepilot.base.priority import raise_priority
from lanepilot.bus.node import StageNode
from lanepilot.bus.session import open_stage_session

StageLoop = Callable[[AppConfig, StageNode, StopFlag], None]

EXIT_STARTUP = 2

log = logging.getLogger(__name__)


def stage_arguments(stage: str) -> argparse.ArgumentParser:
    """The launcher passes ``--config-json``; by hand, a stage takes the same config flags as any command."""
    parser = argparse.ArgumentParser(prog=f"lanepilot-{stage}", description=f"lanepilot {stage} stage")
    add_config_flags(parser)
    parser.add_argument("--log-level", default=None)
    return parser


def run_stage(stage: str, loop: StageLoop, argv: list[str] | None = None) -> int:
    args = stage_arguments(stage).parse_args(argv)
    setup_logging(stage, args.log_level)
    die_with_parent()
    stop = StopFlag()
    try:
        config = config_from_args(args)
        raise_priority(stage, config.scheduling)
        with open_stage_session(config.bus) as session:
            node = StageNode(session, config.vehicle, stage)
            try:
                loop(config, node, stop)
            finally:
                node.close()
    except (StartupError, ConfigError) as error:
        log.error("%s", error)
        return EXIT_STARTUP
    except KeyboardInterrupt:
        return 0
    return 0
