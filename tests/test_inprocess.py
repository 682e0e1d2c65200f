"""The in-process mode runs the very same steps as the stage processes, so its wire bytes agree."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from lanepilot.base.protocol import position_to_value
from tests.pipeline import TestPty


def test_in_process_run_drives_the_same_wire_format(tmp_path: Path) -> None:
    pty = TestPty(tmp_path / "tty")
    trace = tmp_path / "trace.jsonl"
    try:
        result = subprocess.run(
            # 30 fps, the synthetic road's own rate: its sweep is stated in frames (8 s at 30 fps), so at 60 fps
            # it would sweep twice as fast a second, and the tracker's noises are stated per second.
            [sys.executable, "-m", "lanepilot.cli", "run", "--in-process", "--quiet", "--frames", "240", "--fps", "30",
             "--serial", str(pty.link), "--armed", "--set", "serial.ready_timeout_s=0", "--trace", str(trace)],
            capture_output=True, text=True, timeout=120)
        pty.wait_for(lambda v: v and v[-1][1] == 0, 5)
    finally:
        pty.close()
    assert result.returncode == 0, result.stderr
    import json

    records = [json.loads(line) for line in trace.read_text().splitlines()]
    assert len(records) == 240
    driving = [r for r in records if not r["stop"]]
    errors = sorted(abs(r["value"] - position_to_value(r["truth_center"] * 320, 320)) for r in driving)
    assert errors[int(0.95 * len(errors))] <= 2
    wire = [v for _, v in pty.snapshot()]
    assert wire[-1] == 0 and max(wire) >= 70
    remaining = iter(wire)
    assert all(r["value"] in remaining for r in records if r["sent"])
