"""MCAP recording of real runs: every message decodes (ours and Foxglove's ROS 1 decoder), counts and order match."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros1.decoder import DecoderFactory

from lanepilot.base.codec import STAGES
from lanepilot.base.messages import Stats
from lanepilot.launch.recording import read_messages, read_metadata
from tests.pipeline import Run

pytestmark = pytest.mark.slow

FRAMES = 45
CHAIN = ("frames", "edges", "lanes", "steering", "decisions")


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Run]:
    tmp = tmp_path_factory.mktemp("rec")
    out = tmp / "run.mcap"
    run = Run(tmp, "--frames", str(FRAMES), "--fps", "15", "--record", str(out), "--record-images")
    try:
        assert run.wait(120) == 0, run.stderr()
    finally:
        run.close()
    return out, run


def test_recording_decodes_with_counts_and_order_of_the_run(recorded: tuple[Path, Run]) -> None:
    out, run = recorded
    records = list(read_messages([out]))
    by_topic: dict[str, list[int]] = {}
    for rec in records:
        by_topic.setdefault(rec.topic.name, []).append(rec.decode().header.frame_id)
    assert by_topic["frames"] == list(range(1, FRAMES + 1)), "every captured frame, in order"
    last_capture = [rec for rec in records if rec.key.endswith("stats/capture")][-1]
    assert Stats.decode(last_capture.wire).json and b'"frames": %d' % FRAMES in Stats.decode(last_capture.wire).json
    for topic in CHAIN[1:]:
        ids = by_topic[topic]
        assert ids == sorted(set(ids)) and set(ids) <= set(by_topic["frames"]), topic
    assert by_topic["steering"] == by_topic["decisions"], "serial decides once per steering message"
    assert len(by_topic["decisions"]) == len(run.trace_records()), "the trace holds a line per decision"
    decisions = {r.decode().header.frame_id: r.decode() for r in records if r.topic.name == "decisions"}
    for frame, decision in decisions.items():
        stamps = decision.header.stamps
        assert decision.header.capture_ns <= stamps[0] <= stamps[1] <= stamps[2] <= stamps[3] <= stamps[4], frame
    by_time = [r.log_time_ns for r in records]
    assert by_time == sorted(by_time), "the file reads back in receive order"
    meta = read_metadata([out])
    assert meta["config"]["vehicle"] == run.vehicle and meta["source"] == "synthetic"


def test_every_channel_decodes_with_foxglove_ros1_decoder(recorded: tuple[Path, Run]) -> None:
    out, _ = recorded
    seen: dict[str, int] = {}
    with out.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        for schema, _channel, _message, decoded in reader.iter_decoded_messages():
            assert schema is not None and schema.encoding == "ros1msg"
            assert schema.name == "sensor_msgs/CompressedImage" or decoded.magic == b"LP"
            seen[schema.name] = seen.get(schema.name, 0) + 1
            if schema.name == "lanepilot/Frame":
                assert len(decoded.pixels) == decoded.width * decoded.height * decoded.channels
            if schema.name == "lanepilot/SerialDecision":
                assert decoded.stamp_serial >= decoded.stamp_tracking >= decoded.stamp_capture > 0
            if schema.name == "lanepilot/Stats":
                assert decoded.json.startswith("{")
            if schema.name == "sensor_msgs/CompressedImage":
                image = cv2.imdecode(np.frombuffer(decoded.data, np.uint8), cv2.IMREAD_COLOR)
                assert decoded.format == "jpeg" and image.shape == (240, 320, 3)
                assert _channel.topic.endswith("camera/frame/jpeg") and 1 <= decoded.header.seq <= FRAMES
    assert {"lanepilot/Frame", "lanepilot/Edges", "lanepilot/Lanes", "lanepilot/Steering",
            "lanepilot/SerialDecision", "lanepilot/Stats"} <= set(seen)
    assert seen["sensor_msgs/CompressedImage"] == FRAMES, "a Foxglove image for every frame"
    assert sum(seen.values()) == summary.statistics.message_count


def test_record_command_splits_and_caps_disk_use(tmp_path: Path) -> None:
    run = Run(tmp_path, "--fps", "30")
    out = tmp_path / "long.mcap"
    try:
        run.wait_up()
        subprocess.run([sys.executable, "-m", "lanepilot.cli", "record", str(out), "--vehicle", run.vehicle,
                        "--router", f"tcp/127.0.0.1:{run.port}", "--duration", "4", "--split", "1M",
                        "--max-size", "3M", "--compression", "none"], check=True, timeout=60,
                       capture_output=True)
    finally:
        run.stop()
        run.close()
    parts = sorted(tmp_path.glob("long-*.mcap"))
    indices = [int(p.stem.split("-")[1]) for p in parts]
    assert len(parts) >= 2 and indices[0] > 0, "split into parts, and the oldest deleted to stay under --max-size"
    assert indices == list(range(indices[0], indices[0] + len(parts))), "only the newest parts are kept"
    kept = sum(p.stat().st_size for p in parts)
    # A part is deleted only while the total is over 3 MiB, and a deleted part held at most about 1 MiB,
    # so what is kept is over 3 - 1 MiB less a part's closing slack, and never much over the cap.
    assert 1.5 * 2**20 < kept <= 3 * 2**20 + 2**20, kept
    frames = 0
    for part in parts:
        records = list(read_messages([part]))
        assert records, part
        frames += sum(r.topic.name == "frames" for r in records)
    assert frames > 0
    for part in parts[:-1]:
        assert part.stat().st_size >= 2**20


def test_run_record_refuses_in_process(tmp_path: Path) -> None:
    result = subprocess.run([sys.executable, "-m", "lanepilot.cli", "run", "--in-process", "--frames", "5",
                             "--record", str(tmp_path / "x.mcap")], capture_output=True, text=True, timeout=60)
    assert result.returncode == 2 and "--in-process" in result.stderr


def test_stage_order_in_header_matches_recording_schema() -> None:
    from lanepilot.base.messages import Frame
    from lanepilot.launch.recording import ros1_schema

    text = ros1_schema(Frame.SPEC)
    assert [line.split()[1] for line in text.splitlines()[1:] if line][6:11] == [f"stamp_{s}" for s in STAGES]
    assert "uint8[] pixels" in text
