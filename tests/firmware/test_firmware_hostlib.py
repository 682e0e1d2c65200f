"""The firmware core as a host library (for the simulator): same code, same behaviour as on the Uno."""

from __future__ import annotations

import shutil
from collections.abc import Iterator
from pathlib import Path

import pytest

from lanepilot.firmware.hostlib import HostCore
from lanepilot.firmware.toolchain import build_host_lib


def _frame(seq: int, v: int) -> bytes:
    body = b"%02X%02d" % (seq, v)
    crc = 0xFFFF
    for b in body:
        crc ^= b << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) & 0xFFFF if crc & 0x8000 else (crc << 1) & 0xFFFF
    return b"$" + body + b"%04X" % crc + b"\n"


@pytest.fixture(scope="module")
def lib(tmp_path_factory: pytest.TempPathFactory) -> Path:
    if shutil.which("g++") is None or shutil.which("make") is None:
        pytest.skip("g++/make not installed")
    return build_host_lib(tmp_path_factory.mktemp("hostlib"))


@pytest.fixture
def core(lib: Path) -> Iterator[HostCore]:
    with HostCore(lib, now_ms=0) as c:
        yield c


def test_ready_and_drive(core: HostCore) -> None:
    assert core.read_output() == "LP READY 0.1.0 framed\n"
    assert core.motors() == (0, 0, False)
    core.feed(_frame(0, 50), 10)
    assert core.motors() == (100, 100, True)
    core.feed(_frame(1, 30), 40)  # lane to the left: turn left
    left, right, on = core.motors()
    assert on and left < right


def test_watchdog_and_counters(core: HostCore) -> None:
    core.feed(_frame(0, 50), 0)
    core.feed(b"$0050FFFF\n", 5)  # bad CRC
    core.tick(499)
    assert core.motors()[2]
    core.tick(500)
    assert core.motors() == (0, 0, False)
    assert core.counters() == {"values": 1, "crc_errors": 1, "discards": 0, "watchdog_trips": 1}
