"""The real firmware ELF in simavr (principle 9): bytes in on the UART pty, motor pins out.

Clocks: every timing assertion uses the simulated clock (``t_us`` printed by the harness); the wall clock
only bounds how long a test waits. The harness runs throttled to real time (``speed=1``), so the test
can pace its frames by the wall clock as the serial stage does.
"""

from __future__ import annotations

import logging
import statistics
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from lanepilot.firmware.simavr import MotorSample, SimProcess
from tests.pipeline import wait_until

log = logging.getLogger(__name__)

VERSION = "0.1.0"
BASE = 100
WATCHDOG_US = 500_000
SAMPLE_MS = 20


def crc16(data: bytes) -> int:
    """CRC-16/CCITT-FALSE, as in firmware/PROTOCOL.md (test-side copy: the Pi's encoder is not ours)."""
    crc = 0xFFFF
    for b in data:
        crc ^= b << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) & 0xFFFF if crc & 0x8000 else (crc << 1) & 0xFFFF
    return crc


class Sender:
    """Encodes frames with a running sequence number."""

    def __init__(self) -> None:
        self.seq = 0

    def value(self, v: int) -> bytes:
        body = b"%02X%02d" % (self.seq & 0xFF, v)
        self.seq += 1
        return b"$" + body + b"%04X" % crc16(body) + b"\n"

    def config(self, key: str, value: str) -> bytes:
        body = b"%02X" % (self.seq & 0xFF) + key.encode() + value.encode()
        self.seq += 1
        return b"!" + body + b"%04X" % crc16(body) + b"\n"


@pytest.fixture
def sim(avr_elf: Path, sim_bin: Path) -> Iterator[SimProcess]:
    with SimProcess(sim_bin, avr_elf) as s:
        s.wait_for(lambda x: x.startswith("TX LP READY"), timeout=10)
        yield s


def driving(m: MotorSample) -> bool:
    return m.left_dir == "10" and m.right_dir == "10" and m.left_en == "1" and m.right_en == "1"


def stopped(m: MotorSample) -> bool:
    return m.left == 0 and m.right == 0 and m.left_dir == "00" and m.right_dir == "00"


def last_motor(sim: SimProcess) -> MotorSample:
    return sim.motors()[-1]


def rx_times(sim: SimProcess, start: int) -> list[int]:
    return [int(x.split("t_us=")[1]) for x in sim.since(start) if x.startswith("RX ")]


def wait_motor(
    sim: SimProcess, pred: Callable[[MotorSample], bool], start: int, timeout: float = 3.0
) -> MotorSample:
    line = sim.wait_for(lambda x: x.startswith("MOT ") and pred(MotorSample.parse(x)), timeout, start)
    return MotorSample.parse(line)


def p_only(sim: SimProcess, tx: Sender, kp: str = "1") -> None:
    """Integral and derivative off, so each value maps to an exact PWM pair."""
    for key, val in (("I", "0"), ("D", "0"), ("P", kp)):
        mark = sim.mark()
        sim.write(tx.config(key, val))
        sim.wait_for(lambda x, k=key, v=val: x == f"TX LP CFG {k} {v}", timeout=3, start=mark)


def hold_until(sim: SimProcess, tx: Sender, v: int, pred: Callable[[MotorSample], bool], start: int,
               timeout: float = 10.0, period: float = 0.05) -> MotorSample:
    """Send value v with a keepalive until a motor sample since ``start`` satisfies ``pred``, then once more;
    the wall clock only bounds the wait (a loaded machine may hand the frames to the UART late)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        sim.write(tx.value(v))
        seen = [m for m in sim.motors(start) if pred(m)]
        if seen:
            sim.write(tx.value(v))
            return seen[0]
        time.sleep(period)
    raise AssertionError(f"no motor sample as wanted within {timeout} s: {sim.since(start)[-10:]}")


def hold(sim: SimProcess, tx: Sender, v: int, seconds: float, period: float = 0.05) -> None:
    """Send value v with a keepalive, as the serial stage does, for `seconds` of wall time."""
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        sim.write(tx.value(v))
        time.sleep(period)


def test_ready_line_after_reset(avr_elf: Path, sim_bin: Path) -> None:
    with SimProcess(sim_bin, avr_elf) as s:
        line = s.wait_for(lambda x: x.startswith("TX LP READY"), timeout=10)
        assert line == f"TX LP READY {VERSION} framed"
        # Before any frame the motors are off and the bridges disabled.
        assert stopped(last_motor(s)) and last_motor(s).left_en == "0"


def test_framed_50_gives_equal_pwm(sim: SimProcess) -> None:
    tx = Sender()
    mark = sim.mark()
    sim.write(tx.value(50))
    m = wait_motor(sim, lambda m: driving(m) and m.left > 0 and m.right > 0, mark)
    assert abs(m.left - m.right) <= 1
    assert abs(m.left - BASE) <= 1


def test_turn_direction_follows_value(sim: SimProcess) -> None:
    tx = Sender()
    p_only(sim, tx, "1")
    # v < 50: lane to the left, turn left: left PWM < right PWM (error = 50 - v, left = base - u).
    mark = sim.mark()
    sim.write(tx.value(40))
    m = wait_motor(sim, lambda m: m.left == BASE - 10 and m.right == BASE + 10, mark)
    assert m.left < m.right
    mark = sim.mark()
    sim.write(tx.value(60))
    m = wait_motor(sim, lambda m: m.left == BASE + 10 and m.right == BASE - 10, mark)
    assert m.left > m.right
    # A larger offset gives a larger difference.
    mark = sim.mark()
    sim.write(tx.value(20))
    m = wait_motor(sim, lambda m: m.left == BASE - 30 and m.right == BASE + 30, mark)
    assert m.right - m.left == 60
    assert all(0 <= s.left <= 200 and 0 <= s.right <= 200 for s in sim.motors())


def test_garbage_and_bad_crc_move_nothing(sim: SimProcess) -> None:
    tx = Sender()
    bad = bytearray(tx.value(30))
    bad[6] = ord("0") if bad[6] != ord("0") else ord("1")  # corrupt the CRC
    mark = sim.mark()
    sim.write(b"garbage\r\n12\n$$$" + bytes(bad) + b"\x00\xff 99\n" + bytes(bad))
    stat = sim.wait_for(lambda x: x.startswith("TX LP STAT") and " crc=2 " in x, timeout=3, start=mark)
    assert "wd=1" in stat and "v=0" in stat
    assert all(stopped(m) for m in sim.motors(mark))
    # ...and the next valid frame is obeyed.
    sim.write(tx.value(50))
    wait_motor(sim, lambda m: driving(m) and m.left == BASE, mark)


def test_bad_crc_while_driving_changes_nothing(sim: SimProcess) -> None:
    tx = Sender()
    p_only(sim, tx, "1")
    mark = sim.mark()
    sim.write(tx.value(50))
    wait_motor(sim, lambda m: driving(m) and m.left == BASE, mark)
    bad = bytearray(tx.value(10))
    bad[4] = ord("2")  # value 10 -> 20, CRC no longer matches
    mark = sim.mark()
    sim.write(bytes(bad))
    stat = sim.wait_for(lambda x: x.startswith("TX LP STAT") and " crc=1 " in x, timeout=3, start=mark)
    assert " v=50 " in stat, f"the frame with the bad CRC was obeyed: {stat}"
    moved = [m for m in sim.motors(mark) if m.left != m.right and m.left != 0]
    assert moved == []


def test_silence_trips_watchdog(sim: SimProcess) -> None:
    """Simulated clock: the motors stop 500 ms (the watchdog) after the last valid frame."""
    tx = Sender()
    mark = sim.mark()
    start_drive = hold_until(sim, tx, 50, driving, mark)
    stop = wait_motor(sim, stopped, mark, timeout=5)
    last_rx = max(t for t in rx_times(sim, mark) if t < stop.t_us)
    quiet_us = stop.t_us - last_rx
    log.info("watchdog: stop %.1f ms after the last frame (simulated clock)", quiet_us / 1000)
    assert start_drive.t_us < last_rx
    # millis() on the Uno advances in 1.024 ms ticks (skipping one value every 42), so the watchdog
    # can fire up to about 2 ms of simulated time before a wall-exact 500 ms.
    assert WATCHDOG_US - 2_100 <= quiet_us <= WATCHDOG_US + 10_000
    # It resumes on the next valid frame.
    mark = sim.mark()
    sim.write(tx.value(50))
    wait_motor(sim, driving, mark)


def test_keepalive_keeps_driving(sim: SimProcess) -> None:
    """A 100 ms keepalive (the serial stage's default) never trips the 500 ms watchdog."""
    tx = Sender()
    mark = sim.mark()
    hold(sim, tx, 50, 1.2, period=0.1)
    first = wait_motor(sim, driving, mark)
    after = [m for m in sim.motors(mark) if m.t_us > first.t_us]
    assert not any(stopped(m) for m in after)


def test_00_stops(sim: SimProcess) -> None:
    tx = Sender()
    mark = sim.mark()
    sim.write(tx.value(50))
    wait_motor(sim, driving, mark)
    mark = sim.mark()
    sim.write(tx.value(0))
    stop = wait_motor(sim, stopped, mark)
    rx = rx_times(sim, mark)[0]
    assert stop.t_us - rx < 5_000  # at once, not at the watchdog


def test_byte_to_pwm_latency(sim: SimProcess) -> None:
    """Simulated clock, from the frame entering the UART to the PWM change: UART time + <= 1 PID period."""
    tx = Sender()
    p_only(sim, tx, "1")
    latencies = []
    for v in (40, 60, 45, 55, 30, 70, 50, 35):
        mark = sim.mark()
        sim.write(tx.value(v))
        want_left = BASE - (50 - v)
        m = wait_motor(sim, lambda m, w=want_left: m.left == w, mark)
        latencies.append(m.t_us - rx_times(sim, mark)[0])
        time.sleep(0.033)  # roughly a camera frame apart
    log.info("byte-to-PWM latency (simulated): median %.1f ms, max %.1f ms",
             statistics.median(latencies) / 1000, max(latencies) / 1000)
    assert max(latencies) <= (SAMPLE_MS + 3) * 1000


def test_paper_jumper_selects_paper_format(avr_elf: Path, sim_bin: Path) -> None:
    with SimProcess(sim_bin, avr_elf, paper_jumper=True) as s:
        s.wait_for(lambda x: x == f"TX LP READY {VERSION} paper", timeout=10)
        mark = s.mark()
        s.write(b"30\n")
        m = wait_motor(s, lambda m: driving(m) and m.left < m.right, mark)
        assert m.right - m.left > 0
        s.write(b"00\n")
        wait_motor(s, stopped, mark)
        # No telemetry in paper mode, over 300 ms of simulated time (three status periods of framed mode):
        # its clock is read from the receive times of more stops, not from the wall clock.
        first_rx = rx_times(s, mark)[0]

        def simulated_300_ms() -> bool:
            s.write(b"00\n")
            time.sleep(0.05)
            return rx_times(s, mark)[-1] - first_rx >= 300_000

        assert wait_until(simulated_300_ms, 30), s.since(mark)[-10:]
        assert not any(x.startswith("TX LP STAT") for x in s.since(mark)), "telemetry in paper mode"
