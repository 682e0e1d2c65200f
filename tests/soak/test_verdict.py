"""The whole verdict and report of a made-up run, with and without faults: every table and the figure."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from lanepilot.perf.soak.arduino import MotorChange, WireLog
from lanepilot.perf.soak.chaos import FaultRecord
from lanepilot.perf.soak.faults import Fault
from lanepilot.perf.soak.report import write, write_samples
from lanepilot.perf.soak.resources import ProcessReading, Reading, ResourceLog
from lanepilot.perf.soak.run import SoakOptions, SoakRun
from lanepilot.perf.soak.verdict import judge

MINUTES = 3.0


def _run(tmp_path: Path, chaos: bool) -> SoakRun:
    end = MINUTES * 60
    trace = tmp_path / "trace.jsonl"
    trace.write_text("".join(json.dumps({"frame": f, "capture_ns": int(f / 30 * 1e9), "latency_ms": 10.0 + f % 7,
                                         "reason": "change"}) + "\n" for f in range(1, int(end * 30))))
    readings = [Reading(float(t), {"launcher": ProcessReading(1, 50_000, 9, 20, 0.01 * t),
                                   "tracking": ProcessReading(2, 90_000, 12, 30, 0.05 * t)}, 300_000, 8, 20_000)
                for t in range(0, int(end) + 1, 3)]
    values = [(f / 30, 40) for f in range(1, int(end * 30))] + [(end + 0.1, 0)]
    wire = WireLog(values=values, motors=[MotorChange(0.0, True, 90, 110), MotorChange(end + 0.1, False, 0, 0)])
    faults = []
    if chaos:
        wire.values = [v for v in values if not 60 <= v[0] < 61.5] + [(60.15, 0)]
        wire.values.sort()
        wire.motors = [MotorChange(0.0, True, 90, 110), MotorChange(60.15, False, 0, 0),
                       MotorChange(61.5, True, 90, 110), MotorChange(end + 0.1, False, 0, 0)]
        faults = [FaultRecord(Fault(0, "kill", "tracking", 0.0), 60.0, 60.0, 61.2, ["pid 2"])]
    return SoakRun(SoakOptions(MINUTES, chaos, 1, 30.0, 3.0), 0.0, -0.3, end, 0, wire, ResourceLog(readings), faults,
                   trace, [], [], {}, 0, "log tail")


@pytest.mark.parametrize("chaos", [False, True])
def test_a_run_is_judged_and_reported(tmp_path: Path, chaos: bool) -> None:
    run = _run(tmp_path, chaos)
    write_samples(run, tmp_path)
    verdict = judge(run)
    failed = [c.name for c in verdict.checks if not c.ok]
    assert failed == (["faults applied"] if chaos else []), failed  # one fault is fewer than 3 minutes need
    assert all(f.ok for f in verdict.faults)
    paths = write(run, verdict, tmp_path)
    assert {p.name for p in paths} == {"soak.json", "soak.md", "soak.png"}
    text = (tmp_path / "soak.md").read_text()
    assert ("PASS" in text) != chaos and "## Over time" in text
    assert ("## Faults" in text) == chaos
    data = json.loads((tmp_path / "soak.json").read_text())
    assert len(data["bins"]) == 12 and data["bins"][0]["cpu_ms_per_frame"] == pytest.approx(2.0, rel=0.05)
    names = {c["name"] for c in data["checks"]}
    assert ("footprint growth" in names) != chaos
    if chaos:
        assert data["faults"][0]["stop_ms"] == pytest.approx(150, abs=1)


def test_a_leak_fails_the_run(tmp_path: Path) -> None:
    run = _run(tmp_path, chaos=False)
    for i, reading in enumerate(run.resources.readings):
        tracking = reading.processes["tracking"]
        reading.processes["tracking"] = ProcessReading(2, tracking.rss_kb, tracking.threads, 30 + i, tracking.cpu_s)
    verdict = judge(run)
    assert not verdict.ok
    assert [c.name for c in verdict.checks if not c.ok] == ["fds that only grow"]
