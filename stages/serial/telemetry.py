"""Parsing the firmware's ``LP STAT`` telemetry line (firmware/PROTOCOL.md) into a bus message.

Unknown fields are ignored so the firmware can add some; a line missing a known field or holding a
non-number is rejected (None), never guessed.
"""

from __future__ import annotations

from lanepilot.base.messages import Telemetry

PREFIX = b"LP STAT"
_FIELDS = {"l": "left_pwm", "r": "right_pwm", "v": "last_value", "crc": "crc_errors", "bad": "discards",
           "lost": "lost", "wd": "watchdog"}


def parse_stat(line: bytes, receive_ns: int) -> Telemetry | None:
    if not line.startswith(PREFIX):
        return None
    values: dict[str, int] = {}
    for item in line[len(PREFIX):].split():
        key, sep, raw = item.partition(b"=")
        name = _FIELDS.get(key.decode(errors="replace"))
        if not sep or name is None:
            continue
        try:
            values[name] = int(raw)
        except ValueError:
            return None
    if set(values) != set(_FIELDS.values()):
        return None
    if not (0 <= values["last_value"] <= 99 and min(values["crc_errors"], values["discards"], values["lost"]) >= 0):
        return None
    return Telemetry(receive_ns=receive_ns, watchdog=bool(values.pop("watchdog")), **values)
