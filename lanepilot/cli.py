"""The ``lanepilot`` command: thin argument parsing over config, launcher and tools.

Names are chosen so they cannot be confused: ``--profile`` is a deployment (single-board, two-board,
sim), ``--camera`` a camera profile, ``--protocol`` a wire format, ``--preset`` a set of algorithm values.
"""

from __future__ import annotations

import argparse
import dataclasses
import getpass
import logging
import socket
import sys
from pathlib import Path

from lanepilot.base.config import ConfigError, dumps_toml
from lanepilot.base.lifecycle import setup_logging
from lanepilot.base.options import add_config_flags, config_from_args
from lanepilot.tools.toolbus import add_remote_flags

log = logging.getLogger("lanepilot")

PROFILES = ("single-board", "two-board")


def _board(args: argparse.Namespace) -> str:
    if args.profile == "single-board":
        if args.board not in (None, "single"):
            raise ConfigError("--board A/B needs --profile two-board")
        return "single"
    if args.board not in ("A", "B"):
        raise ConfigError("--profile two-board needs --board A (camera: capture, preprocess) or --board B "
                          "(Arduino: hough, tracking, serial)")
    return str(args.board)


def cmd_run(args: argparse.Namespace) -> int:
    from lanepilot.launch.launcher import Launcher

    board = _board(args)
    config = config_from_args(args)
    config = dataclasses.replace(config, bus=dataclasses.replace(config.bus, board=board))
    if board != "single" and not config.bus.link_endpoint:
        raise ConfigError("two-board: set [bus] link_endpoint (board B's address, e.g. tls/board-b.local:7448) "
                          "in --config or with --link")
    if config.serial.port and not config.serial.armed and board != "A":
        log.warning("real serial port %s: the car starts DISARMED; run `lanepilot arm` to drive",
                    config.serial.port)
    if args.in_process:
        if board != "single":
            raise ConfigError("--in-process runs every stage in one process: it needs --profile single-board")
        from lanepilot.launch.inprocess import run_in_process

        return run_in_process(config, trace=args.trace, status=not args.quiet)
    return Launcher(config, board=board, trace=args.trace, status=not args.quiet,
                    companions=frozenset(getattr(args, "companions", ())), exits_after=True).run()


def cmd_config(args: argparse.Namespace) -> int:
    sys.stdout.write(dumps_toml(config_from_args(args)))
    return 0


def cmd_control(args: argparse.Namespace) -> int:
    from lanepilot.launch.launcher import publish_control, send_control

    config = config_from_args(args)
    origin = f"{getpass.getuser()}@{socket.gethostname()}"
    if args.connect:
        from lanepilot.tools.toolbus import open_tool_session

        with open_tool_session(args, config, default_role="operator") as session:
            send_control(session, config.vehicle, args.command_name, origin)
    else:
        publish_control(config, args.command_name, origin)
    log.info("%s sent to %s", args.command_name, config.vehicle)
    return 0


def cmd_certs(args: argparse.Namespace) -> int:
    from lanepilot.deploy.certs import make_certs

    for path in make_certs(args.out, args.board_b_host, args.viewer_host):
        log.info("wrote %s", path)
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="lanepilot", description="Real-time lane keeping: Pi vision, Arduino PID.")
    parser.add_argument("--log-level", default=None, help="DEBUG, INFO, WARNING")
    sub = parser.add_subparsers(dest="command", required=True)

    run = sub.add_parser("run", help="run the pipeline on this board")
    add_config_flags(run)
    run.add_argument("--profile", default="single-board", choices=PROFILES, help="deployment (deploy/profiles)")
    run.add_argument("--board", choices=("A", "B"), help="two-board: which board this is")
    run.add_argument("--link", metavar="ENDPOINT", help="two-board: board B's link endpoint, e.g. tls/10.0.0.2:7448")
    run.add_argument("--armed", action="store_true", help="drive at once on a real serial port")
    run.add_argument("--trace", type=Path, help="write a JSON line per frame to this file")
    run.add_argument("--quiet", action="store_true", help="no status line")
    run.add_argument("--in-process", action="store_true",
                     help="the same stages called in one process, no bus (single-core boards, perf reference)")
    run.set_defaults(func=cmd_run)

    config = sub.add_parser("config", help="print the effective config")
    add_config_flags(config)
    config.set_defaults(func=cmd_config)

    for name, text in (("arm", "let a running car drive"), ("disarm", "stop driving (motors stop)"),
                       ("stop", "emergency stop, latched until `lanepilot arm`")):
        control = sub.add_parser(name, help=text)
        add_config_flags(control)
        add_remote_flags(control)
        control.set_defaults(func=cmd_control, command_name="estop" if name == "stop" else name)

    certs = sub.add_parser("certs", help="make a CA and per-role certificates for two-board mutual TLS")
    certs.add_argument("--out", type=Path, required=True, help="folder for ca.pem, board-a/b, viewer and tuner certs")
    certs.add_argument("--board-b-host", action="append", required=True, metavar="HOST",
                       help="name or address board A uses to reach board B (repeatable)")
    certs.add_argument("--viewer-host", action="append", default=[], metavar="HOST")
    certs.set_defaults(func=cmd_certs)

    try:
        from lanepilot.tools.firmware import register
    except ImportError:
        pass
    else:
        register(sub)
    from lanepilot.tools.simulate import register as register_sim

    register_sim(sub)
    from lanepilot.tools.simlabels import register as register_simlabels

    register_simlabels(sub)
    from lanepilot.tools.evaluation import register as register_eval

    register_eval(sub)
    from lanepilot.tools.detbench import register as register_bench_detector

    register_bench_detector(sub)
    from lanepilot.tools.record import register as register_record

    register_record(sub)
    from lanepilot.tools.replay import register as register_replay

    register_replay(sub)
    from lanepilot.tools.top import register as register_top

    register_top(sub)
    from lanepilot.tools.params import register as register_param

    register_param(sub)
    from lanepilot.tools.view import register as register_view

    register_view(sub)
    from lanepilot.tools.doctor import register as register_doctor

    register_doctor(sub)
    from lanepilot.tools.calibratecli import register as register_calibrate

    register_calibrate(sub)
    from lanepilot.perf.cli import register as register_perf

    register_perf(sub)
    from lanepilot.perf.soak.cli import register as register_soak

    register_soak(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    setup_logging("lanepilot", args.log_level)
    try:
        return int(args.func(args) or 0)
    except ConfigError as error:
        log.error("%s", error)
        return 2
    except KeyboardInterrupt:
        return 130
    except RuntimeError as error:
        log.error("%s", error)
        return 1


if __name__ == "__main__":
    raise SystemExit(main())
