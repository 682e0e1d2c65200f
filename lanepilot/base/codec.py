"""The bus's binary codec: the message header and the versioned layout every message type declares.

Kept apart from the message types (``messages.py``) because every type's bytes go through it: the
header and the rules of a layout (little-endian struct fields, NaN for a missing float, one trailing
blob) are the same for all, and recordings, replay references and the other board rely on them not
changing, while types are added and extended around them. ``STAGES`` is here because the header holds
one stamp per stage.

Every message is a fixed little-endian header, a fixed block of typed fields, and an optional trailing
blob (pixels, segments, text). The layout of each type is declared once, in its ``SPEC``, so the codec,
the recorder schema and the docs all read the same table. Fields are only ever added at the end with a
new schema version; a field is never reused.

A payload that does not decode (wrong magic, type, version or length) raises ``DecodeError``; the bus
layer counts and drops it, so a stage never crashes on garbage.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass, field
from typing import Any, ClassVar, TypeVar

MAGIC = b"LP"
SCHEMA_VERSION = 1

STAGES: tuple[str, ...] = ("capture", "preprocess", "hough", "tracking", "serial")
"""Pipeline order; a message carries one publish stamp per stage it has passed through."""

_HEADER = struct.Struct("<2sBBQqq" + "q" * len(STAGES))
HEADER_SIZE = _HEADER.size


class DecodeError(ValueError):
    """A payload that is not a valid message of the expected type and version."""


@dataclass(frozen=True)
class FieldSpec:
    name: str
    fmt: str
    doc: str


@dataclass(frozen=True)
class MessageSpec:
    """The wire layout of one message type: the one place it is described."""

    type_id: int
    name: str
    version: int
    fields: tuple[FieldSpec, ...]
    blob: str | None = None
    blob_doc: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "_struct", struct.Struct("<" + "".join(f.fmt for f in self.fields)))

    @property
    def body(self) -> struct.Struct:
        return self._struct  # type: ignore[attr-defined]

    def describe(self) -> dict[str, Any]:
        """A self-describing schema a recorder can store next to the data."""
        return {
            "name": self.name,
            "type_id": self.type_id,
            "version": self.version,
            "encoding": "lanepilot-struct-v1 little-endian",
            "header": [
                ("magic", "2s", "b'LP'"),
                ("type_id", "B", "message type"),
                ("version", "B", "schema version"),
                ("frame_id", "Q", "id given by capture, carried down the pipeline"),
                ("capture_ns", "q", "CLOCK_MONOTONIC ns when capture read the frame"),
                ("publish_ns", "q", "CLOCK_MONOTONIC ns when this message was published"),
            ]
            + [(f"stamp_{s}", "q", f"publish ns at the {s} stage, 0 if not passed") for s in STAGES],
            "fields": [(f.name, f.fmt, f.doc) for f in self.fields],
            "blob": {"name": self.blob, "doc": self.blob_doc} if self.blob else None,
        }


@dataclass
class Header:
    frame_id: int = 0
    capture_ns: int = 0
    publish_ns: int = 0
    stamps: list[int] = field(default_factory=lambda: [0] * len(STAGES))

    def derive(self) -> Header:
        """A copy for the next stage's message: same frame and capture time, stamps carried on."""
        return Header(self.frame_id, self.capture_ns, 0, list(self.stamps))

    def stamp(self, stage: str | None, now_ns: int) -> None:
        """Mark publication by ``stage`` (the bus does this on put; the in-process runner by hand)."""
        self.publish_ns = now_ns
        if stage in STAGES:
            self.stamps[STAGES.index(stage)] = now_ns


M = TypeVar("M", bound="Message")


@dataclass
class Message:
    """Base of every bus message. Subclasses declare ``SPEC`` and matching dataclass fields."""

    SPEC: ClassVar[MessageSpec]
    header: Header = field(default_factory=Header)

    def encode(self) -> bytes:
        spec = self.SPEC
        h = self.header
        head = _HEADER.pack(MAGIC, spec.type_id, spec.version, h.frame_id, h.capture_ns, h.publish_ns,
                            *h.stamps)
        values = [_to_wire(getattr(self, f.name), f.fmt) for f in spec.fields]
        body = spec.body.pack(*values)
        if spec.blob is None:
            return head + body
        return b"".join((head, body, _blob_view(getattr(self, spec.blob))))

    @classmethod
    def decode(cls: type[M], payload: bytes | bytearray | memoryview) -> M:
        spec = cls.SPEC
        view = memoryview(payload)
        fixed = HEADER_SIZE + spec.body.size
        if len(view) < fixed:
            raise DecodeError(f"{spec.name}: {len(view)} bytes, expected at least {fixed}")
        magic, type_id, version, frame_id, capture_ns, publish_ns, *stamps = _HEADER.unpack_from(view)
        if magic != MAGIC:
            raise DecodeError(f"{spec.name}: bad magic {bytes(magic)!r}")
        if type_id != spec.type_id:
            raise DecodeError(f"{spec.name}: type id {type_id}, expected {spec.type_id}")
        if version != spec.version:
            raise DecodeError(f"{spec.name}: schema version {version}, expected {spec.version}")
        if spec.blob is None and len(view) != fixed:
            raise DecodeError(f"{spec.name}: {len(view)} bytes, expected {fixed}")
        values = spec.body.unpack_from(view, HEADER_SIZE)
        kwargs: dict[str, Any] = {f.name: _from_wire(v, f.fmt) for f, v in zip(spec.fields, values, strict=True)}
        if spec.blob is not None:
            kwargs[spec.blob] = bytes(view[fixed:])
        msg = cls(header=Header(frame_id, capture_ns, publish_ns, list(stamps)), **kwargs)
        msg.validate()
        return msg

    def validate(self) -> None:
        """Type-specific consistency checks after decoding; raise DecodeError."""


def _to_wire(value: Any, fmt: str) -> Any:
    if fmt == "d":
        return math.nan if value is None else float(value)
    if fmt == "?":
        return bool(value)
    return int(value)


def _from_wire(value: Any, fmt: str) -> Any:
    if fmt == "d":
        return None if math.isnan(value) else value
    return value


def _blob_view(value: Any) -> bytes | bytearray | memoryview:
    """The blob's bytes without a copy: an array (a frame's pixels) is joined into the payload straight
    from its own memory (its buffer) instead of through ``tobytes()``, which would copy 230 KB a frame
    once more. Read through the buffer protocol, so the codec needs no numpy: the hub, the serial stage
    and the launcher, which carry no arrays, never import it (about 14 MB of memory a process)."""
    if isinstance(value, bytes | bytearray | memoryview):
        return value
    view = memoryview(value)
    if view.nbytes == 0:
        return b""
    try:
        return view.cast("B")
    except TypeError:  # not C-contiguous, or a format cast cannot read: copy it in C order
        return view.tobytes()
