"""``lanepilot record out.mcap`` and ``lanepilot run --record``: the command line over ``recorder``."""

from __future__ import annotations

import argparse
import contextlib
import logging
from collections.abc import Iterator
from pathlib import Path

from lanepilot.bus.topics import TOPICS
from lanepilot.launch.recordopts import COMPRESSION_NAMES, NOT_RECORDED, parse_size, parse_split
from lanepilot.launch.runhooks import companion_config, companion_process, config_timeout, extend_run
from lanepilot.tools.toolbus import add_remote_flags

log = logging.getLogger("record")


def cmd_record(args: argparse.Namespace) -> int:
    from lanepilot.base.config import ConfigError
    from lanepilot.base.lifecycle import StopFlag, die_with_parent
    from lanepilot.base.options import config_from_args
    from lanepilot.bus.node import StageNode
    from lanepilot.launch.recorder import Recorder, recording_metadata
    from lanepilot.tools.toolbus import open_tool_session

    die_with_parent()
    stop = StopFlag()
    config = config_from_args(args)
    topics = set(args.topics.split(",")) if args.topics else set(TOPICS) - NOT_RECORDED
    excluded = set(args.exclude.split(",")) if args.exclude else set()
    if unknown := (topics | excluded) - set(TOPICS):
        raise ConfigError(f"unknown topics {sorted(unknown)}; known: {', '.join(TOPICS)}")
    topics -= excluded
    with open_tool_session(args, config, timeout_s=args.connect_timeout) as session:
        recorder = Recorder(session, config.vehicle, args.out, metadata=recording_metadata(config),
                            compression=args.compression, split=args.split, max_bytes=args.max_size, topics=topics,
                            images=args.images)
        node = StageNode(session, config.vehicle, "recorder")
        node.ready(recorder.report)
        try:
            stop.wait(args.duration or None)
        finally:
            node.close()
            recorder.close()
    report = recorder.report()
    log.info("recorded %s (%d messages, %d dropped, %d malformed) in %s", report["recorded"],
             sum(report["recorded"].values()), report["dropped"], report["invalid"], ", ".join(report["parts"]))
    return 0


def _record_flags(parser: argparse.ArgumentParser, run: bool) -> None:
    what = "record every topic of this run to this MCAP file" if run else "MCAP file to write"
    if run:
        parser.add_argument("--record", type=Path, metavar="FILE", help=what)
        parser.add_argument("--record-exclude", metavar="TOPICS",
                            help="record all topics but these, comma-separated (frames: ~50x smaller)")
    parser.add_argument("--max-size", type=parse_size, default=0, metavar="SIZE",
                        help="cap the recording's disk use (500M, 2G): with --split the oldest parts go")
    parser.add_argument("--split", type=parse_split, default=None, metavar="SIZE|DURATION",
                        help="start a new part file every SIZE (100M) or DURATION (60s, 5min)")
    parser.add_argument("--compression", choices=COMPRESSION_NAMES, default="zstd", help="MCAP chunk compression")
    parser.add_argument("--images" if not run else "--record-images", dest="images", action="store_true",
                        help="also write each frame as a JPEG sensor_msgs/CompressedImage (Foxglove's Image panel)")


@contextlib.contextmanager
def _run_recording(args: argparse.Namespace) -> Iterator[None]:
    if args.record is None:
        yield
        return
    from lanepilot.base.config import ConfigError

    if getattr(args, "in_process", False):
        raise ConfigError("--record needs the stages on the bus; it does not work with --in-process")
    with companion_config(args) as config_json:
        argv = ["record", str(args.record), "--compression", args.compression, "--config-json", str(config_json),
                "--connect-timeout", str(config_timeout(args))]
        if args.max_size:
            argv += ["--max-size", str(args.max_size)]
        if args.record_exclude:
            argv += ["--exclude", args.record_exclude]
        if args.images:
            argv.append("--images")
        if args.split is not None:
            argv += ["--split", f"{args.split.seconds:g}s" if args.split.seconds else str(args.split.bytes)]
        args.companions = {*getattr(args, "companions", ()), "recorder"}
        with companion_process(argv, "recorder"):
            yield


def register(sub: argparse._SubParsersAction) -> None:
    from lanepilot.base.options import add_config_flags

    record = sub.add_parser("record", help="record every topic of a running car to MCAP (opens in Foxglove)")
    record.add_argument("out", type=Path, help="MCAP file to write (parts get -000, -001 with --split)")
    add_config_flags(record)
    _record_flags(record, run=False)
    record.add_argument("--topics", help=f"only these topics, comma-separated ({', '.join(TOPICS)})")
    record.add_argument("--exclude", help="all topics but these, comma-separated (e.g. frames)")
    record.add_argument("--duration", type=float, default=0.0, help="stop after this many seconds")
    record.add_argument("--connect-timeout", type=float, default=5.0, help=argparse.SUPPRESS)
    add_remote_flags(record)
    record.set_defaults(func=cmd_record)
    extend_run(sub, lambda run: _record_flags(run, run=True), _run_recording)
