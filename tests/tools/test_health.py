"""Health: the dead/slow rules at explicit times, and a killed stage seen by the monitor and by ``top``."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from lanepilot.bus.session import open_stage_session
from lanepilot.bus.topics import TOPICS
from lanepilot.tools.health import DEAD_PERIODS, HealthMonitor, TopicHealth
from lanepilot.tools.top import render
from tests.pipeline import Run, TestPty

MS = 1_000_000


def _fed(rate_hz: float, seconds: float, expected: bool = True) -> TopicHealth:
    health = TopicHealth("lanes", 30.0, expected, started_ns=0)
    step = int(1e9 / rate_hz)
    for t in range(0, int(seconds * 1e9), step):
        health.observe(t)
    return health


def test_dead_after_ten_nominal_periods_of_silence_not_before() -> None:
    health = _fed(30.0, 3.0)
    last = health.arrivals[-1]
    period = int(1e9 / 30.0)
    assert health.status(last + (DEAD_PERIODS - 1) * period) != "dead"
    assert health.status(last + DEAD_PERIODS * period) == "dead"


def test_slow_below_ninety_percent_of_the_table_rate() -> None:
    assert TOPICS["lanes"].rate_hz == 30.0
    assert _fed(28.0, 3.0).status(int(3.0e9)) == "ok"
    assert _fed(26.0, 3.0).status(int(3.0e9)) == "slow"
    young = _fed(20.0, 1.0)
    assert young.status(int(1.0e9)) == "ok", "no verdict on the rate before a full window"


def test_topics_a_car_need_not_have_are_absent_pipeline_topics_go_dead() -> None:
    telemetry = TopicHealth("telemetry", 10.0, expected=False, started_ns=0)
    lanes = TopicHealth("lanes", 30.0, expected=True, started_ns=0)
    late = 5_000 * MS
    assert telemetry.status(late) == "absent"
    assert lanes.status(100 * MS) == "waiting" and lanes.status(late) == "dead"


def test_render_marks_dead_stages() -> None:
    snap = {"vehicle": "car", "total_p50_ms": 5.0, "total_p99_ms": None, "topics": {
        "lanes": {"status": "dead", "rate_hz": 0.0, "nominal_hz": 30.0}},
        "stages": {"hough": {"alive": False, "fps": 0.0, "output": "lanes", "output_status": "dead", "p50_ms": None,
                             "p99_ms": None, "drops": 3, "cpu": None, "rss_mb": 51.2}}}
    text = render(snap)
    assert "hough      DEAD" in text and "lanes dead" in text and "51.2" in text


def _hough_dead(snap: dict) -> bool:  # type: ignore[type-arg]
    return not snap["stages"]["hough"]["alive"] and snap["topics"]["lanes"]["status"] == "dead"


@pytest.mark.slow
def test_killed_stage_is_dead_in_monitor_and_top_and_the_car_stops(tmp_path: Path) -> None:
    pty = TestPty(tmp_path / "tty")
    run = Run(tmp_path, "--set", "launcher.restart_backoff_s=4.0", serial=pty)
    top = None
    lines: list[dict] = []  # type: ignore[type-arg]
    try:
        run.wait_up()
        assert pty.wait_for(lambda v: any(x != 0 for _, x in v), 20), run.stderr()
        top = subprocess.Popen([sys.executable, "-m", "lanepilot.cli", "top", "--vehicle", run.vehicle, "--router",
                                f"tcp/127.0.0.1:{run.port}", "--json", "--interval", "0.25", "--iterations", "200"],
                               stdout=subprocess.PIPE, text=True)

        def read() -> None:
            assert top is not None and top.stdout is not None
            for line in top.stdout:
                lines.append(json.loads(line))

        threading.Thread(target=read, daemon=True).start()
        with open_stage_session(run.bus) as session:
            monitor = HealthMonitor(session, run.vehicle)
            deadline = time.monotonic() + 30
            while time.monotonic() < deadline and (monitor.problems() or not any(
                    s["stages"]["hough"]["alive"] and s["stages"]["hough"]["output_status"] == "ok" for s in lines)):
                time.sleep(0.2)
            assert not monitor.problems(), monitor.problems()
            os.kill(run.children()["hough"], signal.SIGKILL)
            killed_at = time.monotonic()
            seen = len(lines)
            deadline = time.monotonic() + 10
            while time.monotonic() < deadline and not _hough_dead(monitor.snapshot()):
                time.sleep(0.05)
            problems = monitor.problems()
            monitor.close()
        assert any(p.startswith("lanes dead") for p in problems) and "stage hough not alive" in problems, problems
        assert "stage tracking not alive" not in problems
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and not any(_hough_dead(s) for s in lines[seen:]):
            time.sleep(0.1)
        dead = [s for s in lines[seen:] if _hough_dead(s)]
        assert dead, lines[-1]
        assert dead[0]["stages"]["tracking"]["alive"] and dead[0]["topics"]["frames"]["status"] == "ok"
        assert pty.wait_for(lambda v: any(t > killed_at and x == 0 for t, x in v), 10), "the car must stop"
    finally:
        if top is not None:
            top.kill()
            top.wait()
        run.stop()
        run.close()
        pty.close()
