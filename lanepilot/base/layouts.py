"""Field layouts the message types share, and the earlier versions of types that have grown.

A type only ever grows at the end, with a new version (``codec``), and recordings of every earlier
version must still read. Those old layouts live here, beside the field tuples they were built from,
so that ``messages`` says what each current type carries and this module what each used to.
``read_earlier`` turns an old payload into the current type, every added field at its default.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any, ClassVar, TypeVar

from lanepilot.base.codec import MAGIC, FieldSpec, Message, MessageSpec

__all__ = [
    "GEOMETRY",
    "LANES_BLOB_DOC",
    "LANES_FIELDS_V1",
    "LANES_FIELDS_V2",
    "STEERING_FIELDS_V1",
    "TRUTH",
    "LanesV1",
    "LanesV2",
    "SteeringV1",
    "bow_field",
    "lane_fields",
    "read_earlier",
]


def lane_fields(side: str) -> tuple[FieldSpec, ...]:
    return (
        FieldSpec(f"{side}_slope", "d", f"{side} lane: y = slope*x + intercept, image px, NaN if none"),
        FieldSpec(f"{side}_intercept", "d", f"{side} lane intercept, NaN if none"),
    )


def bow_field(side: str) -> FieldSpec:
    return FieldSpec(
        f"{side}_bow", "d",
        f"{side} lane's bend: px its x lies off the line (its chord from roi_top to the bottom row) midway "
        "between those rows, x = chord + 4*bow*s*(1-s) with s = (y - roi_top)/(height - 1 - roi_top); "
        "NaN for a straight lane",
    )


GEOMETRY = (
    FieldSpec("width", "H", "image width, px"),
    FieldSpec("height", "H", "image height, px"),
)
TRUTH = (
    FieldSpec("truth_center", "d", "true lane centre as a fraction of the width (synthetic sources), NaN if unknown"),
    FieldSpec("truth_row", "d", "row of truth_center as a fraction of the height, NaN if unknown"),
)
LANES_FIELDS_V1 = (
    GEOMETRY + (FieldSpec("roi_top", "H", "first row of the region of interest"),)
    + lane_fields("left") + lane_fields("right") + (
        FieldSpec("n_segments", "H", "raw Hough segments"),
        FieldSpec("n_left", "H", "segments classified left"),
        FieldSpec("n_right", "H", "segments classified right"),
    ) + TRUTH
)
LANES_FIELDS_V2 = LANES_FIELDS_V1 + (bow_field("left"), bow_field("right"))
LANES_BLOB_DOC = "int16 (N, 4) x1 y1 x2 y2 of the raw segments, possibly empty"
STEERING_FIELDS_V1 = (
    GEOMETRY + (FieldSpec("roi_top", "H", "row where the position is measured"),)
    + lane_fields("left") + lane_fields("right") + (
        FieldSpec("left_status", "B", "index into SIDE_STATUSES"),
        FieldSpec("right_status", "B", "index into SIDE_STATUSES"),
        FieldSpec("lane_width", "d", "recent lane width at roi_top, px, NaN if unknown"),
        FieldSpec("position_raw", "d", "midpoint of the two lanes at roi_top, px, NaN if none"),
        FieldSpec("position_paa", "d", "past accumulated average of the position, px"),
        FieldSpec("position_kalman", "d", "Kalman-filtered position, px"),
        FieldSpec("smoothing", "B", "index into SMOOTHINGS: which position drives"),
        FieldSpec("position", "d", "the driving position, px, NaN when stopped"),
        FieldSpec("stop", "?", "true: command the motors to stop"),
    ) + TRUTH
)


@dataclass
class _LanesBase(Message):
    width: int = 0
    height: int = 0
    roi_top: int = 0
    left_slope: float | None = None
    left_intercept: float | None = None
    right_slope: float | None = None
    right_intercept: float | None = None
    n_segments: int = 0
    n_left: int = 0
    n_right: int = 0
    truth_center: float | None = None
    truth_row: float | None = None


@dataclass
class LanesV1(_LanesBase):
    """The version 1 layout of ``Lanes`` (straight lanes only), kept to read old recordings."""

    SPEC: ClassVar[MessageSpec] = MessageSpec(3, "Lanes", 1, LANES_FIELDS_V1, blob="segments",
                                              blob_doc=LANES_BLOB_DOC)
    segments: bytes = b""


@dataclass
class LanesV2(_LanesBase):
    """The version 2 layout of ``Lanes`` (a pair of lanes that may bend), kept to read old recordings."""

    SPEC: ClassVar[MessageSpec] = MessageSpec(3, "Lanes", 2, LANES_FIELDS_V2, blob="segments",
                                              blob_doc=LANES_BLOB_DOC)
    left_bow: float | None = None
    right_bow: float | None = None
    segments: bytes = b""


@dataclass
class SteeringV1(Message):
    """The version 1 layout of ``Steering`` (a lane pair only), kept to read old recordings."""

    SPEC: ClassVar[MessageSpec] = MessageSpec(4, "Steering", 1, STEERING_FIELDS_V1)
    width: int = 0
    height: int = 0
    roi_top: int = 0
    left_slope: float | None = None
    left_intercept: float | None = None
    right_slope: float | None = None
    right_intercept: float | None = None
    left_status: int = 0
    right_status: int = 0
    lane_width: float | None = None
    position_raw: float | None = None
    position_paa: float | None = None
    position_kalman: float | None = None
    smoothing: int = 2
    position: float | None = None
    stop: bool = True
    truth_center: float | None = None
    truth_row: float | None = None


M = TypeVar("M", bound=Message)


def read_earlier(cls: type[M], payload: bytes | bytearray | memoryview, earlier: tuple[type[Message], ...]) -> M | None:
    """``payload`` as ``cls`` when it is one of the ``earlier`` layouts of that type, else None.

    Fields the old layout lacks keep their defaults (None: not known), which is what a reader of the
    current type sees from a producer that does not fill them either.
    """
    view = memoryview(payload)
    if len(view) <= 3 or view[0:2] != MAGIC or view[2] != cls.SPEC.type_id:
        return None
    old_cls = next((old for old in earlier if old.SPEC.version == view[3]), None)
    if old_cls is None:
        return None
    old = old_cls.decode(view)
    values: dict[str, Any] = {f.name: getattr(old, f.name) for f in fields(old) if f.name != "header"}
    result = cls(header=old.header, **values)
    result.validate()
    return result
