"""A short run of the perf suite: every measurement of every configuration runs and its numbers are sane.

Sane, never fast: p50 <= p99 <= max, drops = frames in - frames out, a PSS for every stage process and
the hub, throughput above zero everywhere, and (as root) PSS <= footprint <= RSS for the PSS and RSS
read with the footprint. No timing bound, so a loaded machine cannot fail it.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from lanepilot.perf.netns import can_run
from lanepilot.perf.procfs import PAGE

pytestmark = [pytest.mark.slow, pytest.mark.timeout(1200)]
SUITE_TIMEOUT_S = 1080
"""About 35 s on a quiet machine and 5 minutes on a loaded one: the bound is for a hung suite, not a slow one."""

STAGES = {"capture", "preprocess", "hough", "tracking", "serial"}
PACINGS = {"max", "30fps", "90fps"}
ZERO_PAGE_MB = PAGE / 2**20
"""pagemap shows the shared zero page present, smaps does not count it: the footprint's one page over RSS."""


def _pipeline_processes(config: str) -> set[str]:
    if config == "in-process":
        return {"launcher"}
    return STAGES | ({"hub-A", "hub-B"} if config == "two-board" else {"hub"})


def _suite(tmp_path: Path, configs: str) -> dict[str, Any]:
    out = tmp_path / "out"
    result = subprocess.run(
        [sys.executable, "-m", "lanepilot.perf", "--quick", "--configs", configs, "--cpus", "0,1", "--out", str(out),
         "--no-plot", "--baseline", str(tmp_path / "no-baseline.json")],
        capture_output=True, text=True, timeout=SUITE_TIMEOUT_S)
    assert result.returncode == 0, result.stderr[-4000:]
    assert (out / "table.md").read_text().count("|") > 20
    return json.loads((out / "results.json").read_text())


def _check_sane(data: dict[str, Any], expected: set[str]) -> None:
    runs = data["runs"]["0,1"]
    assert set(runs) == expected | {"in-process"}
    footprints: dict[str, int] = {}
    for config, by_pacing in runs.items():
        assert set(by_pacing) == PACINGS, config
        for pacing, m in by_pacing.items():
            where = f"{config} {pacing}"
            lat = m["latency"]
            assert 0 < lat["p50_ms"] <= lat["p99_ms"] <= lat["max_ms"], where
            assert m["drops"] == m["frames_in"] - m["frames_out"], where
            assert 0 < m["frames_out"] <= m["frames_in"], where
            assert m["fps_out"] > 0, where
            assert m["first_command_s"] > 0, where
            processes = _pipeline_processes(config)
            assert processes <= set(m["pss_mb"]), where
            assert all(m["pss_mb"][p] > 0 for p in processes), where
            # Pages counted once: at least their PSS, at most their RSS, both read with the footprint's
            # page frames; at any moment of the run, steady or not.
            for pss, footprint, rss in m["footprint_readings"]:
                assert pss <= footprint <= rss + ZERO_PAGE_MB, (where, pss, footprint, rss)
            footprints[config] = footprints.get(config, 0) + len(m["footprint_readings"])
            if m["footprint_mb"] is not None:
                assert m["footprint_pss_mb"] <= m["footprint_mb"] <= m["footprint_rss_mb"] + ZERO_PAGE_MB, where
        assert by_pacing["30fps"]["cpu_ms_per_frame"] > 0, config
        if config != "in-process":
            assert set(by_pacing["30fps"]["bytes_per_msg"]) >= {"frames", "edges", "lanes", "steering"}, config
    if os.geteuid() == 0:
        assert all(footprints.get(config) for config in runs), f"footprints read per configuration: {footprints}"
    for config in expected:
        derived = data["derived"]["0,1"][config]
        assert derived["throughput_ratio"] > 0, config
        assert set(derived["hop_bus_ms_30fps"]) == {"capture>preprocess", "preprocess>hough", "hough>tracking",
                                                    "tracking>serial"}, config


def test_every_measurement_runs_on_one_board(tmp_path: Path) -> None:
    data = _suite(tmp_path, "in-process,router,peer")
    _check_sane(data, {"router", "peer"})
    assert {t["configuration"] for t in data["targets"]} == {"router", "peer"}


@pytest.mark.skipif(can_run() is not None, reason=str(can_run()))
def test_every_measurement_runs_on_two_boards(tmp_path: Path) -> None:
    data = _suite(tmp_path, "in-process,two-board")
    _check_sane(data, {"two-board"})
