"""The Pi-side encoder and the firmware-rule decoder of firmware/PROTOCOL.md."""

from __future__ import annotations

import random

import pytest

from lanepilot.base.protocol import (
    Decoder,
    Encoder,
    crc16,
    encode_config,
    encode_framed,
    encode_paper,
    position_to_value,
)


@pytest.mark.parametrize(("x", "value"), [(0, 1), (160, 50), (320, 99), (-40, 1), (999, 99), (1.6, 1), (1.7, 2)])
def test_value_mapping_boundaries(x: float, value: int) -> None:
    assert position_to_value(x, 320) == value


def test_mapping_scales_with_width() -> None:
    assert position_to_value(320, 640) == 50
    assert position_to_value(640, 640) == 99


def test_crc_is_ccitt_false() -> None:
    assert crc16(b"123456789") == 0x29B1


def test_paper_format_is_two_digits_and_terminator() -> None:
    assert encode_paper(50) == b"50\n"
    assert encode_paper(0) == b"00\n"
    assert encode_paper(7) == b"07\n"
    with pytest.raises(ValueError):
        encode_paper(100)


def test_framed_layout() -> None:
    frame = encode_framed(50, 7)
    assert frame[:1] == b"$" and frame[-1:] == b"\n" and len(frame) == 10
    assert frame[1:5] == b"0750"
    assert int(frame[5:9], 16) == crc16(b"0750")


@pytest.mark.parametrize("protocol", ["paper", "framed"])
def test_decoder_reads_what_the_encoder_writes(protocol: str) -> None:
    enc = Encoder(protocol)
    stream = b"".join(enc.encode(v) for v in (0, 1, 50, 99, 42))
    assert Decoder(protocol).feed(stream) == [0, 1, 50, 99, 42]


def test_framed_sequence_wraps() -> None:
    enc = Encoder("framed")
    frames = [enc.encode(50) for _ in range(257)]
    assert frames[0][1:3] == b"00" and frames[255][1:3] == b"FF" and frames[256][1:3] == b"00"


def test_framed_decoder_rejects_bad_crc_and_half_frames() -> None:
    dec = Decoder("framed")
    good = encode_framed(30, 1)
    bad = good[:5] + (b"0000" if good[5:9] != b"0000" else b"1111") + b"\n"
    assert dec.feed(bad) == []
    assert dec.stats.bad_crc == 1
    assert dec.feed(good[:6]) == []
    assert dec.feed(encode_framed(70, 2)) == [70]


def test_paper_decoder_resyncs_after_garbage() -> None:
    dec = Decoder("paper")
    assert dec.feed(b"5x0\n") == []
    assert dec.feed(b"123\n") == []
    assert dec.feed(b"45\n") == [45]


def test_random_garbage_never_decodes_as_framed() -> None:
    rng = random.Random(3)
    dec = Decoder("framed")
    data = bytes(rng.randrange(256) for _ in range(200_000))
    values = dec.feed(data)
    assert len(values) <= 1


def test_config_frame_is_framed_and_checked() -> None:
    frame = encode_config("P", 1.25, 3)
    assert frame.startswith(b"!03P1.25") and frame.endswith(b"\n")
    assert int(frame[-5:-1], 16) == crc16(frame[1:-5])
    with pytest.raises(ValueError):
        encode_config("Q", 1.0, 0)


def test_config_and_value_frames_share_the_sequence() -> None:
    enc = Encoder("framed")
    assert enc.encode(50)[1:3] == b"00"
    assert enc.encode_config("B", 120)[1:3] == b"01"
    assert enc.encode(50)[1:3] == b"02"


def test_firmware_stat_line_parses_and_rejects_garbage() -> None:
    from lanepilot.stages.serial.telemetry import parse_stat

    stat = parse_stat(b"LP STAT l=90 r=110 v=45 crc=2 bad=1 lost=0 wd=0 extra=7", 5)
    assert stat is not None and (stat.left_pwm, stat.right_pwm, stat.last_value) == (90, 110, 45)
    assert stat.crc_errors == 2 and stat.watchdog is False and stat.receive_ns == 5
    assert parse_stat(b"LP STAT l=90 r=x v=45 crc=2 bad=1 lost=0 wd=0", 0) is None
    assert parse_stat(b"LP STAT l=90 r=110", 0) is None
    assert parse_stat(b"LP READY 0.1.0 framed", 0) is None
