"""The bus's message types: what each topic carries, field by field, and the names its enums index.

Each type declares its wire layout in a ``SPEC`` and inherits encoding and decoding from
``codec.Message``; this module says what the fields mean and checks a decoded message is consistent
(``validate``), so adding or extending a type touches only this file (and ``layouts``, which keeps
the layouts a type had before, for old recordings) and never the codec.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

from lanepilot.base.codec import DecodeError, FieldSpec, Message, MessageSpec
from lanepilot.base.layouts import (
    GEOMETRY,
    LANES_BLOB_DOC,
    LANES_FIELDS_V2,
    STEERING_FIELDS_V1,
    TRUTH,
    LanesV1,
    LanesV2,
    SteeringV1,
    lane_fields,
    read_earlier,
)
from lanepilot.base.schema.lanes import LANE_MODELS

if TYPE_CHECKING:
    import numpy as np

_LanesV1 = LanesV1
"""The version 1 layout of ``Lanes`` under the name recordings' readers and tests know it by."""


def _blob_bytes(value: Any) -> bytes:
    """An array's or a buffer's bytes, in C order."""
    return value if isinstance(value, bytes) else memoryview(value).tobytes()


@dataclass
class Frame(Message):
    """A camera frame at the working size, as raw pixels."""

    SPEC: ClassVar[MessageSpec] = MessageSpec(
        1, "Frame", 1,
        GEOMETRY + (FieldSpec("channels", "B", "1 = gray, 3 = BGR"),) + TRUTH,
        blob="pixels", blob_doc="uint8 pixels, row-major, height*width*channels bytes",
    )
    width: int = 0
    height: int = 0
    channels: int = 3
    truth_center: float | None = None
    truth_row: float | None = None
    pixels: bytes = b""

    def validate(self) -> None:
        if self.channels not in (1, 3):
            raise DecodeError(f"Frame: channels {self.channels}")
        if len(self.pixels) != self.width * self.height * self.channels or self.width == 0:
            raise DecodeError(f"Frame: {len(self.pixels)} pixel bytes for {self.width}x{self.height}x{self.channels}")

    def image(self) -> np.ndarray:
        import numpy as np  # only the stages that read pixels load numpy (see codec._blob_view)

        shape = (self.height, self.width) if self.channels == 1 else (self.height, self.width, self.channels)
        return np.frombuffer(self.pixels, dtype=np.uint8).reshape(shape)


EDGES_RAW = 0
EDGES_PACKED = 1


@dataclass
class Edges(Message):
    """The masked Canny edge map. Raw bytes on one board; bit-packed (8x smaller) across a network."""

    SPEC: ClassVar[MessageSpec] = MessageSpec(
        2, "Edges", 1,
        GEOMETRY + (
            FieldSpec("roi_top", "H", "first row of the region of interest"),
            FieldSpec("encoding", "B", "0 = raw uint8 0/255, 1 = numpy.packbits of (pixel > 0)"),
        ) + TRUTH,
        blob="data", blob_doc="edge pixels in the given encoding",
    )
    width: int = 0
    height: int = 0
    roi_top: int = 0
    encoding: int = EDGES_RAW
    truth_center: float | None = None
    truth_row: float | None = None
    data: bytes = b""

    def validate(self) -> None:
        n = self.width * self.height
        expected = {EDGES_RAW: n, EDGES_PACKED: (n + 7) // 8}.get(self.encoding)
        if expected is None or len(self.data) != expected or n == 0:
            raise DecodeError(f"Edges: {len(self.data)} bytes, encoding {self.encoding}, {self.width}x{self.height}")

    @classmethod
    def pack(cls, edges: np.ndarray, encoding: int, **kwargs: Any) -> Edges:
        import numpy as np

        height, width = edges.shape
        data = edges if encoding == EDGES_RAW else np.packbits(edges > 0)
        return cls(width=width, height=height, encoding=encoding, data=_blob_bytes(data), **kwargs)

    def image(self) -> np.ndarray:
        import numpy as np

        if self.encoding == EDGES_RAW:
            return np.frombuffer(self.data, dtype=np.uint8).reshape(self.height, self.width)
        bits = np.unpackbits(np.frombuffer(self.data, dtype=np.uint8), count=self.width * self.height)
        return (bits * np.uint8(255)).reshape(self.height, self.width)


_CENTRE_LANES = (
    FieldSpec("model", "B", "index into LANE_MODELS: what hough looked for"),
    *lane_fields("centre"),
    FieldSpec("centre_bow", "d", "centre line's bend, as left_bow; NaN for a straight line"),
    FieldSpec("n_centre", "H", "votes (feature pixels, by depth) of the centre line"),
)


@dataclass
class Lanes(Message):
    """Hough's left and right lanes, with the raw segment counts (and segments, for viewers).

    Version 2 adds each lane's bow: a lane may be a second-order curve, carried as its chord between
    the ROI's top and bottom rows (the slope and intercept, so a reader that knows straight lines
    still has the right x at both rows, where tracking measures and steers) and how far its middle
    bows off that chord. Version 3 adds the lane model and the centre line (issue 17): with
    ``centre`` the one line the car follows, and no left or right lane; with ``centre+edge`` the
    road's centre line, which is also the left lane (the edge line being the right one). Versions 1
    and 2 (recordings) still decode, as the pair model with straight (v1) or bent (v2) lanes.
    """

    SPEC: ClassVar[MessageSpec] = MessageSpec(
        3, "Lanes", 3, LANES_FIELDS_V2 + _CENTRE_LANES, blob="segments", blob_doc=LANES_BLOB_DOC,
    )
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
    left_bow: float | None = None
    right_bow: float | None = None
    model: int = 0
    centre_slope: float | None = None
    centre_intercept: float | None = None
    centre_bow: float | None = None
    n_centre: int = 0
    segments: bytes = b""

    @classmethod
    def decode(cls, payload: bytes | bytearray | memoryview) -> Lanes:
        """Version 3, or a version 1 or 2 payload read as the pair model; any other version is a DecodeError."""
        return read_earlier(cls, payload, (LanesV1, LanesV2)) or super().decode(payload)

    def validate(self) -> None:
        if len(self.segments) % 8 or self.width == 0:
            raise DecodeError(f"Lanes: {len(self.segments)} segment bytes, width {self.width}")
        if self.model >= len(LANE_MODELS):
            raise DecodeError(f"Lanes: model {self.model}")


SMOOTHINGS: tuple[str, ...] = ("none", "paa", "kalman")
SIDE_STATUSES: tuple[str, ...] = ("lost", "measured", "predicted", "rejected", "inferred")


@dataclass
class Steering(Message):
    """Tracking's decision: the tracked lanes, all three smoothed positions, and which one drives.

    Version 2 adds the lane model and the tracked centre line (issue 17). With ``centre`` the
    positions are the line's x at ``roi_top`` less ``centre_offset`` (px), so that they meet the
    image centre when the line is where the car keeps it: the serial stage maps every model's
    position to the same 1..99 against the image centre. Version 1 payloads still decode, as pairs.
    """

    SPEC: ClassVar[MessageSpec] = MessageSpec(
        4, "Steering", 2,
        STEERING_FIELDS_V1 + (
            FieldSpec("model", "B", "index into LANE_MODELS: what was tracked"),
            *lane_fields("centre"),
            FieldSpec("centre_status", "B", "index into SIDE_STATUSES, of the centre line"),
            FieldSpec("centre_offset", "d", "px the centre line is kept right of the image centre; NaN unless centre"),
        ),
    )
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
    model: int = 0
    centre_slope: float | None = None
    centre_intercept: float | None = None
    centre_status: int = 0
    centre_offset: float | None = None

    @classmethod
    def decode(cls, payload: bytes | bytearray | memoryview) -> Steering:
        """Version 2, or a version 1 payload read as the pair model."""
        return read_earlier(cls, payload, (SteeringV1,)) or super().decode(payload)

    def validate(self) -> None:
        if self.smoothing >= len(SMOOTHINGS) or max(self.left_status, self.right_status,
                                                    self.centre_status) >= len(SIDE_STATUSES):
            raise DecodeError("Steering: enum out of range")
        if self.model >= len(LANE_MODELS):
            raise DecodeError(f"Steering: model {self.model}")
        if self.width == 0:
            raise DecodeError("Steering: width 0")


DECISION_REASONS: tuple[str, ...] = (
    "change", "keepalive", "unchanged", "stop", "stale", "disarmed", "estop", "port_down", "exit",
)


@dataclass
class SerialDecision(Message):
    """What the serial stage did with one frame: the value, and whether it went out on the wire."""

    SPEC: ClassVar[MessageSpec] = MessageSpec(
        5, "SerialDecision", 1,
        (
            FieldSpec("value", "B", "steering value 0..99 (0 = stop)"),
            FieldSpec("sent", "?", "true if bytes were written, false if suppressed"),
            FieldSpec("reason", "B", "index into DECISION_REASONS"),
            FieldSpec("armed", "?", "the stage was armed"),
            FieldSpec("write_ns", "q", "CLOCK_MONOTONIC ns when the write finished (or the decision)"),
        ) + TRUTH,
    )
    value: int = 0
    sent: bool = False
    reason: int = 0
    armed: bool = False
    write_ns: int = 0
    truth_center: float | None = None
    truth_row: float | None = None

    def validate(self) -> None:
        if self.value > 99 or self.reason >= len(DECISION_REASONS):
            raise DecodeError(f"SerialDecision: value {self.value}, reason {self.reason}")


CONTROL_COMMANDS: tuple[str, ...] = ("arm", "disarm", "estop")


@dataclass
class Control(Message):
    """An operator command to the serial stage: arm, disarm, or emergency stop (latched until armed)."""

    SPEC: ClassVar[MessageSpec] = MessageSpec(
        6, "Control", 1,
        (FieldSpec("command", "B", "index into CONTROL_COMMANDS"),),
        blob="origin", blob_doc="utf-8: who sent it (host, user, tool)",
    )
    command: int = 0
    origin: bytes = b""

    def validate(self) -> None:
        if self.command >= len(CONTROL_COMMANDS):
            raise DecodeError(f"Control: command {self.command}")


@dataclass
class Stats(Message):
    """A stage's once-a-second health report, as JSON (counters change more often than schemas)."""

    SPEC: ClassVar[MessageSpec] = MessageSpec(
        7, "Stats", 1, (), blob="json", blob_doc="utf-8 JSON object: stage, pid, fps, counters, drops",
    )
    json: bytes = b"{}"


@dataclass
class Telemetry(Message):
    """The firmware's status line (``LP STAT``), relayed by the serial stage: what the motors really do."""

    SPEC: ClassVar[MessageSpec] = MessageSpec(
        8, "Telemetry", 1,
        (
            FieldSpec("left_pwm", "h", "left motor PWM the firmware drives"),
            FieldSpec("right_pwm", "h", "right motor PWM"),
            FieldSpec("last_value", "B", "last steering value the firmware accepted"),
            FieldSpec("crc_errors", "I", "frames rejected for a bad CRC"),
            FieldSpec("discards", "I", "partial or malformed frames discarded"),
            FieldSpec("lost", "I", "frames missed, from sequence gaps"),
            FieldSpec("watchdog", "?", "true while the watchdog holds the motors stopped"),
            FieldSpec("receive_ns", "q", "CLOCK_MONOTONIC ns when the Pi read the line"),
        ),
    )
    left_pwm: int = 0
    right_pwm: int = 0
    last_value: int = 0
    crc_errors: int = 0
    discards: int = 0
    lost: int = 0
    watchdog: bool = False
    receive_ns: int = 0


@dataclass
class ViewFrame(Message):
    """The web view's picture of one frame: the camera frame with its overlays and the edge map, as JPEGs.

    Rendered on the car only while someone watches (the renderer's publisher has matching subscribers),
    so a viewer on another machine receives some 20 KB a frame instead of the raw pixels.
    """

    SPEC: ClassVar[MessageSpec] = MessageSpec(
        9, "ViewFrame", 1,
        GEOMETRY + (FieldSpec("camera_bytes", "I", "length of the camera JPEG at the start of the blob"),),
        blob="jpeg", blob_doc="the camera JPEG (overlays drawn), then the edge map JPEG",
    )
    width: int = 0
    height: int = 0
    camera_bytes: int = 0
    jpeg: bytes = b""

    def validate(self) -> None:
        if self.camera_bytes > len(self.jpeg):
            raise DecodeError(f"ViewFrame: camera_bytes {self.camera_bytes} of {len(self.jpeg)}")


EARLIER_LAYOUTS: dict[tuple[int, int], MessageSpec] = {
    (old.SPEC.type_id, old.SPEC.version): old.SPEC for old in (LanesV1, LanesV2, SteeringV1)}
"""(type id, version) -> the layout of an earlier version a type still decodes, for reading recordings."""

MESSAGE_TYPES: tuple[type[Message], ...] = (Frame, Edges, Lanes, Steering, SerialDecision, Control, Stats, Telemetry,
                                            ViewFrame)


def schemas() -> list[dict[str, Any]]:
    """Every message layout, for recorders and docs."""
    return [m.SPEC.describe() for m in MESSAGE_TYPES]

