"""The Pi-to-Arduino wire formats of ``firmware/PROTOCOL.md``: value mapping, encoders and a decoder.

The decoder mirrors the firmware's receiver rules (resync on any unexpected byte, never act on a half
frame, reject bad CRCs), so the launcher's virtual port and the tests read the wire exactly as the
Arduino would.
"""

from __future__ import annotations

import binascii
import math
from dataclasses import dataclass, field

TERMINATOR = b"\n"
START = b"$"
CONFIG_START = b"!"
STOP_VALUE = 0
MIN_VALUE = 1
MAX_VALUE = 99
CENTRE_VALUE = 50
PROTOCOLS = ("paper", "framed")
CONFIG_KEYS = "PIDBMT"
_HEX = b"0123456789ABCDEF"


def position_to_value(x: float, width: float) -> int:
    """v = 1 + floor(clamp(x, 0, W) * 98 / W + 0.5): 0 -> 1, W/2 -> 50, W -> 99."""
    if not math.isfinite(x):
        raise ValueError(f"position {x} is not finite")
    clamped = min(max(x, 0.0), float(width))
    return 1 + math.floor(clamped * 98.0 / width + 0.5)


def value_to_position(value: int, width: float) -> float:
    """The centre of the position interval a value stands for (inverse of the mapping, for displays)."""
    return (value - 1) * width / 98.0


def crc16(data: bytes) -> int:
    """CRC-16/CCITT-FALSE: poly 0x1021, init 0xFFFF (binascii.crc_hqx is exactly this with 0xFFFF)."""
    return binascii.crc_hqx(data, 0xFFFF)


def _check_value(value: int) -> None:
    if not STOP_VALUE <= value <= MAX_VALUE:
        raise ValueError(f"steering value {value} outside 0..99")


def encode_paper(value: int) -> bytes:
    _check_value(value)
    return b"%02d" % value + TERMINATOR


def encode_framed(value: int, seq: int) -> bytes:
    _check_value(value)
    body = b"%02X%02d" % (seq & 0xFF, value)
    return START + body + b"%04X" % crc16(body) + TERMINATOR


def encode_config(key: str, value: float | int, seq: int) -> bytes:
    """A framed config frame setting one gain or limit at run time."""
    if key not in CONFIG_KEYS or len(key) != 1:
        raise ValueError(f"config key {key!r}; expected one of {CONFIG_KEYS}")
    text = (f"{value:g}" if isinstance(value, float) else str(value)).encode()
    if not 1 <= len(text) <= 10 or b"e" in text:
        raise ValueError(f"config value {value!r} does not fit the frame")
    body = b"%02X" % (seq & 0xFF) + key.encode() + text
    return CONFIG_START + body + b"%04X" % crc16(body) + TERMINATOR


class Encoder:
    """Encodes values in one protocol, keeping the framed sequence number."""

    def __init__(self, protocol: str) -> None:
        if protocol not in PROTOCOLS:
            raise ValueError(f"protocol {protocol!r}; expected one of {PROTOCOLS}")
        self.protocol = protocol
        self.seq = 0

    def encode(self, value: int) -> bytes:
        if self.protocol == "paper":
            return encode_paper(value)
        frame = encode_framed(value, self.seq)
        self.seq = (self.seq + 1) & 0xFF
        return frame

    def encode_config(self, key: str, value: float | int) -> bytes:
        """A config frame; value and config frames share one sequence counter (PROTOCOL.md)."""
        if self.protocol != "framed":
            raise ValueError("config frames exist only in the framed protocol")
        frame = encode_config(key, value, self.seq)
        self.seq = (self.seq + 1) & 0xFF
        return frame


@dataclass
class DecoderStats:
    frames: int = 0
    bad_crc: int = 0
    resyncs: int = 0
    invalid: int = 0


@dataclass
class Decoder:
    """Stream decoder for either format; ``feed`` returns the values of complete valid frames."""

    protocol: str = "framed"
    stats: DecoderStats = field(default_factory=DecoderStats)
    lines: list[bytes] = field(default_factory=list)
    _buf: bytearray = field(default_factory=bytearray)
    _synced: bool = True

    def feed(self, data: bytes) -> list[int]:
        values: list[int] = []
        for byte in data:
            value = self._byte(byte)
            if value is not None:
                values.append(value)
        return values

    def _resync(self) -> None:
        self._buf.clear()
        self._synced = False
        self.stats.resyncs += 1

    def _byte(self, byte: int) -> int | None:
        if self.protocol == "paper":
            return self._paper(byte)
        return self._framed(byte)

    def _paper(self, byte: int) -> int | None:
        if byte == TERMINATOR[0]:
            ok = self._synced and len(self._buf) == 2
            digits = bytes(self._buf)
            self._buf.clear()
            self._synced = True
            if ok:
                return self._accept(int(digits))
            return None
        if not self._synced:
            return None
        if 0x30 <= byte <= 0x39 and len(self._buf) < 2:
            self._buf.append(byte)
            return None
        self._resync()
        return None

    def _framed(self, byte: int) -> int | None:
        if byte in (START[0], CONFIG_START[0]):
            if self._buf:
                self.stats.resyncs += 1
            self._buf = bytearray([byte])
            self._synced = True
            return None
        if not self._synced or not self._buf:
            return None
        if byte == TERMINATOR[0]:
            frame = bytes(self._buf)
            self._buf.clear()
            return self._complete(frame)
        self._buf.append(byte)
        if len(self._buf) > 20:
            self._resync()
        return None

    def _complete(self, frame: bytes) -> int | None:
        if frame[:1] == CONFIG_START:
            body, crc = frame[1:-4], frame[-4:]
            if len(frame) < 9 or not _is_hex(crc) or int(crc, 16) != crc16(body):
                self.stats.bad_crc += 1
            return None
        if len(frame) != 9 or not _is_hex(frame[1:3]) or not frame[3:5].isdigit() or not _is_hex(frame[5:9]):
            self.stats.resyncs += 1
            return None
        if int(frame[5:9], 16) != crc16(frame[1:5]):
            self.stats.bad_crc += 1
            return None
        return self._accept(int(frame[3:5]))

    def _accept(self, value: int) -> int | None:
        if STOP_VALUE <= value <= MAX_VALUE:
            self.stats.frames += 1
            return value
        self.stats.invalid += 1
        return None


def _is_hex(data: bytes) -> bool:
    return bool(data) and all(b in _HEX for b in data)
