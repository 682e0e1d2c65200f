"""The two floors, run for real and briefly: every message arrives, the figures are sane, and the report
sets Zenoh's beside the socket's and breaks a pipeline's CPU down on them.

Sane, never fast: the received count follows from the configured rate and length, CPU and latency are
positive. No bound on a CPU or latency figure, so a loaded machine cannot fail it.
"""

from __future__ import annotations

import math
import os

import pytest

from lanepilot.perf import report, socketfloor
from lanepilot.perf.breakdown import DEFAULT_MESSAGES, breakdown, messages_cost_ms, nearest
from lanepilot.perf.configs import FLOOR_SIZES
from lanepilot.perf.floor import measure as measure_zenoh
from lanepilot.perf.pair import RATE_HZ, Floor
from lanepilot.perf.runner import free_port
from lanepilot.perf.suite import SuiteResult

pytestmark = pytest.mark.timeout(180)
SECONDS = 2.0
CPUS = ",".join(str(c) for c in sorted(os.sched_getaffinity(0))[:2])


def _check_sane(floor: Floor, size: int) -> None:
    due = floor.rate_hz * floor.seconds
    assert floor.rate_hz == RATE_HZ and floor.seconds == SECONDS
    assert due - max(2, 0.1 * due) <= floor.received <= due + 1, floor
    assert floor.size_bytes == size
    assert floor.publish_us > 0 and floor.receive_us > 0, floor
    assert 0 < floor.latency_p50_ms < math.inf, floor


@pytest.mark.parametrize("size", FLOOR_SIZES)
def test_the_socket_floor_carries_every_message_at_the_configured_rate(size: int) -> None:
    _check_sane(socketfloor.measure(CPUS, size, SECONDS), size)


def test_the_report_sets_the_zenoh_floor_against_the_socket_floor() -> None:
    size = FLOOR_SIZES[0]
    zenoh = measure_zenoh(CPUS, f"tcp/127.0.0.1:{free_port()}", size, SECONDS)
    sockets = socketfloor.measure(CPUS, size, SECONDS)
    _check_sane(zenoh, size)
    result = SuiteResult(floor={CPUS: [zenoh]}, socket_floor={CPUS: [sockets]})
    lines = report.floor_lines(result, CPUS)
    row = next(line for line in lines if line.startswith(f"| {size} B"))
    ratio = zenoh.both_us / sockets.both_us
    assert f"| {ratio:.2f} |" in row, row
    data = result.to_json()
    assert data["floor_ratio"][CPUS][0]["both"] == pytest.approx(ratio)
    assert data["socket_floor"][CPUS][0]["received"] == sockets.received


def _floor(size: int, both_us: float) -> Floor:
    return Floor(size, both_us / 2, both_us / 2, 0.5, 60, RATE_HZ, SECONDS)


def test_each_message_is_costed_at_the_floor_of_its_nearest_size() -> None:
    floors = [_floor(200, 100.0), _floor(76_800, 300.0)]
    assert nearest(floors, 96).size_bytes == 200
    assert nearest(floors, 9_691).size_bytes == 76_800, "bit-packed edges are nearer a frame than a lane"
    assert messages_cost_ms(floors, DEFAULT_MESSAGES) == pytest.approx((3 * 100 + 2 * 300) / 1e3)


def test_the_breakdown_takes_the_runs_own_messages_and_leaves_the_rest_as_remainder() -> None:
    zenoh, sockets = [_floor(200, 800.0), _floor(76_800, 1000.0)], [_floor(200, 200.0), _floor(76_800, 300.0)]
    parts = breakdown(8.0, 3.0, {"frames": 76_889, "lanes": 200}, zenoh, sockets)
    assert (parts["messages"], parts["zenoh_floor_ms"], parts["socket_floor_ms"]) == (2, 1.8, 0.5)
    assert parts["remainder_ms"] == pytest.approx(8.0 - 3.0 - 1.8)
    assert breakdown(8.0, 3.0, {}, zenoh, sockets)["messages"] == len(DEFAULT_MESSAGES)
    table = report.breakdown_table(SuiteResult(breakdown={"0,1": {"peer": parts}}), "0,1")
    assert "| messages per frame | 2 |" in table and "|   + remainder | 3.20 |" in table, table
