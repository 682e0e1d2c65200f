"""``lanepilot param get|set|list``: a running car's parameters over Zenoh, and ``--save`` to its TOML.

Each stage serves its own config section (see ``paramserver``): preprocess, hough, tracking, and the
serial stage's ``pid``, which it forwards to the firmware as config frames. ``set`` waits for the
stage's answer: the change with the old and new values, or the refusal with the config loader's reason
(exit 2). ``--save`` then writes the accepted values into the TOML file, editing only those lines so
comments and layout stay.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import threading
import time
import tomllib
import uuid
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import zenoh

from lanepilot.base.config import SECTIONS, ConfigError, parse_override
from lanepilot.bus.wiring import STAGE_OF_SECTION
from lanepilot.stages.paramserver import params_key
from lanepilot.tools.toolbus import add_remote_flags, open_tool_session

ANSWER_TIMEOUT_S = 5.0
QUERY_RETRY_S = 0.05


def toml_value(value: Any) -> str:
    if value is None:
        return "(unset)"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, list | tuple):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    return json.dumps(value)


def toml_set(text: str, section: str, key: str, value: Any) -> str:
    """``text`` with ``[section] key = value`` set (None removes the key), keeping every other line."""
    lines = text.splitlines()
    header = re.compile(rf"^\s*\[\s*{re.escape(section)}\s*\]\s*(#.*)?$")
    start = next((i for i, line in enumerate(lines) if header.match(line)), None)
    entry = f"{key} = {toml_value(value)}"
    if start is None:
        if value is None:
            return text
        return text.rstrip("\n") + f"\n\n[{section}]\n{entry}\n"
    end = next((i for i in range(start + 1, len(lines)) if lines[i].lstrip().startswith("[")), len(lines))
    pattern = re.compile(rf"^(\s*{re.escape(key)}\s*=\s*)(.*?)(\s+#.*)?$")
    for i in range(start + 1, end):
        match = pattern.match(lines[i])
        if match:
            if value is None:
                del lines[i]
            else:
                lines[i] = f"{match.group(1)}{toml_value(value)}{match.group(3) or ''}"
                if _read(lines).get(section, {}).get(key) != _normal(value):
                    lines[i] = entry
            return "\n".join(lines) + "\n"
    if value is None:
        return text
    last = max((i for i in range(start, end) if lines[i].strip()), default=start)
    lines.insert(last + 1, entry)
    return "\n".join(lines) + "\n"


def _read(lines: list[str]) -> dict[str, Any]:
    try:
        return tomllib.loads("\n".join(lines))
    except tomllib.TOMLDecodeError:
        return {}


def _normal(value: Any) -> Any:
    return list(value) if isinstance(value, tuple) else value


def save(path: Path, changes: dict[str, dict[str, Any]]) -> None:
    text = path.read_text() if path.exists() else ""
    for section, values in changes.items():
        for key, value in values.items():
            text = toml_set(text, section, key, value)
    path.write_text(text)


def query_sections(session: zenoh.Session, vehicle: str, stage: str = "*",
                   wanted: Sequence[str] = ()) -> dict[str, dict[str, Any]]:
    """section -> the serving stage's description, from every stage that answers.

    Asked again until every ``wanted`` section has answered or the answer timeout passes: a session
    just opened may not yet know every stage's queryable, and a query it routes nowhere ends at once.
    """
    out: dict[str, dict[str, Any]] = {}
    deadline = time.monotonic() + ANSWER_TIMEOUT_S
    while True:
        for reply in session.get(params_key(vehicle, stage), target=zenoh.QueryTarget.ALL,
                                 consolidation=zenoh.ConsolidationMode.NONE,
                                 timeout=max(0.1, deadline - time.monotonic())):
            if reply.ok is not None:
                body = json.loads(reply.ok.payload.to_bytes())
                out[body["section"]] = body
        if all(w in out for w in wanted) or time.monotonic() + QUERY_RETRY_S >= deadline:
            return out
        time.sleep(QUERY_RETRY_S)


def set_values(session: zenoh.Session, vehicle: str, section: str, values: dict[str, Any]) -> dict[str, Any]:
    """Put a change to the stage serving ``section`` and wait for its answer."""
    stage = STAGE_OF_SECTION[section]
    key = params_key(vehicle, stage)
    request_id = uuid.uuid4().hex
    answer: dict[str, Any] = {}
    done = threading.Event()

    def on_result(sample: zenoh.Sample) -> None:
        body = json.loads(sample.payload.to_bytes())
        if body.get("id") == request_id:
            answer.update(body)
            done.set()

    sub = session.declare_subscriber(f"{key}/result", on_result)
    try:
        pub = session.declare_publisher(f"{key}/set", congestion_control=zenoh.CongestionControl.BLOCK)
        deadline = time.monotonic() + ANSWER_TIMEOUT_S
        while not pub.matching_status.matching and time.monotonic() < deadline:
            time.sleep(0.02)
        if not pub.matching_status.matching:
            raise RuntimeError(f"no running {stage} stage found for vehicle {vehicle!r}")
        pub.put(json.dumps({"id": request_id, "values": values}).encode())
        if not done.wait(max(0.0, deadline - time.monotonic()) + 1.0):
            raise RuntimeError(f"the {stage} stage did not answer")
        pub.undeclare()
    finally:
        sub.undeclare()
    return answer


def _dotted(name: str) -> tuple[str, str]:
    section, _, key = name.partition(".")
    if section not in STAGE_OF_SECTION:
        raise ConfigError(f"{name}: live parameters are in {', '.join(STAGE_OF_SECTION)}; "
                          f"{section!r} needs a restart (see lanepilot config)")
    return section, key


def _describe_lines(body: dict[str, Any]) -> list[str]:
    section = body["section"]
    lines = []
    for key, value in body["values"].items():
        extra = f", one of {body['choices'][key]}" if key in body["choices"] else ""
        lines.append(f"{section}.{key} = {toml_value(value)}  # {body['types'][key]}{extra}; served by {body['stage']}")
    return lines


def cmd_param(args: argparse.Namespace) -> int:
    from lanepilot.base.options import config_from_args

    config = config_from_args(args)
    role = "viewer" if args.action in ("get", "list") else "tuner"
    with open_tool_session(args, config, default_role=role) as session:
        if args.action == "list":
            wanted = args.names or list(STAGE_OF_SECTION)
            sections = query_sections(session, config.vehicle, wanted=wanted)
            missing = [s for s in wanted if s not in sections]
            for section in wanted:
                if section in sections:
                    sys.stdout.write("\n".join(_describe_lines(sections[section])) + "\n")
            if missing:
                raise RuntimeError(f"no answer for {', '.join(missing)} (is that stage running?)")
            return 0
        if args.action == "get":
            for name in args.names:
                section, key = _dotted(name)
                body = query_sections(session, config.vehicle, STAGE_OF_SECTION[section], [section]).get(section)
                if body is None:
                    raise RuntimeError(f"no running {STAGE_OF_SECTION[section]} stage answered")
                if key not in body["values"]:
                    raise ConfigError(f"[{section}] unknown key {key!r}; valid keys: {', '.join(body['values'])}")
                value = body["values"][key]
                sys.stdout.write(f"{name} = {toml_value(value)}\n")
            return 0
        changes: dict[str, dict[str, Any]] = {}
        for text in args.names:
            section, key, value = parse_override(text)
            _dotted(f"{section}.{key}")
            changes.setdefault(section, {})[key] = value
        accepted: dict[str, dict[str, Any]] = {}
        for section, values in changes.items():
            answer = set_values(session, config.vehicle, section, values)
            if not answer.get("ok"):
                raise ConfigError(f"{STAGE_OF_SECTION[section]} refused: {answer.get('reason')}")
            for key, (old, new) in answer["changed"].items():
                sys.stdout.write(f"{section}.{key} = {toml_value(new)}  (was {toml_value(old)})\n")
            accepted[section] = {k: answer["values"][k] for k in values}
    if args.save is not None:
        target = args.save if args.save != Path("") else args.config
        if target is None:
            raise ConfigError("--save needs a file: --save FILE, or --config FILE to save into")
        save(target, accepted)
        sys.stdout.write(f"saved to {target}\n")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    from lanepilot.base.options import add_config_flags

    param = sub.add_parser("param", help="get, set or list a running stage's parameters (live, checked)")
    param.add_argument("action", choices=("get", "set", "list"))
    live = ", ".join(s for s in SECTIONS if s in STAGE_OF_SECTION)
    param.add_argument("names", nargs="*", metavar="SECTION.KEY[=VALUE]",
                       help=f"e.g. hough.threshold=40; sections: {live}")
    param.add_argument("--save", type=Path, nargs="?", const=Path(""), metavar="FILE",
                       help="set: also write the accepted values into this TOML (default: the --config file)")
    add_config_flags(param)
    add_remote_flags(param)
    param.set_defaults(func=cmd_param)
