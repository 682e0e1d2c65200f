"""The CI soaks: three minutes of the real pipeline with chaos, on one board and on two, judged on what
reached the board.

Every fault kind of the single-board schedule comes up in three minutes (the bag holds each once), and
each must end in a stop within 250 ms where it takes steering away, and in commands again within 2 s
of its recovery; nothing unsafe may reach the board, and nothing of the run may be left behind.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from lanepilot.perf.netns import can_run
from lanepilot.perf.soak.faults import fault_bag

MINUTES = 3


def _soak(out: Path, *flags: str) -> dict[str, Any]:
    if shutil.which("g++") is None:
        pytest.skip("g++ not installed: the soak's board runs the firmware's host build")
    result = subprocess.run([sys.executable, "-m", "lanepilot.cli", "soak", "--minutes", str(MINUTES), "--chaos",
                             "--seed", "1", "--out", str(out), *flags], capture_output=True, text=True,
                            timeout=MINUTES * 60 + 420)
    report = out / "soak.md"
    assert report.exists(), result.stderr[-4000:]
    assert result.returncode == 0, report.read_text() + result.stderr[-3000:]
    data: dict[str, Any] = json.loads((out / "soak.json").read_text())
    return data


def _every_fault_ended_well(data: dict[str, Any], two_boards: bool) -> None:
    faults = data["faults"]
    kinds = {f["name"].partition(":")[0] for f in faults}
    assert kinds >= {kind for kind, _ in fault_bag(two_boards=two_boards)}, kinds
    assert all(f["ok"] for f in faults), [f for f in faults if not f["ok"]]
    stops = [f["stop_ms"] for f in faults if f["needs_stop"]]
    assert stops and all(s is not None and s <= 250 for s in stops)
    assert all(f["resume_ms"] is not None and f["resume_ms"] <= 2000 for f in faults)
    assert data["summary"]["unsafe_events"] == 0


@pytest.mark.slow
def test_three_minutes_of_chaos_end_every_fault_in_a_stop_and_a_recovery(tmp_path: Path) -> None:
    data = _soak(tmp_path / "soak")
    _every_fault_ended_well(data, two_boards=False)
    assert (tmp_path / "soak" / "soak.png").stat().st_size > 10_000


@pytest.mark.slow
def test_three_minutes_of_chaos_on_two_boards_with_link_cuts(tmp_path: Path) -> None:
    if (reason := can_run()) is not None:
        pytest.skip(f"two emulated boards: {reason}")
    data = _soak(tmp_path / "soak", "--boards", "2")
    _every_fault_ended_well(data, two_boards=True)
    assert {"link-cut", "throttle", "kill-hub"} <= {f["name"].partition(":")[0] for f in data["faults"]}
