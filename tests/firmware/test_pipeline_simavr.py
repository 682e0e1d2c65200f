"""The real pipeline driving the real firmware ELF in simavr: `lanepilot run` -> pty -> ATmega328P pins.

Clocks: the harness runs throttled to real time (speed 1), because the serial stage paces its keepalive
by the wall clock. Motor timings are read on the simulated clock (``t_us`` of the harness lines).
"""

from __future__ import annotations

import os
import signal
import statistics
import time
from pathlib import Path

import pytest

from lanepilot.base.protocol import Encoder
from lanepilot.firmware.simavr import MotorSample, SimProcess
from tests.pipeline import Run, wait_until

pytestmark = pytest.mark.slow

WATCHDOG_US = 500_000


def _stat(line: str) -> tuple[int, int, int, int]:
    """(t_us, v, l, r) of a harness 'TX LP STAT' line; t_us from the preceding harness clock."""
    fields = dict(kv.split("=", 1) for kv in line.split()[3:] if "=" in kv)
    return int(fields["v"]), int(fields["l"]), int(fields["r"]), int(fields["wd"])


def _pins_at(samples: list[MotorSample], t_us: int) -> MotorSample | None:
    before = [s for s in samples if s.t_us <= t_us]
    return before[-1] if before else None


def _driving(window: list[str]) -> list[tuple[int, int, int]]:
    """(value, left PWM, right PWM) of the status lines that show the car driving on a settled value."""
    stats = [_stat(x) for x in window if x.startswith("TX LP STAT")]
    # A status line can fall between a new value and the PID's next 20 ms sample; judge only lines
    # whose value moved by at most two units since the status line 100 ms before. The duty then lags
    # its value by a unit or two at most, and the offsets compared below lie at least 10 units apart.
    settled = [cur for prev, cur in zip(stats, stats[1:], strict=False) if abs(prev[0] - cur[0]) <= 2]
    return [(v, lpwm, rpwm) for v, lpwm, rpwm, wd in settled if v and not wd and (lpwm or rpwm)]


def _seen_enough(driving: list[tuple[int, int, int]]) -> bool:
    """The sweep went both ways, through the centre, with offsets 10 units apart to compare."""
    values = [v for v, _, _ in driving]
    offsets = {abs(v - 50) for v in values}
    return (len(driving) > 10 and min(values) <= 30 and max(values) >= 70
            and any(v <= 47 for v in values) and any(v >= 53 for v in values) and max(offsets) - min(offsets) >= 10)


def test_pipeline_steers_the_simulated_chip(tmp_path: Path, avr_elf: Path, sim_bin: Path) -> None:
    link = tmp_path / "ttyUNO"
    with SimProcess(sim_bin, avr_elf, speed=1.0, link=link) as sim:
        sim.wait_for(lambda x: x.startswith("TX LP READY"), timeout=10)
        # Proportional only, so the duty is a function of the value alone: the test is about the mapping,
        # not about the integral the open loop (the road does not react to the car) would wind up.
        config = Encoder("framed")
        sim.write(config.encode_config("I", 0) + config.encode_config("D", 0))
        sim.wait_for(lambda x: x.startswith("TX LP CFG D"), timeout=10)
        run = Run(tmp_path, "--serial", str(link), "--armed", "--set", "serial.ready_timeout_s=0.3")
        try:
            run.wait_up()
            start = sim.mark()
            # As long as the road takes to sweep both ways and through the centre (about 9 s here; a
            # loaded machine only makes it longer), then judge every settled line seen.
            wait_until(lambda: _seen_enough(_driving(sim.since(start))), 90, interval=0.5)
            window = sim.since(start)
            driving = _driving(window)
            assert len(driving) > 10, window[-20:]
            values = [v for v, _, _ in driving]
            assert min(values) <= 30 and max(values) >= 70, "the synthetic road must sweep the command"
            left_turns = [(lpwm, rpwm) for v, lpwm, rpwm in driving if v <= 47]
            right_turns = [(lpwm, rpwm) for v, lpwm, rpwm in driving if v >= 53]
            assert left_turns and right_turns
            assert all(lpwm < rpwm for lpwm, rpwm in left_turns), left_turns
            assert all(lpwm > rpwm for lpwm, rpwm in right_turns), right_turns
            # Proportional: the differential grows with the offset. The road's sweep decides which offsets
            # appear, so compare every pair of settled lines whose offsets differ by at least 10 units.
            by_offset = [(abs(v - 50), abs(lpwm - rpwm)) for v, lpwm, rpwm in driving]
            pairs = [(d_far, d_near) for o_far, d_far in by_offset for o_near, d_near in by_offset
                     if o_far - o_near >= 10]
            assert pairs, sorted({o for o, _ in by_offset})
            assert all(d_far >= d_near for d_far, d_near in pairs), "a larger offset must never turn less"
            assert statistics.mean(d for d, _ in pairs) > statistics.mean(d for _, d in pairs), \
                "a larger offset must turn harder"

            motors = sim.motors(start)
            assert motors and all(0 <= m.left <= 255 and 0 <= m.right <= 255 for m in motors)
            assert all(m.left_dir != "01" and m.right_dir != "01" for m in motors), "motors must never reverse"

            garbage_mark = sim.mark()
            sim.write(os.urandom(300) + b"$00991234\n$$$\n")
            sim.wait_for(lambda x: x.startswith("TX LP STAT"), timeout=5, start=garbage_mark)
            # The car recovers on the next valid frame: a status line after the garbage shows a value
            # and no watchdog trip.
            sim.wait_for(lambda x: x.startswith("TX LP STAT") and _stat(x)[0] != 0 and not _stat(x)[3], timeout=10,
                         start=garbage_mark)

            serial_pid = run.children()["serial"]
            quiet_mark = sim.mark()
            os.kill(serial_pid, signal.SIGSTOP)
            try:
                sim.wait_for(lambda x: x.startswith("MOT ") and " l=0 " in x and " r=0 " in x, timeout=10,
                             start=quiet_mark)
                rx = [x for x in sim.since(quiet_mark - 200) if x.startswith("RX ")]
                stopped = next(m for m in sim.motors(quiet_mark) if m.left == 0 and m.right == 0)
                last_rx_us = max(int(x.split("t_us=")[1].split()[0]) for x in rx if int(
                    x.split("t_us=")[1].split()[0]) <= stopped.t_us)
                assert stopped.t_us - last_rx_us <= WATCHDOG_US + 25_000, (stopped, last_rx_us)
            finally:
                os.kill(serial_pid, signal.SIGCONT)
        finally:
            run.stop()
            run.close()
        # The centre itself: the road sweeps through 50 too fast for a settled status line there, so the
        # value is sent as a serial stage would, at its keepalive, until one shows.
        centre_mark = sim.mark()

        def centred() -> list[int]:
            return [abs(lpwm - rpwm) for v, lpwm, rpwm in _driving(sim.since(centre_mark)) if v == 50]

        deadline = time.monotonic() + 20
        while len(centred()) < 3 and time.monotonic() < deadline:
            sim.write(config.encode(50))
            time.sleep(0.1)
        assert len(centred()) >= 3, sim.since(centre_mark)[-20:]
        assert all(d <= 1 for d in centred()), centred()
