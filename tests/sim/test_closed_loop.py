"""``lanepilot sim`` end to end: real stage processes over Zenoh, the serial stage on the world's pty,
the firmware's host build on the simulated clock. Lockstep throughout; no assertion on wall time.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from lanepilot.sim.video import VIDEO_FILE

pytestmark = [pytest.mark.slow, pytest.mark.timeout(900)]

TRACKS = Path(__file__).resolve().parent / "tracks"
STOP_AFTER_FRAMES = 8


def run_sim(tmp: Path, label: str, *args: str) -> tuple[int, dict[str, Any], list[dict[str, Any]], str]:
    out = tmp / label
    cmd = [sys.executable, "-m", "lanepilot.cli", "sim", "--out", str(out), *args]
    env = {**os.environ, "XDG_RUNTIME_DIR": str(tmp)}
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600, env=env, check=False)
    summary_path = out / "summary.json"
    assert summary_path.exists(), proc.stderr[-4000:]
    records = [json.loads(line) for line in (out / "frames.jsonl").read_text().splitlines()]
    return proc.returncode, json.loads(summary_path.read_text()), records, proc.stderr


def _trajectory(records: list[dict[str, Any]]) -> list[tuple[Any, ...]]:
    return [(r["frame"], r["t_s"], r["x"], r["y"], r["psi_deg"], r["value"], r["pwm_left"], r["pwm_right"],
             r["position"]) for r in records]


def test_ci_track_is_driven_within_the_lane_and_the_same_way_twice(tmp_path: Path) -> None:
    """A curve, a gap and a faint stretch: completed, no departure, offset < 10 cm; lockstep repeats."""
    track = str(TRACKS / "ci-short.toml")
    code, first, records, err = run_sim(tmp_path, "first", "--track", track)
    assert code == 0, err[-3000:]
    assert first["completed"] and first["end"] == "finished", first
    assert first["departures"] == 0 and first["max_offset_cm"] < 10.0, first
    assert first["lost_decisions"] == 0, first
    assert first["firmware"]["watchdog_trips"] == 0 and first["firmware"]["crc_errors"] == 0
    assert {VIDEO_FILE, "path.png", "positions.png", "offset.png", "summary.txt", "frames.jsonl"} <= {
        p.name for p in (tmp_path / "first").iterdir()}
    assert (tmp_path / "first" / VIDEO_FILE).stat().st_size > 20_000
    driving = [r for r in records if r["motors_on"]]
    assert len(driving) > 0.9 * len(records), "the car drove the whole way"
    assert all(r["decision"] for r in records), "every frame got its decision (lockstep)"
    assert any(r["left_status"] != "measured" for r in records), "the gap was seen"

    code, second, again, err = run_sim(tmp_path, "second", "--track", track, "--no-video")
    assert code == 0, err[-3000:]
    assert _trajectory(again) == _trajectory(records), "the same track twice gives the same trajectory"
    assert second["max_offset_cm"] == first["max_offset_cm"]


def test_the_default_detector_drives_the_ci_track_on_tiles(tmp_path: Path) -> None:
    """A realistic world (black tape on tiles whose grout runs beside it), the default detector and camera
    model: completed, no departure, and the world it ran in is the one asked for."""
    code, summary, records, err = run_sim(tmp_path, "tiles", "--track", str(TRACKS / "ci-short.toml"),
                                          "--world", "tiles", "--no-video")
    assert code == 0, err[-3000:]
    assert (summary["world"], summary["camera_model"], summary["preset"]) == ("tiles", "pi-v1", "lanepilot")
    assert summary["completed"] and summary["departures"] == 0, summary
    assert summary["both_lanes_measured_frames"] > 0.5 * len(records), summary


def test_without_steering_the_car_leaves_the_lane(tmp_path: Path) -> None:
    code, summary, records, err = run_sim(tmp_path, "nosteer", "--track", str(TRACKS / "ci-short.toml"),
                                          "--no-steer", "--no-video")
    assert code == 3, err[-3000:]
    assert summary["departures"] >= 1 and not summary["completed"], summary
    assert summary["max_offset_cm"] > 20.0
    assert len(records) > 5 and all(r["value"] is not None for r in records[5:]), "the pipeline still ran and decided"


def test_markers_cut_for_a_long_stretch_stop_tracking_after_8_frames_and_the_car(tmp_path: Path) -> None:
    code, summary, records, err = run_sim(tmp_path, "cut", "--track", str(TRACKS / "cut.toml"), "--no-video")
    assert summary["end"] == "stopped" and not summary["completed"], summary
    started = next(i for i, r in enumerate(records) if r["stop"] is False)
    stop_at = next(i for i in range(started, len(records)) if records[i]["stop"])
    last_seen = max(i for i in range(stop_at) if "measured" in (records[i]["left_status"], records[i]["right_status"]))
    assert stop_at - last_seen == STOP_AFTER_FRAMES, (last_seen, stop_at)
    assert records[stop_at]["value"] == 0 and records[stop_at]["reason"] == "stop"
    assert not records[stop_at + 1]["motors_on"], "the firmware stopped the motors on the stop value"
    assert all(r["value"] == 0 for r in records[stop_at:]), "tracking stays stopped with no lane in view"
    assert records[-1]["speed_mps"] < 0.005 and summary["distance_m"] < 6.0
    assert summary["firmware"]["watchdog_trips"] == 0, "a commanded stop, not the watchdog"


def test_a_frozen_serial_stage_is_stopped_by_the_launchers_own_stop(tmp_path: Path) -> None:
    """The serial stage frozen (SIGSTOP) cannot write; the launcher sees it and writes the stop itself, well
    before the firmware's 500 ms watchdog would (the watchdog itself: tests/firmware)."""
    code, summary, records, err = run_sim(tmp_path, "stall", "--track", str(TRACKS / "straight.toml"), "--no-video",
                                          "--fps", "10", "--stall-serial-at", "4", "--decision-timeout", "0.1")
    assert "serial stage (pid" in err and "the launcher writes stops" in err, err[-3000:]
    assert summary["end"] == "stopped", summary
    stalled = [r for r in records if r["t_s"] >= 4.0]
    assert stalled and all(not r["decision"] for r in stalled[1:]), "the frozen stage decided nothing"
    driving_before = [r for r in records if 2.5 < r["t_s"] < 4.0]
    assert driving_before and all(r["motors_on"] for r in driving_before)
    # --decision-timeout is wall time: a loaded machine may lose a decision before the stall too (its
    # keepalive bytes still reach the firmware, so the motors stay on); the ones that came were steering.
    decided = [r for r in driving_before if r["decision"]]
    assert len(decided) >= len(driving_before) / 2 and all(r["value"] not in (None, 0) for r in decided)
    off = next(r["t_s"] for r in records if r["t_s"] >= 4.0 and not r["motors_on"])
    assert off < 4.45, "the launcher's stop, before the firmware's watchdog (500 ms) would"
    assert records[-1]["speed_mps"] < 0.005


def test_a_run_records_to_mcap_and_its_stages_replay_the_same(tmp_path: Path) -> None:
    """``lanepilot sim --record``: every lockstep frame's outputs are in the file, and re-running the
    stages on its recorded inputs gives them back (the simulator's replay reference is made this way)."""
    from lanepilot.launch.recording import read_messages

    mcap = tmp_path / "sim.mcap"
    code, summary, records, err = run_sim(tmp_path, "rec", "--track", str(TRACKS / "straight.toml"), "--fps", "6",
                                          "--no-video", "--record", str(mcap), "--record-exclude", "sim_camera")
    assert code == 0, err[-3000:]
    counts: dict[str, int] = {}
    for message in read_messages([mcap]):
        counts[message.topic.name] = counts.get(message.topic.name, 0) + 1
    assert counts["frames"] == counts["lanes"] == counts["steering"] == len(records), counts
    assert "sim_camera" not in counts
    replay = subprocess.run([sys.executable, "-m", "lanepilot.cli", "replay", str(mcap), "--stages",
                             "preprocess,hough,tracking,serial", "--compare"], capture_output=True, text=True,
                            timeout=300, check=False)
    assert replay.returncode == 0, replay.stderr[-3000:]
    assert replay.stderr.count("-> OK") == 4, replay.stderr[-3000:]


def _decided_for(records: list[dict[str, Any]], i: int, frames: int) -> bool:
    """Whether record ``i`` and the ``frames`` records before it all got their decisions."""
    return all(r["decision"] for r in records[max(0, i - frames):i + 1])


def test_the_real_time_clock_drives_a_straight(tmp_path: Path) -> None:
    """``--clock realtime``: the camera renders on the wall clock and the pipeline runs free. Checked is
    what the clock guarantees however loaded the machine: simulated time never ahead of the wall clock,
    no frame rendered before its time, every frame recorded once and in order, and the lost-decision rule
    (a frame whose decision has not come within a second is recorded without it and counted lost).
    A loaded machine loses frames, so the driving is checked where the decisions came: on every frame
    whose decisions of the second before all arrived the car is in its lane, and such frames must be at
    least half the run, so a loop that decides nothing, or steers wrong, still fails."""
    fps = 10
    code, summary, records, err = run_sim(tmp_path, "realtime", "--track", str(TRACKS / "straight.toml"),
                                          "--no-video", "--clock", "realtime", "--fps", str(fps))
    assert summary["clock"] == "realtime", summary
    assert code == (0 if summary["completed"] and summary["departures"] == 0 else 3), err[-3000:]

    # The clock.
    assert summary["sim_time_s"] <= summary["wall_s"] + 0.1, "simulated time ran ahead of the wall clock"
    assert [r["frame"] for r in records] == list(range(1, summary["frames"] + 1)), "records in frame order"
    early = [r["frame"] for r in records if r["t_s"] * 1000 < round((r["frame"] - 1) * 1000 / fps)]
    assert not early, f"frames rendered before their time: {early}"
    assert summary["frames"] <= fps * (summary["sim_time_s"] + 0.01) + 1, "more frames than the clock allows"

    # The lost-decision rule: counted lost means recorded without a decision; without one means lost,
    # unless the run ended inside the frame's second (3 s here: a loaded machine may stall the last pass).
    undecided = [r for r in records if not r["decision"]]
    assert summary["lost_decisions"] <= len(undecided), summary
    old = [r["frame"] for r in undecided if r["t_s"] < summary["sim_time_s"] - 3.0]
    assert len(old) <= summary["lost_decisions"], f"frames neither decided nor counted lost: {old}"

    # Driving, wherever the decisions came.
    covered = [i for i in range(len(records)) if _decided_for(records, i, fps)]
    assert len(covered) >= 0.5 * len(records), f"decisions came for only {len(covered)} of {len(records)} frames"
    departed = [records[i]["frame"] for i in covered if records[i]["departed"]]
    assert not departed, f"out of the lane with every decision of the second before in: frames {departed}"
    assert summary["completed"] or not _decided_for(records, len(records) - 1, fps), summary
    decided = len(records) - len(undecided)
    assert summary["both_lanes_measured_frames"] >= 0.5 * decided, summary
