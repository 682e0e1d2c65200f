"""``lanepilot firmware build|flash``: the command line over ``lanepilot.firmware.build``."""

from __future__ import annotations

import argparse
import logging
from collections.abc import Sequence
from pathlib import Path

from lanepilot.firmware.toolchain import FirmwareError, build, flash

log = logging.getLogger(__name__)


def _cmd_build(args: argparse.Namespace) -> int:
    try:
        hex_path = build(args.out, protocol=args.protocol)
    except FirmwareError as exc:
        log.error("%s", exc)
        return 1
    log.info("firmware image: %s", hex_path)
    return 0


def _cmd_flash(args: argparse.Namespace) -> int:
    try:
        flash(args.port, args.hex, dry_run=args.dry_run)
    except (FirmwareError, ValueError) as exc:
        log.error("%s", exc)
        return 1
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``firmware build`` and ``firmware flash --port PORT``; each sets ``func(args) -> exit code``."""
    fw = subparsers.add_parser("firmware", help="build or flash the Arduino firmware")
    sub = fw.add_subparsers(dest="firmware_command", metavar="{build,flash}")
    sub.required = True
    b = sub.add_parser("build", help="build the Uno firmware with avr-gcc (Debian's Arduino core)")
    b.add_argument("--out", type=Path, default=None, help="build folder (default: firmware/build)")
    b.add_argument("--protocol", choices=("framed", "paper"), default="framed",
                   help="wire format when the board's protocol jumper is open (default: framed)")
    b.set_defaults(func=_cmd_build)
    f = sub.add_parser("flash", help="flash the firmware to an Uno with avrdude")
    f.add_argument("--port", required=True, help="serial port of the board, e.g. /dev/ttyACM0")
    f.add_argument("--hex", type=Path, default=None, help="image to flash (default: build it first)")
    f.add_argument("--dry-run", action="store_true", help="print the avrdude command, do not run it")
    f.set_defaults(func=_cmd_flash)


def main(argv: Sequence[str] | None = None) -> int:
    """Standalone entry point (``python -m lanepilot.tools.firmware``) until the main CLI hooks it up."""
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    parser = argparse.ArgumentParser(prog="lanepilot")
    register(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    return int(args.func(args))




if __name__ == "__main__":
    raise SystemExit(main())
