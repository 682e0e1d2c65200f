"""The whole pipeline as real processes over real Zenoh, writing real bytes to a real pty."""

from __future__ import annotations

import math
import os
import signal
import time
from pathlib import Path

import pytest
import zenoh

from lanepilot.bus.session import open_stage_session
from lanepilot.bus.topics import CONTROL, EDGES, FRAMES, LANES, STEERING
from lanepilot.stages.serial.protocol import position_to_value
from tests.pipeline import Run, StatsProbe, TestPty

pytestmark = pytest.mark.slow

WIDTH = 320


@pytest.fixture
def pty(tmp_path: Path):  # type: ignore[no-untyped-def]
    port = TestPty(tmp_path / "ttyTEST")
    yield port
    port.close()


def _truth_value(record: dict) -> int:  # type: ignore[type-arg]
    return position_to_value(record["truth_center"] * WIDTH, WIDTH)


def test_values_on_the_wire_follow_the_synthetic_lane_centre(tmp_path: Path, pty: TestPty) -> None:
    run = Run(tmp_path, "--frames", "330", "--fps", "45", serial=pty)
    try:
        assert run.wait(90) == 0, run.stderr()
    finally:
        run.close()
    records = run.trace_records()
    assert len(records) >= 300, f"only {len(records)} frames reached serial"
    for record in records:
        stamps = record["stage_ms"]
        assert all(stamps[s] is not None for s in ("capture", "preprocess", "hough", "tracking", "serial")), record
    driving = [r for r in records if not r["stop"]]
    assert len(driving) >= 0.9 * len(records)
    errors = sorted(abs(r["value"] - _truth_value(r)) for r in driving)
    assert errors[int(0.95 * len(errors))] <= 2, errors[-20:]
    truths = [_truth_value(r) for r in records]
    assert min(truths) <= 20 and max(truths) >= 80, "the synthetic road must sweep +-30 units"

    wire = [v for _, v in pty.snapshot()]
    sent = [r["value"] for r in records if r["sent"]]
    assert min(wire) == 0 and max(wire) >= 80 and min(v for v in wire if v) <= 20
    assert wire[-1] == 0, "the last value on the wire must be a stop"
    remaining = iter(wire)
    assert all(v in remaining for v in sent), "every value sent per frame must be on the wire, in order"


def test_killed_stage_is_restarted_and_commands_resume(tmp_path: Path, pty: TestPty) -> None:
    run = Run(tmp_path, serial=pty)
    try:
        run.wait_up()
        assert pty.wait_for(lambda v: any(x not in (0,) for _, x in v), 20), run.stderr()
        victim = run.children()["hough"]
        os.kill(victim, signal.SIGKILL)
        killed_at = time.monotonic()
        assert pty.wait_for(lambda v: any(t > killed_at and x == 0 for t, x in v), 10), "no stale stop"
        stopped_at = next(t for t, x in pty.snapshot() if t > killed_at and x == 0)
        assert pty.wait_for(lambda v: any(t > stopped_at and x != 0 for t, x in v), 30), run.stderr()
        assert run.children()["hough"] != victim
        assert "hough exited with code -9" in run.stderr()
    finally:
        assert run.stop() == 0
        run.close()


def test_serial_stage_reconnects_when_the_pty_returns(tmp_path: Path, pty: TestPty) -> None:
    run = Run(tmp_path, serial=pty)
    try:
        run.wait_up()
        assert pty.wait_for(lambda v: len(v) > 5, 20)
        pty.close()
        time.sleep(1.0)
        pty.open()
        back = time.monotonic()
        assert pty.wait_for(lambda v: sum(t > back and x != 0 for t, x in v) > 5, 20), run.stderr()
        assert "serial port" in run.stderr() and "lost on" in run.stderr() and "reconnect 1" in run.stderr()
    finally:
        run.stop()
        run.close()


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_signal_makes_a_stop_the_last_thing_written(tmp_path: Path, pty: TestPty, sig: int) -> None:
    run = Run(tmp_path, serial=pty)
    try:
        run.wait_up()
        assert pty.wait_for(lambda v: any(x != 0 for _, x in v), 20)
        assert run.stop(sig) == 0
        time.sleep(0.3)
    finally:
        run.close()
    values = [v for _, v in pty.snapshot()]
    assert values[-1] == 0 and any(v != 0 for v in values)
    assert run.children() == {}


def test_garbage_on_every_topic_is_dropped_and_counted(tmp_path: Path, pty: TestPty) -> None:
    run = Run(tmp_path, serial=pty)
    probe = None
    injected = 7
    try:
        run.wait_up()
        pids = run.children()
        probe = StatsProbe(run.bus, run.vehicle)
        with open_stage_session(run.bus) as session:
            pubs = {t: session.declare_publisher(t.key(run.vehicle), congestion_control=zenoh.CongestionControl.BLOCK)
                    for t in (FRAMES, EDGES, LANES, STEERING, CONTROL)}
            time.sleep(0.5)
            for i in range(injected):
                for pub in pubs.values():
                    pub.put(os.urandom(5 + 37 * i) if i % 2 else b"LP" + bytes(40 + i))
                time.sleep(0.02)
            time.sleep(2.5)
        expected = {"preprocess": "frames", "hough": "edges", "tracking": "lanes"}
        for stage, topic in expected.items():
            assert probe.latest[stage]["decode_errors"].get(topic) == injected, probe.latest[stage]
        serial_errors = probe.latest["serial"]["decode_errors"]
        assert serial_errors.get("steering") == injected and serial_errors.get("control") == injected
        assert run.children() == pids, "a stage crashed on garbage"
        assert run.proc.poll() is None
    finally:
        if probe:
            probe.close()
        run.stop()
        run.close()


def test_stale_tracking_output_sends_a_stop(tmp_path: Path, pty: TestPty) -> None:
    run = Run(tmp_path, serial=pty)
    try:
        run.wait_up()
        assert pty.wait_for(lambda v: any(x != 0 for _, x in v), 20)
        tracking = run.children()["tracking"]
        os.kill(tracking, signal.SIGSTOP)
        frozen_at = time.monotonic()
        try:
            assert pty.wait_for(lambda v: any(t > frozen_at and x == 0 for t, x in v), 5)
            time.sleep(1.0)
            after = [x for t, x in pty.snapshot() if t > frozen_at + 0.5]
            assert after and all(x == 0 for x in after), "keepalive must repeat the stop"
        finally:
            os.kill(tracking, signal.SIGCONT)
        resumed = time.monotonic()
        assert pty.wait_for(lambda v: any(t > resumed and x != 0 for t, x in v), 10)
    finally:
        run.stop()
        run.close()


def test_estop_latches_until_armed(tmp_path: Path, pty: TestPty) -> None:
    import subprocess
    import sys

    run = Run(tmp_path, serial=pty)
    try:
        run.wait_up()
        assert pty.wait_for(lambda v: any(x != 0 for _, x in v), 20)
        bus = ["--vehicle", run.vehicle, "--router", f"tcp/127.0.0.1:{run.port}"]
        subprocess.run([sys.executable, "-m", "lanepilot.cli", "stop", *bus], check=True, timeout=30)
        stopped = time.monotonic()
        time.sleep(1.0)
        assert [x for t, x in pty.snapshot() if t > stopped + 0.3] and all(
            x == 0 for t, x in pty.snapshot() if t > stopped + 0.3)
        subprocess.run([sys.executable, "-m", "lanepilot.cli", "arm", *bus], check=True, timeout=30)
        armed = time.monotonic()
        assert pty.wait_for(lambda v: any(t > armed and x != 0 for t, x in v), 10)
    finally:
        run.stop()
        run.close()


@pytest.mark.parametrize(("args", "needle"), [
    (["--source", "no/such/video.mp4"], "not found"),
    (["--serial", "/dev/ttyNOSUCH0"], "does not exist"),
    (["--set", "hough.threshold=\"x\""], "threshold"),
])
def test_bad_input_gives_one_clear_line_and_nonzero_exit(tmp_path: Path, args: list[str], needle: str) -> None:
    run = Run(tmp_path, *args)
    try:
        code = run.wait(60)
    finally:
        run.close()
    err = run.stderr()
    assert code != 0
    assert needle in err and "Traceback" not in err, err
    assert not math.isnan(code)
