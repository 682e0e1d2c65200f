"""A client on the bus that does one thing the two-board tests ask for, with any certificate or none.

Run inside a namespace by the tests: on the third host it is a rogue (or a laptop) joining board B's hub
over the link; on board B with ``--endpoint tcp/127.0.0.1:PORT`` and no certificate it is a local probe
of what reached board B. Keys are given as suffixes under ``lanepilot/<vehicle>/``. Modes:

- ``put``: puts on every ``--topic`` for ``--seconds`` at ``--rate`` (a Steering at ``--value``, or ``--data``
  as bytes: one for all topics or one per topic), and holds a liveliness token on every ``--token``;
- ``query``: one query per ``--topic``; the replies are in the report;
- ``queryable``: answers queries on every ``--topic`` with ``--data`` for ``--seconds``;
- ``subscribe``: writes one JSON line per sample on ``--topic`` (and per liveliness token appearing on
  ``--token``), with its arrival time on the monotonic clock (and a bus message's frame id), to ``--out``
  until ``--seconds`` or SIGTERM.

The last two print ``{"ready": true}`` once declared. Every mode ends with one JSON line: whether it
connected, and what it did or got.
"""

from __future__ import annotations

import argparse
import json
import logging
import signal
import struct
import sys
import threading
import time
from collections.abc import Callable
from typing import Any

import zenoh

from lanepilot.base.codec import HEADER_SIZE, MAGIC
from lanepilot.base.messages import Steering
from lanepilot.base.protocol import value_to_position
from lanepilot.bus.session import remote_config_dict, to_zenoh
from lanepilot.bus.topics import KEY_ROOT, STEERING

WIDTH = 320
MATCH_WAIT_S = 2.0


def _text(payload: zenoh.ZBytes, limit: int | None = None) -> str:
    return payload.to_bytes()[:limit].decode(errors="replace")


def _steering(value: int) -> bytes:
    msg = Steering(width=WIDTH, height=240, roi_top=120, position=value_to_position(value, WIDTH), stop=False)
    msg.header.capture_ns = time.monotonic_ns()
    return msg.encode()


def put(session: zenoh.Session, args: argparse.Namespace, keys: list[str], tokens: list[str]) -> dict[str, Any]:
    held = [session.liveliness().declare_token(key) for key in tokens]
    pubs = {key: session.declare_publisher(key) for key in keys}
    deadline = time.monotonic() + MATCH_WAIT_S
    while time.monotonic() < deadline and not all(p.matching_status.matching for p in pubs.values()):
        time.sleep(0.02)
    matched = {key: bool(p.matching_status.matching) for key, p in pubs.items()}
    data = args.data if len(args.data) == len(keys) else args.data[:1] * len(keys)
    puts = 0
    deadline = time.monotonic() + args.seconds
    while time.monotonic() < deadline:
        for i, pub in enumerate(pubs.values()):
            pub.put(data[i].encode() if data else _steering(args.value))
            puts += 1
        time.sleep(1 / args.rate)
    for token in held:
        token.undeclare()
    return {"matched": matched, "puts": puts, "tokens": len(held)}


def query(session: zenoh.Session, args: argparse.Namespace, keys: list[str]) -> dict[str, Any]:
    replies = []
    for key in keys:
        for reply in session.get(key, target=zenoh.QueryTarget.ALL, consolidation=zenoh.ConsolidationMode.NONE,
                                 timeout=args.seconds):
            if reply.ok is not None:
                replies.append({"key": str(reply.ok.key_expr), "payload": _text(reply.ok.payload)})
    return {"replies": replies}


def queryable(session: zenoh.Session, args: argparse.Namespace, keys: list[str], stop: threading.Event) -> dict:
    answered = 0

    def answer(key: str) -> Callable[[zenoh.Query], None]:
        def on_query(q: zenoh.Query) -> None:
            nonlocal answered
            q.reply(key, "".join(args.data[:1]).encode())
            answered += 1

        return on_query

    decls = [session.declare_queryable(key, answer(key)) for key in keys]
    sys.stdout.write(json.dumps({"ready": True}) + "\n")
    sys.stdout.flush()
    stop.wait(args.seconds)
    for decl in decls:
        decl.undeclare()
    return {"answered": answered}


def subscribe(session: zenoh.Session, args: argparse.Namespace, keys: list[str], tokens: list[str],
              stop: threading.Event) -> dict[str, Any]:
    lock = threading.Lock()
    out = open(args.out, "a", buffering=1)  # noqa: SIM115 - closed below, after the subscribers
    seen = 0

    def write(record: dict[str, Any]) -> None:
        nonlocal seen
        with lock:
            out.write(json.dumps({**record, "t": time.monotonic()}) + "\n")
            seen += 1

    def on_sample(sample: zenoh.Sample) -> None:
        raw = sample.payload.to_bytes()
        frame = struct.unpack_from("<Q", raw, 4)[0] if raw[:2] == MAGIC and len(raw) >= HEADER_SIZE else None
        write({"kind": "sample", "key": str(sample.key_expr), "payload": raw[:400].decode(errors="replace"),
               "bytes": len(raw), "frame": frame})

    def on_token(sample: zenoh.Sample) -> None:
        if sample.kind == zenoh.SampleKind.PUT:
            write({"kind": "token", "key": str(sample.key_expr)})

    decls = [session.declare_subscriber(key, on_sample) for key in keys]
    decls += [session.liveliness().declare_subscriber(key, on_token, history=True) for key in tokens]
    sys.stdout.write(json.dumps({"ready": True}) + "\n")
    sys.stdout.flush()
    stop.wait(args.seconds)
    for decl in decls:
        decl.undeclare()
    out.close()
    return {"seen": seen}


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--endpoint", required=True)
    parser.add_argument("--vehicle", required=True)
    parser.add_argument("--ca", default="", help="CA to verify the hub by (none: a plain tcp/ endpoint)")
    parser.add_argument("--cert", default="")
    parser.add_argument("--key", dest="tls_key", default="")
    parser.add_argument("--mode", choices=("put", "query", "queryable", "subscribe"), default="put")
    parser.add_argument("--topic", action="append", default=[], metavar="SUFFIX",
                        help="a key under lanepilot/<vehicle>/ (repeatable; default: the steering topic)")
    parser.add_argument("--token", action="append", default=[], metavar="SUFFIX",
                        help="put: hold a liveliness token here; subscribe: watch tokens here (repeatable)")
    parser.add_argument("--data", action="append", default=[],
                        help="payload text (put, queryable): one for every --topic, or one per --topic in "
                             "order; put without it sends a Steering")
    parser.add_argument("--value", type=int, default=77, help="the steering value put without --data")
    parser.add_argument("--seconds", type=float, default=3.0)
    parser.add_argument("--rate", type=float, default=30.0, help="puts a second on each key")
    parser.add_argument("--out", help="subscribe: JSON lines file")
    args = parser.parse_args()
    logging.basicConfig(level=logging.WARNING)
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    prefix = f"{KEY_ROOT}/{args.vehicle}/"
    keys = [prefix + t for t in args.topic] or ([STEERING.key(args.vehicle)] if args.mode == "put" else [])
    tokens = [prefix + t for t in args.token]
    conf = remote_config_dict(args.endpoint, args.ca, args.cert, args.tls_key, timeout_ms=3000)
    try:
        session = zenoh.open(to_zenoh(conf))
    except zenoh.ZError as error:
        sys.stdout.write(json.dumps({"connected": False, "error": str(error).splitlines()[0]}) + "\n")
        return 0
    with session:
        if args.mode == "put":
            report = put(session, args, keys, tokens)
        elif args.mode == "query":
            report = query(session, args, keys)
        elif args.mode == "queryable":
            report = queryable(session, args, keys, stop)
        else:
            report = subscribe(session, args, keys, tokens, stop)
    sys.stdout.write(json.dumps({"connected": True, **report}) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
