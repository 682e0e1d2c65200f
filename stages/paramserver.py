"""A stage's live parameters on the bus: read with a query, changed with a put, checked like the config.

Keys, under ``lanepilot/<vehicle>/params/<stage>``:

- the key itself is a queryable: it answers with the stage's section as JSON (values, types, choices);
- ``.../set`` takes a put ``{"id": ..., "values": {key: value}}``; the change is validated by the config
  loader itself (``config.build``: types, ``CHOICES``, the dataclass's range checks), so a value the
  TOML file could not hold is refused with the same words, and the stage keeps its old value;
- ``.../result`` carries the answer ``{"id", "ok", "reason" | "changed", "values"}``.

Changing is a put, not a query, because that is what the hub's access control lets the ``tuner``
certificate do (put on ``params/**``, never commands; the ``viewer`` may only read). A stage whose
loop must apply changes itself (serial: one thread owns the port) passes ``deferred=True`` and calls
``apply_pending`` in its loop.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import threading
import typing
from collections.abc import Callable
from typing import Any

import zenoh

from lanepilot.base.config import CHOICES, SECTIONS, AppConfig, ConfigError, build, type_name
from lanepilot.bus.node import StageNode
from lanepilot.bus.topics import KEY_ROOT
from lanepilot.bus.wiring import SECTION_OF_STAGE

log = logging.getLogger(__name__)



def params_key(vehicle: str, stage: str) -> str:
    return f"{KEY_ROOT}/{vehicle}/params/{stage}"


def validated(section: str, current: Any, updates: dict[str, Any], origin: str = "param set") -> Any:
    """``current`` with ``updates`` applied, through the config loader's checks; raises ConfigError."""
    layers = [(origin, {section: dataclasses.asdict(current)}), (origin, {section: updates})]
    return getattr(build(layers), section)


def _jsonable(value: Any) -> Any:
    return list(value) if isinstance(value, tuple) else value


def describe(section: str, current: Any) -> dict[str, Any]:
    """Values, type names and allowed choices of one section, as the ``param`` tool shows them."""
    hints = typing.get_type_hints(SECTIONS[section])
    return {
        "section": section,
        "values": {f.name: _jsonable(getattr(current, f.name)) for f in dataclasses.fields(current)},
        "types": {f.name: type_name(hints[f.name]) for f in dataclasses.fields(current)},
        "choices": {key: list(allowed) for (sec, key), allowed in CHOICES.items() if sec == section},
    }


class ParamServer:
    def __init__(self, node: StageNode, config: AppConfig, apply: Callable[[Any, Any], None], *,
                 deferred: bool = False, refuse: Callable[[Any], str | None] | None = None) -> None:
        self.stage = node.stage
        self.section = SECTION_OF_STAGE[node.stage]
        self.current = getattr(config, self.section)
        self._apply = apply
        self._refuse = refuse
        self._deferred = deferred
        self._pending: list[tuple[Any, Any]] = []
        self._lock = threading.Lock()
        key = self._key = params_key(node.vehicle, node.stage)
        session = node.session
        self._result = session.declare_publisher(f"{key}/result", congestion_control=zenoh.CongestionControl.BLOCK)
        self._decls: list[Any] = [
            session.declare_queryable(key, self._on_query),
            session.declare_subscriber(f"{key}/set", self._on_set),
            self._result,
        ]

    def _on_query(self, query: zenoh.Query) -> None:
        with self._lock:
            body = describe(self.section, self.current)
        body["stage"] = self.stage
        query.reply(self._key, json.dumps(body).encode())

    def _on_set(self, sample: zenoh.Sample) -> None:
        request_id = None
        try:
            request = json.loads(sample.payload.to_bytes())
            request_id = request.get("id")
            updates = request["values"]
            if not isinstance(updates, dict) or not updates:
                raise ConfigError("param set: expected {\"values\": {key: value, ...}}")
            with self._lock:
                new = validated(self.section, self.current, updates)
                reason = self._refuse(new) if self._refuse else None
                if reason:
                    raise ConfigError(f"param set: [{self.section}] {reason}")
                old, self.current = self.current, new
                if self._deferred:
                    self._pending.append((old, new))
                else:
                    self._apply(old, new)
            changed = {k: [_jsonable(getattr(old, k)), _jsonable(getattr(new, k))] for k in updates
                       if getattr(old, k) != getattr(new, k)}
            log.info("%s parameters changed: %s", self.section,
                     ", ".join(f"{k} {a!r} -> {b!r}" for k, (a, b) in changed.items()) or "nothing")
            answer: dict[str, Any] = {"ok": True, "changed": changed}
        except (ConfigError, ValueError, KeyError, TypeError) as error:
            log.warning("refused a parameter change: %s", error)
            answer = {"ok": False, "reason": str(error)}
        with self._lock:
            answer.update({"id": request_id, "stage": self.stage,
                           "values": describe(self.section, self.current)["values"]})
        self._result.put(json.dumps(answer).encode())

    def apply_pending(self) -> None:
        """Deferred mode: apply accepted changes from the stage's own loop."""
        if not self._pending:
            return
        with self._lock:
            pending, self._pending = self._pending, []
        for old, new in pending:
            self._apply(old, new)

    def close(self) -> None:
        for decl in self._decls:
            decl.undeclare()


def serve_params(node: StageNode, config: AppConfig, retune: Callable[[Any], None]) -> ParamServer:
    """The usual hook for a one-in, one-out stage: changes go straight to its step's ``retune``."""
    return ParamServer(node, config, lambda _old, new: retune(new))
