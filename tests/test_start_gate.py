"""The launcher starts capture with the other stages; a gated capture joins the bus, declares itself
up, and sends no frame before the launcher's go."""

from __future__ import annotations

import os
import subprocess
import sys
import time

import pytest

from lanepilot.bus.node import watch_alive
from lanepilot.bus.session import BusConfig, open_hub_session
from lanepilot.bus.topics import FRAMES
from lanepilot.launch.startup import startup_line
from lanepilot.stages.capture.gate import START_GATE_ENV
from tests.pipeline import free_port, wait_until

pytestmark = pytest.mark.slow


def _capture(endpoint: str, vehicle: str, gated: bool) -> subprocess.Popen[bytes]:
    env = {**os.environ, START_GATE_ENV: "1"} if gated else dict(os.environ)
    return subprocess.Popen([sys.executable, "-m", "lanepilot.stages.capture.node", "--vehicle", vehicle,
                             "--router", endpoint, "--fps", "30"], env=env, stdin=subprocess.PIPE,
                            stderr=subprocess.PIPE)


@pytest.mark.parametrize("gated", [True, False])
def test_a_gated_capture_waits_for_the_go(gated: bool) -> None:
    endpoint, vehicle = f"tcp/127.0.0.1:{free_port()}", f"g{os.getpid()}{int(gated)}"
    frames: list[float] = []
    up: list[str] = []
    with open_hub_session(BusConfig(topology="peer", router_endpoint=endpoint)) as session:
        sub = session.declare_subscriber(FRAMES.key(vehicle), lambda _s: frames.append(time.monotonic()))
        alive = watch_alive(session, vehicle, lambda s: up.append(str(s.key_expr)))
        proc = _capture(endpoint, vehicle, gated)
        try:
            assert wait_until(lambda: any(k.endswith("/capture") for k in up), 60), proc.stderr
            if gated:
                time.sleep(1.0)
                assert not frames, "a gated capture must not send before the go"
                assert proc.stdin is not None
                proc.stdin.write(b"go\n")
                proc.stdin.close()
            assert wait_until(lambda: len(frames) >= 10, 30), "frames after the go"
        finally:
            proc.terminate()
            proc.wait(20)
            sub.undeclare()
            alive.undeclare()


def test_startup_line_orders_the_processes_and_names_the_slowest() -> None:
    line = startup_line(10.0, 10.3, {"tracking": 11.9, "hub": 10.6, "serial": 11.0}, 11.95)
    assert line == ("start-up: first spawn 0.30 s; up: hub 0.60, serial 1.00, tracking 1.90 (tracking slowest); "
                    "source go 1.95 s after the launch")


def test_gated_capture_stops_when_the_launcher_goes() -> None:
    """End of file on the gate (the launcher died before its go) ends capture, sending nothing."""
    endpoint, vehicle = f"tcp/127.0.0.1:{free_port()}", f"e{os.getpid()}"
    with open_hub_session(BusConfig(topology="peer", router_endpoint=endpoint)):
        proc = _capture(endpoint, vehicle, gated=True)
        assert proc.stdin is not None
        time.sleep(0.5)
        proc.stdin.close()
        assert proc.wait(60) == 0
