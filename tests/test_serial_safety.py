"""What a real car would meet at the serial end, checked on the bytes that reach a real pty.

- the paper's 6 fps (and 5 and 30) through the whole pipeline: no stop byte between frames, and a
  stalled tracker still stops the car;
- an emergency stop outlives a crashed and restarted serial stage;
- in-process mode keeps the keepalive and the stale stop;
- a reopened port (an Uno reset by DTR) gets nothing until the firmware says it is ready.
"""

from __future__ import annotations

import logging
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from lanepilot.base.codec import Header
from lanepilot.base.config import load_config
from lanepilot.base.messages import Steering
from lanepilot.stages.serial.stage import SerialStage
from lanepilot.stages.serial.ticker import SerialTicker
from tests.pipeline import Run, TestPty

WIDTH = 320


def _stops_between_values(values: list[int]) -> int:
    """Stop bytes after the first value and before the last one: what a driving car must never see."""
    driving = [i for i, v in enumerate(values) if v != 0]
    if not driving:
        return -1
    return sum(1 for v in values[driving[0]:driving[-1]] if v == 0)


@pytest.mark.slow
@pytest.mark.parametrize("fps", [5, 6, 30])
def test_pipeline_at_the_configured_rate_sends_no_stop_between_frames(tmp_path: Path, pty: TestPty, fps: int) -> None:
    frames = max(40, fps * 4)
    run = Run(tmp_path, "--frames", str(frames), "--fps", str(fps), serial=pty)
    try:
        assert run.wait(120) == 0, run.stderr()
    finally:
        run.close()
    records = run.trace_records()
    assert len(records) >= 0.9 * frames, f"{len(records)} of {frames} frames reached serial"
    assert not any(r["stop"] for r in records[10:]), "tracking itself stopped; the check below needs a clean road"
    values = [v for _, v in pty.snapshot()]
    stops = _stops_between_values(values)
    if stops:
        # A stop is right only where the machine really stalled the pipeline past three frame periods.
        arrivals = sorted(r["capture_ns"] + r["latency_ms"] * 1e6 for r in records)
        longest_gap_ms = max(b - a for a, b in zip(arrivals, arrivals[1:], strict=False)) / 1e6
        assert longest_gap_ms > max(150.0, 3 * 1000 / fps), (stops, longest_gap_ms, values)


@pytest.mark.slow
def test_a_frozen_tracker_at_6_fps_stops_the_car_then_it_drives_again(tmp_path: Path, pty: TestPty) -> None:
    run = Run(tmp_path, "--fps", "6", serial=pty)
    try:
        run.wait_up()
        assert pty.wait_for(lambda v: sum(1 for _, x in v if x != 0) >= 6, 30), run.stderr()
        tracking = run.children()["tracking"]
        os.kill(tracking, signal.SIGSTOP)
        frozen_at = time.monotonic()
        try:
            # Stale after 3 periods (500 ms); the tracker stays frozen for 3 s, so the stop must come in it.
            assert pty.wait_for(lambda v: any(t > frozen_at and x == 0 for t, x in v), 3.0), "no stale stop"
        finally:
            os.kill(tracking, signal.SIGCONT)
        resumed = time.monotonic()
        assert pty.wait_for(lambda v: any(t > resumed and x != 0 for t, x in v), 15), run.stderr()
    finally:
        run.stop()
        run.close()


def _control(run: Run, command: str) -> None:
    bus = ["--vehicle", run.vehicle, "--router", f"tcp/127.0.0.1:{run.port}"]
    subprocess.run([sys.executable, "-m", "lanepilot.cli", command, *bus], check=True, timeout=30,
                   capture_output=True)


def _serial_ups(run: Run) -> int:
    return run.stderr().count("serial stage up")


@pytest.mark.slow
def test_emergency_stop_survives_a_restart_of_the_serial_stage(tmp_path: Path, pty: TestPty) -> None:
    run = Run(tmp_path, serial=pty)
    try:
        run.wait_up()
        assert pty.wait_for(lambda v: any(x != 0 for _, x in v), 20), run.stderr()
        _control(run, "stop")
        stopped = time.monotonic()
        assert pty.wait_for(lambda v: any(t > stopped and x == 0 for t, x in v), 5)
        victim = run.children()["serial"]
        os.kill(victim, signal.SIGKILL)
        killed = time.monotonic()
        deadline = time.monotonic() + 30
        while _serial_ups(run) < 2 and time.monotonic() < deadline:
            time.sleep(0.05)
        assert _serial_ups(run) >= 2, run.stderr()
        restarted = time.monotonic()
        # The new stage writes keepalives; each must be a stop while the latch holds.
        assert pty.wait_for(lambda v: sum(1 for t, _ in v if t > restarted) >= 10, 10), "the new stage is silent"
        after = [x for t, x in pty.snapshot() if t > killed]
        assert after and set(after) == {0}, f"drove again after lanepilot stop: {sorted(set(after))}"
        assert "estop from launcher latch" in run.stderr()
        _control(run, "arm")
        armed = time.monotonic()
        assert pty.wait_for(lambda v: any(t > armed and x != 0 for t, x in v), 10), run.stderr()
    finally:
        run.stop()
        run.close()


@pytest.mark.slow
def test_the_launcher_writes_the_stop_when_the_serial_stage_is_frozen_or_killed(tmp_path: Path,
                                                                               pty: TestPty) -> None:
    run = Run(tmp_path, serial=pty)
    try:
        run.wait_up()
        assert pty.wait_for(lambda v: sum(1 for _, x in v if x != 0) >= 10, 20), run.stderr()
        serial_pid = run.children()["serial"]
        os.kill(serial_pid, signal.SIGSTOP)
        frozen_at = time.monotonic()
        try:
            # Nothing but the launcher can write while the stage is frozen: any value now is its own.
            assert pty.wait_for(lambda v: sum(1 for t, x in v if t > frozen_at + 0.05 and x == 0) >= 3, 10), \
                run.stderr()
            late = [x for t, x in pty.snapshot() if t > frozen_at + 0.05]
            assert set(late) == {0}, f"a frozen serial stage's port carried {sorted(set(late))}"
        finally:
            os.kill(serial_pid, signal.SIGCONT)
        thawed = time.monotonic()
        assert pty.wait_for(lambda v: any(t > thawed and x != 0 for t, x in v), 10), "no driving after SIGCONT"
        os.kill(serial_pid, signal.SIGKILL)
        killed = time.monotonic()
        assert pty.wait_for(lambda v: any(t > killed for t, _ in v), 10), "nothing on the wire after the kill"
        first = next(x for t, x in pty.snapshot() if t > killed)
        assert first == 0, f"the first command after the serial stage died was {first}, not a stop"
        assert "the launcher wrote a stop" in run.stderr()
        assert pty.wait_for(lambda v: any(t > killed and x != 0 for t, x in v), 30), "never drove again"
    finally:
        run.stop()
        run.close()


def test_in_process_mode_runs_the_keepalive_and_the_stale_stop(tmp_path: Path, pty: TestPty) -> None:
    """At 4 fps with a 150 ms stale timeout, each 250 ms gap holds a keepalive of the value (at 100 ms)
    and a stale stop (at 150 ms): only a tick between frames can write them."""
    trace = tmp_path / "trace.jsonl"
    result = subprocess.run(
        [sys.executable, "-m", "lanepilot.cli", "run", "--in-process", "--quiet", "--frames", "16", "--fps", "4",
         "--serial", str(pty.link), "--armed", "--set", "serial.ready_timeout_s=0",
         "--set", "serial.stale_min_ms=150", "--set", "serial.stale_max_ms=150", "--trace", str(trace)],
        capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    pty.wait_for(lambda v: bool(v) and v[-1][1] == 0, 5)
    values = [v for _, v in pty.snapshot()]
    sent_per_frame = sum(1 for line in trace.read_text().splitlines() if '"sent": true' in line)
    assert _stops_between_values(values) >= 8, values
    assert len(values) >= sent_per_frame + 16, (len(values), sent_per_frame)


def _steering(frame_id: int) -> Steering:
    return Steering(header=Header(frame_id=frame_id, capture_ns=time.monotonic_ns()), width=WIDTH, height=240,
                    roi_top=120, position=120.0, stop=False)


class _Driver:
    """Steering at 30 Hz into a serial stage in this process, with the stage's own tick between."""

    def __init__(self, stage: SerialStage) -> None:
        self.ticker = SerialTicker(stage)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def __enter__(self) -> _Driver:
        self.ticker.__enter__()
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()
        self.ticker.__exit__()

    def _run(self) -> None:
        k = 0
        while not self._stop.wait(1 / 30):
            k += 1
            with self.ticker.held() as stage:
                stage.on_steering(_steering(k))


def _stage(pty: TestPty, ready_timeout_s: float) -> SerialStage:
    cfg = load_config(overrides={"serial": {"port": str(pty.link), "armed": True,
                                            "ready_timeout_s": ready_timeout_s}}).serial
    return SerialStage(cfg, 30.0)


def _reset_port(pty: TestPty) -> float:
    """The Uno resets: the old pty goes away and a new one appears at the same path."""
    pty.close()
    pty.open()
    return time.monotonic()


def test_a_reopened_port_gets_nothing_until_the_firmware_is_ready(pty: TestPty) -> None:
    os.write(pty.master, b"LP READY test framed\n")
    stage = _stage(pty, ready_timeout_s=5.0)
    try:
        with _Driver(stage):
            assert pty.wait_for(lambda v: any(x == 38 for _, x in v), 5), pty.snapshot()[-5:]
            reset_at = _reset_port(pty)
            deadline = time.monotonic() + 10
            while stage.link.opens < 2 and time.monotonic() < deadline:
                time.sleep(0.02)
            assert stage.link.opens == 2, "the stage did not reopen the port"
            time.sleep(0.5)
            assert [x for t, x in pty.snapshot() if t > reset_at] == [], "bytes sent while the firmware boots"
            os.write(pty.master, b"LP READY test framed\n")
            greeted = time.monotonic()
            assert pty.wait_for(lambda v: any(t > greeted and x == 38 for t, x in v), 5), "nothing after ready"
            assert stage.counters["held_for_ready"] > 0
    finally:
        stage.close()


def test_a_reopened_port_that_never_greets_is_written_after_the_timeout(pty: TestPty,
                                                                          caplog: pytest.LogCaptureFixture) -> None:
    stage = _stage(pty, ready_timeout_s=0.6)
    try:
        with caplog.at_level(logging.INFO), _Driver(stage):
            assert pty.wait_for(lambda v: any(x == 38 for _, x in v), 5)
            reset_at = _reset_port(pty)
            assert pty.wait_for(lambda v: any(t > reset_at and x == 38 for t, x in v), 10), "never resumed"
            first = next(t for t, x in pty.snapshot() if t > reset_at)
            assert first - reset_at >= 0.6, "bytes sent before the ready timeout"
        assert any("no ready line from the firmware" in r.getMessage() for r in caplog.records)
        assert any("waiting up to 0.6 s for the firmware's ready line" in r.getMessage() for r in caplog.records)
    finally:
        stage.close()
