"""Process replay (as openpilot's): each stage re-run on reference recordings must give the recorded outputs.

The references in ``refs/`` were recorded from real runs (``lanepilot run --record``) without their frames,
which are re-read from the same deterministic source at comparison time (``--frames-from``): the synthetic
road, and the Udacity videos of the shared data folder (those skip when the data is absent). The Udacity
references keep no edge maps either, so nothing derived from those frames' pixels is in the repository:
their edges are recomputed by preprocess, and the stages from hough on are compared. The simulator's
reference is a closed-loop run of the CI track (``lanepilot sim --record``), whose frames depend on how
the car drove, so it keeps its edges (our own rendering) and compares from hough on.
``pytest --update-refs`` re-records them; a changed reference must be explained in its commit.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import uuid
from dataclasses import dataclass
from pathlib import Path

import pytest
import zenoh

from lanepilot.bus.session import BusConfig, hub_config_dict, to_zenoh
from lanepilot.launch.recording import read_messages, read_metadata
from tests.conftest import lane_data_dir
from tests.pipeline import free_port

pytestmark = pytest.mark.slow

REFS = Path(__file__).resolve().parent / "refs"
SIM_TRACK = Path(__file__).resolve().parents[1] / "sim" / "tracks" / "ci-short.toml"
ALL_STAGES = "preprocess,hough,tracking,serial"


@dataclass(frozen=True)
class Reference:
    name: str
    source: str
    """``synthetic``, ``sim`` (the simulator's CI track) or a path inside the shared lane data folder."""
    flags: tuple[str, ...]
    stages: str = ALL_STAGES
    """The stages compared; without recorded edges preprocess has nothing to be compared with."""

    @property
    def path(self) -> Path:
        return REFS / f"{self.name}.mcap"

    def source_arg(self) -> str | None:
        """Where the frames are re-read from; the simulator's depend on the drive, so it has none."""
        if self.source == "sim":
            return None
        return self.source if self.source == "synthetic" else str(lane_data_dir() / self.source)

    def available(self) -> bool:
        return self.source in ("synthetic", "sim") or (lane_data_dir() / self.source).is_file()


VIDEO_FLAGS = ("--camera", "dashcam", "--frames", "60", "--fps", "15", "--record-exclude", "frames,stats,edges")
REFERENCES = (
    Reference("synthetic", "synthetic", ("--frames", "90", "--fps", "30", "--record-exclude", "frames,stats")),
    Reference("sim_ci-short", "sim", ("--track", str(SIM_TRACK), "--fps", "6", "--no-video",
                                      "--record-exclude", "frames,sim_camera,stats"), "hough,tracking,serial"),
    Reference("dashcam_solidWhiteRight", "udacity_p1/test_videos/solidWhiteRight.mp4", VIDEO_FLAGS,
              "hough,tracking,serial"),
    Reference("dashcam_solidYellowLeft", "udacity_p1/test_videos/solidYellowLeft_part00.mp4", VIDEO_FLAGS,
              "hough,tracking,serial"),
)


def _record_reference(ref: Reference, tmp: Path) -> None:
    """A real multi-process run recorded without frames or stats. Run from the data folder with a relative
    source, so no machine's path ends up in the file."""
    cwd = lane_data_dir() if ref.source not in ("synthetic", "sim") else tmp
    if ref.source == "sim":
        cmd = [sys.executable, "-m", "lanepilot.cli", "sim", "--out", str(tmp / "sim"), *ref.flags,
               "--record", str(ref.path)]
    else:
        cmd = [sys.executable, "-m", "lanepilot.cli", "run", "--quiet", "--vehicle", f"ref{uuid.uuid4().hex[:6]}",
               "--router", f"tcp/127.0.0.1:{free_port()}", "--source", ref.source, *ref.flags,
               "--record", str(ref.path)]
    env = {**os.environ, "XDG_RUNTIME_DIR": str(tmp), "PYTHONPATH": str(Path(__file__).resolve().parents[2])}
    result = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=180)
    assert result.returncode == 0, result.stderr


def _compare(recording: Path, report: Path, *extra: str, stages: str = ALL_STAGES,
             frames_from: str | None = None) -> tuple[int, list[dict]]:  # type: ignore[type-arg]
    cmd = [sys.executable, "-m", "lanepilot.cli", "replay", str(recording), "--stages", stages, "--compare",
           "--report", str(report), *extra]
    if frames_from:
        cmd += ["--frames-from", frames_from]
    result = subprocess.run(cmd, capture_output=True, text=True, timeout=180)
    assert "Traceback" not in result.stderr, result.stderr
    return result.returncode, json.loads(report.read_text())


@pytest.mark.parametrize("ref", REFERENCES, ids=[r.name for r in REFERENCES])
def test_stages_reproduce_reference_recording(ref: Reference, tmp_path: Path, request: pytest.FixtureRequest) -> None:
    if not ref.available():
        pytest.skip(f"{ref.source} not found under {lane_data_dir()}")
    if request.config.getoption("--update-refs"):
        REFS.mkdir(exist_ok=True)
        _record_reference(ref, tmp_path)
    assert ref.path.is_file(), f"missing reference {ref.path}; make it with pytest --update-refs"
    code, report = _compare(ref.path, tmp_path / "report.json", frames_from=ref.source_arg(), stages=ref.stages)
    by_stage = {r["stage"]: r for r in report}
    for stage in ref.stages.split(","):
        assert by_stage[stage]["compared"] >= 10, by_stage[stage]
        assert by_stage[stage]["ok"], by_stage[stage]
    assert code == 0
    if "preprocess" not in ref.stages and ref.source_arg() is not None:
        cmd = [sys.executable, "-m", "lanepilot.cli", "replay", str(ref.path), "--stages", ALL_STAGES, "--compare",
               "--frames-from", ref.source_arg()]
        refused = subprocess.run(cmd, capture_output=True, text=True, timeout=180)
        assert refused.returncode == 2 and "preprocess cannot be compared" in refused.stderr, refused.stderr
        assert "Traceback" not in refused.stderr


def test_a_changed_parameter_fails_the_comparison_of_its_stage_only(tmp_path: Path) -> None:
    ref = REFERENCES[0]
    # The default detector votes with every pixel, so its segment threshold is not one of its parameters;
    # the orientation a pixel may vote within is.
    code, report = _compare(ref.path, tmp_path / "report.json", "--set", "hough.orientation_tolerance_deg=5",
                            stages="hough,tracking")
    by_stage = {r["stage"]: r for r in report}
    assert code == 1
    assert not by_stage["hough"]["ok"] and by_stage["hough"]["differences"]
    assert by_stage["tracking"]["ok"], "tracking is fed the recorded lanes, so it still matches"
    code, report = _compare(ref.path, tmp_path / "report2.json", "--set", "tracking.smoothing=\"paa\"",
                            stages="tracking")
    assert code == 1 and {d["field"] for d in report[0]["differences"]} & {"smoothing", "position"}


def test_tolerance_decides(tmp_path: Path) -> None:
    ref = REFERENCES[0]
    args = ("--set", "tracking.measurement_std_px=3.01")
    code, report = _compare(ref.path, tmp_path / "tight.json", *args, stages="tracking")
    assert code == 1, "a tiny change of a Kalman noise moves the positions beyond 1e-4 px"
    code, report = _compare(ref.path, tmp_path / "loose.json", *args, "--tolerance", "float=5", stages="tracking")
    assert code == 0, report


def test_replay_publishes_recorded_order_without_the_outputs_of_replayed_stages(tmp_path: Path) -> None:
    ref = REFERENCES[0]
    port = free_port()
    vehicle = f"rp{uuid.uuid4().hex[:6]}"
    recorded: dict[str, list[int]] = {}
    for rec in read_messages([ref.path]):
        recorded.setdefault(rec.topic.name, []).append(rec.decode().header.frame_id)
    received: dict[str, list[int]] = {}
    router = zenoh.open(to_zenoh(hub_config_dict(BusConfig(router_endpoint=f"tcp/127.0.0.1:{port}"))))
    try:
        from lanepilot.launch.recording import topic_for_key

        def on_sample(sample: zenoh.Sample) -> None:
            found = topic_for_key(str(sample.key_expr))
            assert found is not None
            msg = found[1].message.decode(sample.payload.to_bytes())
            received.setdefault(found[1].name, []).append(msg.header.frame_id)

        sub = router.declare_subscriber(f"lanepilot/{vehicle}/**", on_sample)
        result = subprocess.run([sys.executable, "-m", "lanepilot.cli", "replay", str(ref.path), "--stages",
                                 "hough,tracking", "--vehicle", vehicle, "--router",
                                 f"tcp/127.0.0.1:{port}"], capture_output=True, text=True, timeout=120)
        assert result.returncode == 0, result.stderr
        sub.undeclare()
    finally:
        router.close()
    assert "lanes" not in received and "steering" not in received, "outputs of replayed stages must not be published"
    for topic in ("edges", "decisions"):
        got = received[topic]
        assert got == sorted(set(got)) and set(got) <= set(recorded[topic]), f"{topic}: recorded order"
        assert len(got) >= 0.9 * len(recorded[topic]), f"{topic}: {len(got)} of {len(recorded[topic])} (drop policy)"
    assert "stats" not in received and "control" not in received


def test_as_fast_as_possible_replay_of_a_command_topic_loses_nothing(tmp_path: Path) -> None:
    ref = REFERENCES[0]
    recorded = [r.decode().header.frame_id for r in read_messages([ref.path]) if r.topic.name == "steering"]
    port = free_port()
    vehicle = f"rp{uuid.uuid4().hex[:6]}"
    got: list[int] = []
    router = zenoh.open(to_zenoh(hub_config_dict(BusConfig(router_endpoint=f"tcp/127.0.0.1:{port}"))))
    try:
        from lanepilot.base.messages import Steering

        sub = router.declare_subscriber(f"lanepilot/{vehicle}/tracking/steering",
                                        lambda s: got.append(Steering.decode(s.payload.to_bytes()).header.frame_id))
        result = subprocess.run([sys.executable, "-m", "lanepilot.cli", "replay", str(ref.path), "--topics", "steering",
                                 "--as-fast-as-possible", "--vehicle", vehicle, "--router", f"tcp/127.0.0.1:{port}"],
                                capture_output=True, text=True, timeout=120)
        assert result.returncode == 0, result.stderr
        sub.undeclare()
    finally:
        router.close()
    assert got == recorded, "a command topic is reliable: every message, in order"


def test_reference_metadata_holds_no_machine_paths() -> None:
    committed = [ref for ref in REFERENCES if ref.path.is_file()]
    assert committed, "no reference recording to check"
    for ref in committed:
        meta = read_metadata([ref.path])
        assert not meta["config"]["capture"]["source"].startswith("/"), meta["config"]["capture"]
