"""The serial stage's per-frame decisions go on the bus only while someone listens; the launcher
needs none of them, yet still reports the decisions and their latency (from the 1 Hz stats)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from lanepilot.base.messages import SerialDecision
from lanepilot.bus.session import open_stage_session
from lanepilot.bus.topics import DECISIONS
from tests.pipeline import Run, StatsProbe, wait_until

pytestmark = pytest.mark.slow


def _serial(probe: StatsProbe, key: str) -> int:
    return int(probe.latest.get("serial", {}).get(key, {}).get("decisions", 0))


def test_decisions_are_published_only_while_a_subscriber_matches(tmp_path: Path) -> None:
    run = Run(tmp_path, "--fps", "30")
    probe = None
    try:
        run.wait_up()
        probe = StatsProbe(run.bus, run.vehicle)
        assert wait_until(lambda: _serial(probe, "unheard") >= 30, 30), probe.latest.get("serial")
        assert _serial(probe, "published") == 0, "nobody listens: nothing published"
        received: list[SerialDecision] = []
        with open_stage_session(run.bus) as session:
            sub = session.declare_subscriber(DECISIONS.key(run.vehicle),
                                             lambda s: received.append(SerialDecision.decode(s.payload.to_bytes())))
            assert wait_until(lambda: len(received) >= 30, 30), f"{len(received)} decisions while listening"
            sub.undeclare()
            heard = _serial(probe, "published")
            assert heard >= 1
            unheard = _serial(probe, "unheard")
            assert wait_until(lambda: _serial(probe, "unheard") >= unheard + 30, 30), "silent again once unheard"
            assert _serial(probe, "published") <= heard + 60, "a listener gone stops the messages within two seconds"
        assert all(d.write_ns >= d.header.capture_ns > 0 for d in received)
    finally:
        if probe is not None:
            probe.close()
        run.stop()
        run.close()
    summary = [line for line in run.stderr().splitlines() if "run summary" in line][-1]
    decided = int(re.search(r"decisions (\d+)", summary).group(1))  # type: ignore[union-attr]
    assert decided >= 60 and "latency p50" in summary, summary
    assert len(run.trace_records()) >= decided, "the serial stage traced every frame it decided"
