"""The soak's Arduino through real pyserial: it greets after its boot, obeys values through the firmware's
own core, counts what it rejects, and resets when the port is opened again or unplugged."""

from __future__ import annotations

import shutil
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
import serial

from lanepilot.base.protocol import Encoder
from lanepilot.perf.soak.arduino import VirtualArduino
from tests.pipeline import wait_until


@pytest.fixture(scope="module")
def lib() -> Path:
    if shutil.which("g++") is None or shutil.which("make") is None:
        pytest.skip("g++/make not installed: the firmware's host build is needed")
    from lanepilot.sim.firmware import host_library

    return host_library()


@pytest.fixture
def board(tmp_path: Path, lib: Path) -> Iterator[VirtualArduino]:
    arduino = VirtualArduino(tmp_path / "ttyACM0", lib, boot_s=0.2)
    yield arduino
    arduino.close()


def _open(board: VirtualArduino) -> serial.Serial:
    return serial.Serial(board.path, 115200, timeout=0.1, exclusive=True)


def _read_until(port: serial.Serial, needle: bytes, timeout: float) -> bytes:
    seen = bytearray()
    deadline = time.monotonic() + timeout
    while needle not in seen and time.monotonic() < deadline:
        seen += port.read(256)
    return bytes(seen)


def test_it_greets_after_booting_and_drives_on_values(board: VirtualArduino) -> None:
    encoder = Encoder("framed")
    with _open(board) as port:
        opened = time.monotonic()
        assert b"LP READY" in _read_until(port, b"LP READY", 5.0)
        assert board.log.greetings and board.log.greetings[-1] - opened >= 0.15
        for _ in range(10):
            port.write(encoder.encode(30))
            time.sleep(0.02)
        assert wait_until(board.motors_on, 5.0)
        port.write(encoder.encode(0))
        assert wait_until(lambda: not board.motors_on(), 5.0)
    values, motors = board.snapshot()
    assert [v for _, v in values] == [30] * 10 + [0]
    assert [m.on for m in motors][-2:] == [True, False]
    assert board.log.unsafe == [] and board.log.early_bytes == 0


def test_bytes_while_it_boots_are_lost_and_garbage_is_rejected(board: VirtualArduino) -> None:
    encoder = Encoder("framed")
    with _open(board) as port:
        port.write(encoder.encode(40))  # into the bootloader
        _read_until(port, b"LP READY", 5.0)
        port.write(b"\xaa\x55garbage\x00\xff\n" + encoder.encode(40)[:5] + b"\n")
        assert wait_until(lambda: board.log.unsafe, 5.0), "rejected bytes were not noted"
    assert board.log.early_bytes == len(encoder.encode(40))
    assert all(v != 40 for _, v in board.snapshot()[0])


def test_unplugged_it_is_gone_and_plugged_again_it_boots_afresh(board: VirtualArduino) -> None:
    encoder = Encoder("framed")
    with _open(board) as port:
        _read_until(port, b"LP READY", 5.0)
        port.write(encoder.encode(60))
        assert wait_until(board.motors_on, 5.0)
        board.unplug()
        assert not board.motors_on()
        with pytest.raises(serial.SerialException):
            for _ in range(50):
                port.write(encoder.encode(60))
                time.sleep(0.01)
    with pytest.raises(serial.SerialException):
        _open(board)
    board.plug()
    with _open(board) as port:
        assert b"LP READY" in _read_until(port, b"LP READY", 5.0)
    assert len(board.log.greetings) == 2
