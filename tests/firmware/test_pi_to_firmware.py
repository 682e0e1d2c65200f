"""The Pi's encoder against the firmware's own parser: both sides of PROTOCOL.md agree byte for byte."""

from __future__ import annotations

import random
import shutil
from pathlib import Path

import pytest

from lanepilot.base.protocol import Encoder
from lanepilot.firmware.hostlib import HostCore
from lanepilot.firmware.toolchain import build_host_lib

PWM_MAX = 200  # LP_PWM_MAX in firmware/src/lp_config.h


@pytest.fixture(scope="module")
def lib(tmp_path_factory: pytest.TempPathFactory) -> Path:
    if shutil.which("g++") is None or shutil.which("make") is None:
        pytest.skip("g++/make not installed")
    return build_host_lib(tmp_path_factory.mktemp("hostlib"))


@pytest.mark.parametrize("protocol", ["framed", "paper"])
def test_every_value_the_pi_sends_is_obeyed(lib: Path, protocol: str) -> None:
    enc = Encoder(protocol)
    with HostCore(lib, protocol=protocol, now_ms=0) as core:
        t = 10
        for value in (50, 1, 99, 30, 70, 0, 50):
            core.feed(enc.encode(value), t)
            for _ in range(10):
                t += 20
                core.tick(t)
            left, right, on = core.motors()
            if value == 0:
                assert (left, right, on) == (0, 0, False)
            elif value < 50:
                assert on and left < right, (value, left, right)
            elif value > 50:
                assert on and left > right, (value, left, right)
            else:  # centred: straight on
                assert on and abs(left - right) <= 1, (value, left, right)
        assert core.counters()["crc_errors"] == 0


def test_config_frames_from_the_pi_are_accepted(lib: Path) -> None:
    enc = Encoder("framed")
    with HostCore(lib, now_ms=0) as core:
        core.read_output()
        core.feed(enc.encode_config("B", 120), 5)
        core.feed(enc.encode_config("P", 1.5), 6)
        out = core.read_output()
        assert "LP CFG B 120" in out and "LP CFG P 1.5" in out, out
        core.feed(enc.encode(50), 10)
        core.tick(40)
        assert core.motors() == (120, 120, True)


def test_garbage_between_frames_never_drives_out_of_bounds(lib: Path) -> None:
    rng = random.Random(5)
    enc = Encoder("framed")
    with HostCore(lib, now_ms=0) as core:
        t = 0
        for _ in range(2000):
            t += 5
            if rng.random() < 0.3:
                core.feed(enc.encode(rng.randrange(100)), t)
            else:
                core.feed(bytes(rng.randrange(256) for _ in range(rng.randrange(1, 12))), t)
            core.tick(t)
            left, right, _ = core.motors()
            assert 0 <= left <= PWM_MAX and 0 <= right <= PWM_MAX
