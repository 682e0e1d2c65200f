"""The MCAP layout of a lanepilot recording, shared by the recorder, replay and the comparison.

Why ROS 1 message encoding: Foxglove (and the ``mcap`` tools) decode ``ros1msg`` schemas natively and
without a ROS install, and ROS 1 serialisation is exactly our wire format: little-endian, packed, no
padding, fixed arrays without a length. So each channel's schema is generated from
``MessageSpec.describe()`` and every field of every message is plottable in Foxglove, while the data
stays the bytes that were on the bus. The one difference is the trailing blob: ROS 1 puts a uint32
length before a variable array (or string), so the recorder inserts those 4 bytes and replay removes
them. Protobuf or CDR would need a real re-encoding per message; a JSON channel would triple the size
of frames. Text blobs (Stats JSON, Control origin) are declared ``string`` so they read as text.

One channel per key expression (``lanepilot/<vehicle>/camera/frame``); ``stats/*`` gives one channel
per stage. The metadata record ``lanepilot`` holds the recording run's effective config as JSON, so a
comparison re-runs the stages with the parameters the recording was made with.
"""

from __future__ import annotations

import json
import struct
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mcap.reader import make_reader

from lanepilot.base.codec import HEADER_SIZE, Message, MessageSpec
from lanepilot.base.messages import EARLIER_LAYOUTS, MESSAGE_TYPES
from lanepilot.bus.topics import KEY_ROOT, TOPICS, Topic

MESSAGE_ENCODING = "ros1"
SCHEMA_ENCODING = "ros1msg"
METADATA_NAME = "lanepilot"
PROFILE = "lanepilot"

_ROS1_TYPES = {
    "B": "uint8", "b": "int8", "H": "uint16", "h": "int16", "I": "uint32", "i": "int32",
    "Q": "uint64", "q": "int64", "d": "float64", "f": "float32", "?": "bool", "2s": "uint8[2]",
}
_LENGTH = struct.Struct("<I")


def schema_name(spec: MessageSpec) -> str:
    return f"lanepilot/{spec.name}"


def _is_text(spec: MessageSpec) -> bool:
    return spec.blob_doc.startswith("utf-8")


def ros1_schema(spec: MessageSpec) -> str:
    """The ``ros1msg`` text of one message type, with the field docs as comments."""
    described = spec.describe()
    lines = [f"# {spec.name} v{spec.version}, lanepilot wire layout (see bus/messages.py)"]
    for name, fmt, doc in [*described["header"], *described["fields"]]:
        lines.append(f"{_ROS1_TYPES[fmt]} {name}  # {doc}")
    if spec.blob:
        lines.append(f"{'string' if _is_text(spec) else 'uint8[]'} {spec.blob}  # {spec.blob_doc}")
    return "\n".join(lines) + "\n"


IMAGE_SCHEMA_NAME = "sensor_msgs/CompressedImage"
IMAGE_SCHEMA = """std_msgs/Header header
string format
uint8[] data
================================================================================
MSG: std_msgs/Header
uint32 seq
time stamp
string frame_id
"""
"""ROS 1's compressed image, which Foxglove's Image panel shows (our Frame schema it can only tabulate)."""
IMAGE_SUFFIX = "/jpeg"


def image_record(seq: int, stamp_ns: int, frame_id: str, jpeg: bytes) -> bytes:
    """A ``sensor_msgs/CompressedImage`` in ROS 1 serialisation."""
    name = frame_id.encode()
    return b"".join((struct.pack("<III", seq & 0xFFFFFFFF, stamp_ns // 1_000_000_000, stamp_ns % 1_000_000_000),
                     _LENGTH.pack(len(name)), name, _LENGTH.pack(4), b"jpeg", _LENGTH.pack(len(jpeg)), jpeg))


def fixed_size(spec: MessageSpec) -> int:
    return HEADER_SIZE + spec.body.size


def to_record(spec: MessageSpec, wire: bytes) -> bytes:
    """Bus bytes -> ROS 1 bytes: the blob gets its uint32 length."""
    if spec.blob is None:
        return wire
    fixed = fixed_size(spec)
    return b"".join((wire[:fixed], _LENGTH.pack(len(wire) - fixed), wire[fixed:]))


def from_record(spec: MessageSpec, data: bytes) -> bytes:
    """ROS 1 bytes -> the bus bytes they were recorded from (in the layout of the version recorded)."""
    if spec.blob is None:
        return data
    if len(data) > 3 and data[3] != spec.version:
        spec = EARLIER_LAYOUTS.get((spec.type_id, data[3]), spec)
    fixed = fixed_size(spec)
    return data[:fixed] + data[fixed + _LENGTH.size:]


def looks_valid(spec: MessageSpec, wire: bytes) -> bool:
    """A cheap check that a payload is of this type (magic, type id, length) without decoding it."""
    fixed = fixed_size(spec)
    ok_len = len(wire) >= fixed if spec.blob else len(wire) == fixed
    return ok_len and wire[:2] == b"LP" and wire[2] == spec.type_id and wire[3] == spec.version


def topic_for_key(key: str) -> tuple[str, Topic] | None:
    """(vehicle, topic) for a bus key such as ``lanepilot/car/stats/hough``; None if not in the table."""
    parts = key.split("/")
    if len(parts) < 3 or parts[0] != KEY_ROOT:
        return None
    vehicle, suffix = parts[1], "/".join(parts[2:])
    for topic in TOPICS.values():
        pattern = topic.suffix.split("/")
        got = suffix.split("/")
        if len(pattern) == len(got) and all(p in ("*", g) for p, g in zip(pattern, got, strict=True)):
            return vehicle, topic
    return None


def message_type(name: str) -> type[Message]:
    for cls in MESSAGE_TYPES:
        if schema_name(cls.SPEC) == name or cls.SPEC.name == name:
            return cls
    raise KeyError(name)


@dataclass(frozen=True)
class Recorded:
    """One message of a recording: its key, table topic, bus bytes, receive time and file order."""

    key: str
    vehicle: str
    topic: Topic
    wire: bytes
    log_time_ns: int
    index: int

    def decode(self) -> Message:
        return self.topic.message.decode(self.wire)


def read_metadata(paths: list[Path]) -> dict[str, Any]:
    """The recording run's metadata (config, source, vehicle) from the first file that has it."""
    for path in paths:
        with path.open("rb") as f:
            for record in make_reader(f).iter_metadata():
                if record.name == METADATA_NAME:
                    data = dict(record.metadata)
                    if "config" in data:
                        data["config"] = json.loads(data["config"])
                    return data
    return {}


def read_messages(paths: list[Path]) -> Iterator[Recorded]:
    """Every lanepilot message of the files, in log-time order, as the bytes that were on the bus.

    Split parts are read in the order given; messages of unknown keys or schemas are skipped.
    """
    index = 0
    for path in paths:
        with path.open("rb") as f:
            for schema, channel, message in make_reader(f).iter_messages(log_time_order=True):
                found = topic_for_key(channel.topic)
                if found is None or schema is None or schema.encoding != SCHEMA_ENCODING:
                    continue
                vehicle, topic = found
                spec = topic.message.SPEC
                if schema.name != schema_name(spec):
                    continue
                yield Recorded(channel.topic, vehicle, topic, from_record(spec, message.data), message.log_time,
                               index)
                index += 1
