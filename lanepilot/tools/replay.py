"""``lanepilot replay run.mcap``: a recording back on the bus, or its stages re-run and compared.

Publishing keeps the recorded order and, by default, the recorded rate (``--speed`` scales it,
``--as-fast-as-possible`` drops the pacing). Header times are shifted to now, so latencies measured
downstream stay meaningful. Stats and control are not replayed: they describe the recording's
processes, and a recorded ``arm`` must never reach a live car. ``--stages`` names the stages that run
live against the replay; their recorded outputs are not published, so they do not collide with the
fresh ones. ``--compare`` re-runs those stages in this process instead (see ``compare``) and exits 1
when any output differs beyond tolerance; it publishes nothing.

The recording reader (mcap) and the comparison (numpy, the stages' steps) are imported by the
commands that use them, so that building ``lanepilot``'s argument parser, which every ``lanepilot
run`` does, loads neither.
"""

from __future__ import annotations

import argparse
import itertools
import json
import logging
import time
from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import zenoh

from lanepilot.base.codec import Header
from lanepilot.base.config import AppConfig, ConfigError, build, load_config, parse_override, read_toml
from lanepilot.base.lifecycle import StopFlag
from lanepilot.bus.node import declare_publisher
from lanepilot.bus.topics import KEY_ROOT, TOPICS
from lanepilot.bus.wiring import STAGE_IO
from lanepilot.tools.toolbus import add_remote_flags

if TYPE_CHECKING:
    from lanepilot.launch.recording import Recorded

log = logging.getLogger("replay")

NOT_REPLAYED = frozenset({"stats", "control", "view"})


def recorded_config(paths: list[Path], user: Path | None, sets: list[str]) -> AppConfig:
    """The recording run's config, with the user's file and ``--set`` laid over it."""
    from lanepilot.launch.recording import read_metadata

    meta = read_metadata(paths).get("config")
    if meta is None:
        raise ConfigError(f"{paths[0]}: no lanepilot config in the recording's metadata")
    layers: list[tuple[str, dict[str, Any]]] = [
        (f"{paths[0]} (recorded config)", {k: v for k, v in meta.items() if k not in ("preset", "camera")})]
    if user is not None:
        layers.append((str(user), read_toml(user)))
    flags: dict[str, Any] = {}
    for text in sets:
        section, key, value = parse_override(text)
        flags.setdefault(section, {})[key] = value
    if flags:
        layers.append(("command line", flags))
    return build(layers)


def _shifted(header: Header, offset_ns: int) -> None:
    header.capture_ns += offset_ns if header.capture_ns else 0
    header.stamps = [s + offset_ns if s else 0 for s in header.stamps]


def publish(records: list[Recorded], session: zenoh.Session, vehicle: str | None, speed: float, stop: StopFlag,
            skip: set[str]) -> dict[str, int]:
    """Publish in recorded order, paced by log time / ``speed`` (0: as fast as possible)."""
    pubs: dict[str, zenoh.Publisher] = {}
    counts: dict[str, int] = {}
    started = time.monotonic_ns()
    first_log = records[0].log_time_ns if records else 0
    offset: int | None = None
    for rec in records:
        if stop.is_set():
            break
        if rec.topic.name in skip:
            continue
        if speed > 0:
            due = started + int((rec.log_time_ns - first_log) / speed)
            delay = (due - time.monotonic_ns()) / 1e9
            if delay > 0 and stop.wait(delay):
                break
        key = rec.key if vehicle is None else f"{KEY_ROOT}/{vehicle}/{rec.topic.suffix}"
        pub = pubs.get(key)
        if pub is None:
            pub = declare_publisher(session, rec.vehicle, rec.topic, key)
            pubs[key] = pub
        msg = rec.decode()
        now = time.monotonic_ns()
        if offset is None:
            offset = now - (msg.header.publish_ns or now)
        _shifted(msg.header, offset)
        msg.header.publish_ns = now
        pub.put(msg.encode())
        counts[rec.topic.name] = counts.get(rec.topic.name, 0) + 1
    for pub in pubs.values():
        pub.undeclare()
    return counts


def _with_source_frames(records: list[Recorded], config: AppConfig, source: str) -> Iterable[Recorded]:
    """The recording with its frames re-read from ``source`` (when it was recorded without them)."""
    from lanepilot.tools.compare import source_frames

    if any(r.topic.name == "frames" for r in records):
        raise ConfigError("--frames-from: the recording has its own frames")
    ids = [r.decode().header.frame_id for r in records if r.topic.name in ("edges", "lanes")]
    if not ids:
        raise ConfigError("--frames-from: the recording has no edges or lanes to compare with")
    return itertools.chain(source_frames(config, source, max(ids)), records)


def _stages(text: str | None) -> list[str]:
    stages = [s.strip() for s in text.split(",") if s.strip()] if text else []
    unknown = [s for s in stages if s not in STAGE_IO]
    if unknown:
        raise ConfigError(f"--stages {','.join(unknown)}: replayable stages are {', '.join(STAGE_IO)}")
    return stages


def _tolerances(items: list[str]) -> dict[str, float]:
    out: dict[str, float] = {}
    for item in items:
        name, _, value = item.partition("=")
        try:
            out[name.strip()] = float(value)
        except ValueError:
            raise ConfigError(f"--tolerance {item!r}: expected FIELD=NUMBER, e.g. steering.position=0.5") from None
    return out


def cmd_replay(args: argparse.Namespace) -> int:
    from lanepilot.launch.recording import read_messages
    from lanepilot.tools.compare import compare

    for path in args.files:
        if not path.is_file():
            raise ConfigError(f"{path}: recording not found")
    stages = _stages(args.stages)
    if args.compare:
        if not stages:
            raise ConfigError("--compare needs --stages, e.g. --stages hough,tracking")
        config = recorded_config(args.files, args.config, args.set)
        records: Iterable[Recorded] = list(read_messages(args.files))
        if args.frames_from:
            records = _with_source_frames(list(records), config, args.frames_from)
        try:
            results = compare(records, stages, config, _tolerances(args.tolerance))
        except ValueError as exc:
            raise ConfigError(f"{args.files[0]}: {exc}") from None
        for result in results:
            log.info("%s", result.summary())
            for d in result.differences[:args.show]:
                log.info("  frame %d %s: recorded %s, replayed %s", d.frame, d.field, d.recorded, d.replayed)
        if args.report is not None:
            args.report.write_text(json.dumps([r.to_dict() for r in results], indent=1, default=str))
        return 0 if all(r.ok for r in results) else 1
    from lanepilot.tools.toolbus import open_tool_session

    overrides: dict[str, Any] = {"bus": {"router_endpoint": args.router}} if args.router else {}
    config = load_config(args.config, overrides=overrides)
    stop = StopFlag()
    records = list(read_messages(args.files))
    skip = set(NOT_REPLAYED) | {STAGE_IO[s][1] for s in stages}
    if args.topics:
        skip |= set(TOPICS) - set(args.topics.split(","))
    speed = 0.0 if args.as_fast_as_possible else args.speed
    with open_tool_session(args, config) as session:
        time.sleep(args.settle)
        counts = publish(records, session, args.vehicle, speed, stop, skip)
    log.info("replayed %s", ", ".join(f"{k} {v}" for k, v in counts.items()) or "nothing")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    replay = sub.add_parser("replay", help="publish a recording on the bus, or re-run stages on it and compare")
    replay.add_argument("files", type=Path, nargs="+", help="MCAP recording (split parts in order)")
    pace = replay.add_mutually_exclusive_group()
    pace.add_argument("--speed", type=float, default=1.0, help="rate factor (2 = twice as fast)")
    pace.add_argument("--as-fast-as-possible", action="store_true", help="no pacing")
    replay.add_argument("--stages", help=f"stages re-run on the recording ({','.join(STAGE_IO)}); "
                        "their recorded outputs are not published")
    replay.add_argument("--compare", action="store_true",
                        help="re-run --stages here on the recorded inputs and diff with the recorded outputs")
    replay.add_argument("--tolerance", action="append", default=[], metavar="TOPIC.FIELD=X",
                        help="override a tolerance (float=1e-4 for every float; edges.data = pixel fraction)")
    replay.add_argument("--config", type=Path, help="TOML laid over the recorded config (compare)")
    replay.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                        help="change a parameter for the re-run (compare), e.g. hough.threshold=40")
    replay.add_argument("--frames-from", metavar="SOURCE",
                        help="compare: re-read the frames of a recording made without them from this video or "
                        "synthetic source")
    replay.add_argument("--report", type=Path, help="write the comparison as JSON here")
    replay.add_argument("--show", type=int, default=5, help="differences to print per stage")
    replay.add_argument("--topics", help="publish only these topics, comma-separated")
    replay.add_argument("--vehicle", help="publish under this vehicle name (default: the recorded one)")
    replay.add_argument("--router", metavar="ENDPOINT", help="the board hub's Zenoh endpoint")
    replay.add_argument("--settle", type=float, default=0.5,
                        help="seconds to wait after connecting, so subscribers are matched before the first message")
    add_remote_flags(replay)
    replay.set_defaults(func=cmd_replay)
