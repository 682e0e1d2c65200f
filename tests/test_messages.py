"""Codec round trips and rejection of malformed payloads."""

from __future__ import annotations

import numpy as np
import pytest

from lanepilot.base.codec import HEADER_SIZE, DecodeError, Header
from lanepilot.base.messages import (
    EDGES_PACKED,
    EDGES_RAW,
    MESSAGE_TYPES,
    Control,
    Edges,
    Frame,
    Lanes,
    SerialDecision,
    Steering,
    schemas,
)


def test_frame_round_trip_keeps_pixels_and_header() -> None:
    image = np.random.default_rng(1).integers(0, 255, (240, 320, 3), dtype=np.uint8)
    msg = Frame(header=Header(frame_id=7, capture_ns=123), width=320, height=240, channels=3,
                truth_center=0.4, truth_row=0.5, pixels=image)
    msg.header.stamps[0] = 99
    back = Frame.decode(msg.encode())
    assert back.header.frame_id == 7 and back.header.capture_ns == 123 and back.header.stamps[0] == 99
    assert back.truth_center == pytest.approx(0.4)
    np.testing.assert_array_equal(back.image(), image)


@pytest.mark.parametrize("encoding", [EDGES_RAW, EDGES_PACKED])
def test_edges_round_trip_in_both_encodings(encoding: int) -> None:
    edges = np.zeros((240, 320), np.uint8)
    edges[200, 10:300] = 255
    msg = Edges.pack(edges, encoding, roi_top=120)
    payload = msg.encode()
    back = Edges.decode(payload)
    np.testing.assert_array_equal(back.image(), edges)
    if encoding == EDGES_PACKED:
        assert len(payload) < HEADER_SIZE + 100 + 320 * 240 // 8


def test_a_frame_without_any_hough_segment_still_encodes() -> None:
    """An empty (0, 4) array has a zero in its shape; a frame with no line in view must still be sent."""
    for segments in (np.zeros((0, 4), np.int16), np.array([[1, 2, 3, 4]], np.int16)):
        msg = Lanes(width=320, height=240, n_segments=len(segments), segments=segments)
        back = Lanes.decode(msg.encode())
        assert back.n_segments == len(segments)
        np.testing.assert_array_equal(np.frombuffer(back.segments, np.int16).reshape(-1, 4), segments)


def test_none_fields_survive_as_none() -> None:
    msg = Steering(width=320, height=240, position=None, position_raw=12.5, stop=True)
    back = Steering.decode(msg.encode())
    assert back.position is None and back.position_raw == 12.5 and back.stop is True
    assert back.left_slope is None


@pytest.mark.parametrize("cls", MESSAGE_TYPES)
def test_garbage_and_truncation_raise_decode_error(cls) -> None:  # type: ignore[no-untyped-def]
    for payload in (b"", b"garbage", bytes(200), b"LP" + bytes(300)):
        with pytest.raises(DecodeError):
            cls.decode(payload)


def test_wrong_type_and_version_are_rejected() -> None:
    payload = bytearray(SerialDecision(value=50).encode())
    with pytest.raises(DecodeError, match="type id"):
        Control.decode(bytes(payload))
    payload[3] = 9
    with pytest.raises(DecodeError, match="version"):
        SerialDecision.decode(bytes(payload))


def test_out_of_range_values_are_rejected() -> None:
    with pytest.raises(DecodeError):
        SerialDecision.decode(SerialDecision(value=100).encode())
    frame = Frame(width=4, height=4, channels=3, pixels=bytes(47))
    with pytest.raises(DecodeError):
        Frame.decode(frame.encode())


def test_every_type_has_a_distinct_described_schema() -> None:
    described = schemas()
    assert len({s["type_id"] for s in described}) == len(MESSAGE_TYPES)
    for schema in described:
        assert schema["header"][0][0] == "magic" and schema["version"] >= 1
