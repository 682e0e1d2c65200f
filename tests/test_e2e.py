"""The whole pipeline as real processes over real Zenoh, writing real bytes to a real pty."""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import pytest
import zenoh

from lanepilot.base.protocol import position_to_value
from lanepilot.bus.session import open_stage_session
from lanepilot.bus.topics import CONTROL, EDGES, FRAMES, LANES, STEERING
from lanepilot.stages.shell import EXIT_STARTUP
from tests.pipeline import Run, StatsProbe, TestPty, wait_until

pytestmark = pytest.mark.slow

WIDTH = 320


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
    assert sent, "no frame's value was written"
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
        assert run.wait_for_log("lost on", 20), run.stderr()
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
        assert pty.drain(), "the pty kept receiving bytes after lanepilot exited"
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
        readers = {FRAMES: "preprocess", EDGES: "hough", LANES: "tracking", STEERING: "serial", CONTROL: "serial"}

        def counted() -> dict[str, int]:
            return {t.name: probe.latest.get(stage, {}).get("decode_errors", {}).get(t.name, 0)
                    for t, stage in readers.items()}

        with open_stage_session(run.bus) as session:
            pubs = {t: session.declare_publisher(t.key(run.vehicle), congestion_control=zenoh.CongestionControl.BLOCK)
                    for t in readers}
            # A publisher reaches its stage only once the two sessions have met: send one piece of garbage
            # a topic (again every 5 s) until its stage has counted it, then let the counts settle.
            deadline = time.monotonic() + 60
            while (missing := [t for t in pubs if not counted()[t.name]]) and time.monotonic() < deadline:
                for topic in missing:
                    pubs[topic].put(b"LP" + bytes(40))
                wait_until(lambda missing=missing: all(counted()[t.name] for t in missing), 5)
            assert all(counted().values()), f"garbage never reached a stage: {counted()}"
            reports = dict(probe.reports)
            assert wait_until(lambda: all(probe.reports[s] >= reports[s] + 2 for s in readers.values()), 30)
            before = counted()
            for i in range(injected):
                for pub in pubs.values():
                    pub.put(os.urandom(5 + 37 * i) if i % 2 else b"LP" + bytes(40 + i))
            expected = {topic: n + injected for topic, n in before.items()}
            assert wait_until(lambda: counted() == expected, 30), f"counted {counted()}, expected {expected}"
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
            assert pty.wait_for(lambda v: any(t > frozen_at and x == 0 for t, x in v), 10), "no stale stop"
            stopped_at = next(t for t, x in pty.snapshot() if t > frozen_at and x == 0)
            assert pty.wait_for(lambda v: sum(t > stopped_at for t, _ in v) >= 10, 20), "keepalive stopped"
            after = [x for t, x in pty.snapshot() if t > stopped_at]
            assert set(after) == {0}, f"keepalive must repeat the stop: {after}"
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
        estops = run.stderr().count("estop from")
        subprocess.run([sys.executable, "-m", "lanepilot.cli", "stop", *bus], check=True, timeout=30)
        assert run.wait_for_log("estop from", 20, after=estops), run.stderr()
        latched = time.monotonic()  # the serial stage logs the command once it holds it
        assert pty.wait_for(lambda v: sum(t > latched for t, _ in v) >= 10, 20), "keepalive stopped"
        after = [x for t, x in pty.snapshot() if t > latched]
        assert set(after) == {0}, f"drove while emergency-stopped: {after}"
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
    assert code == EXIT_STARTUP, f"exit code {code}, not the one for a run that cannot start\n{err}"
    assert needle in err and "Traceback" not in err, err
