"""Live parameters: the config loader's checks, TOML write-back, PID config frames, and a change mid-run."""

from __future__ import annotations

import re
import subprocess
import sys
import time
from pathlib import Path

import pytest
import zenoh

from lanepilot.base.config import ConfigError, HoughParams, SerialConfig, load_config
from lanepilot.base.messages import Lanes
from lanepilot.base.protocol import crc16
from lanepilot.base.schema.pid import PidParams
from lanepilot.bus.session import open_stage_session
from lanepilot.bus.topics import LANES
from lanepilot.stages.paramserver import validated
from lanepilot.stages.serial.stage import SerialStage
from lanepilot.tools.params import toml_set
from tests.pipeline import Run, TestPty

CONFIG_FRAME = re.compile(rb"!([0-9A-F]{2})([A-Z])(-?[0-9.]+)([0-9A-F]{4})\n")


def _config_frames(raw: bytes) -> list[tuple[str, str]]:
    out = []
    for seq, key, value, crc in CONFIG_FRAME.findall(raw):
        assert int(crc, 16) == crc16(seq + key + value), "config frame CRC"
        out.append((key.decode(), value.decode()))
    return out


@pytest.mark.parametrize(("section", "updates", "needle"), [
    ("hough", {"threshold": 0}, "threshold must be >= 1"),
    ("hough", {"threshold": "abc"}, "expected an integer"),
    ("hough", {"left_band_deg": [10, 5]}, "left_band_deg"),
    ("tracking", {"smoothing": "median"}, "expected one of"),
    ("hough", {"no_such_key": 1}, "unknown key"),
    ("pid", {"kp": 5000.0}, "kp must be in 0..1000"),
])
def test_live_changes_are_checked_like_the_config_file(section: str, updates: dict, needle: str,  # type: ignore[type-arg]
                                                       tmp_path: Path) -> None:
    current = getattr(load_config(), section)
    with pytest.raises(ConfigError) as live:
        validated(section, current, updates)
    assert needle in str(live.value)
    key, value = next(iter(updates.items()))
    path = tmp_path / "c.toml"
    path.write_text(toml_set("", section, key, value))
    with pytest.raises(ConfigError) as loaded:
        load_config(path)
    assert needle in str(loaded.value), "the same words as the loader"


def test_a_valid_change_keeps_the_rest() -> None:
    new = validated("hough", HoughParams(), {"threshold": 40, "right_band_deg": [20, 50]})
    assert new.threshold == 40 and new.right_band_deg == (20.0, 50.0) and new.min_line_length == 15


def test_toml_set_keeps_comments_and_layout(tmp_path: Path) -> None:
    text = ("# my car\nvehicle = \"car\"\n\n[hough]\nthreshold = 20  # tuned on the tape track\n\n"
            "[serial]\nbaud = 9600\n")
    out = toml_set(text, "hough", "threshold", 60)
    out = toml_set(out, "hough", "left_band_deg", [-45.0, -20.0])
    out = toml_set(out, "pid", "kp", 1.25)
    assert "threshold = 60  # tuned on the tape track" in out and out.startswith("# my car\n")
    path = tmp_path / "car.toml"
    path.write_text(out)
    config = load_config(path)
    assert config.hough.threshold == 60 and config.hough.left_band_deg == (-45.0, -20.0)
    assert config.pid.kp == 1.25 and config.serial.baud == 9600
    assert "kp" not in toml_set(out, "pid", "kp", None)


def test_serial_stage_sends_pid_as_config_frames(tmp_path: Path) -> None:
    pty = TestPty(tmp_path / "tty")
    try:
        stage = SerialStage(SerialConfig(port=str(pty.link), ready_timeout_s=0.0, armed=True), 30.0)
        stage.configure(PidParams(kp=1.5, base_pwm=120), None)
        stage.configure(PidParams(kp=1.5, base_pwm=110, kd=0.25), PidParams(kp=1.5, base_pwm=120))
        stage.close()
        pty.wait_for(lambda v: bool(v) and v[-1][1] == 0, 5)
        frames = _config_frames(bytes(pty.raw))
        assert frames == [("P", "1.5"), ("B", "120"), ("D", "0.25"), ("B", "110")]
        assert stage.refuse_pid(PidParams(kp=1.0)) is None
    finally:
        pty.close()


def _segments(session: zenoh.Session, vehicle: str, count: int) -> list[int]:
    got: list[int] = []
    sub = session.declare_subscriber(LANES.key(vehicle), lambda s: got.append(Lanes.decode(s.payload.to_bytes())
                                                                               .n_segments))
    deadline = time.monotonic() + 30
    while len(got) < count and time.monotonic() < deadline:
        time.sleep(0.05)
    sub.undeclare()
    return got[:count]


def _param(run: Run, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "lanepilot.cli", "param", *args, "--vehicle", run.vehicle,
                           "--router", f"tcp/127.0.0.1:{run.port}"], capture_output=True, text=True, timeout=60)


@pytest.mark.slow
def test_param_set_changes_a_running_pipeline_refuses_bad_values_and_saves(tmp_path: Path) -> None:
    config = tmp_path / "car.toml"
    # The paper's pipeline, whose Hough threshold decides how many segments there are.
    config.write_text('preset = "paper"\n[hough]\nthreshold = 15  # ours\n')
    pty = TestPty(tmp_path / "tty")
    run = Run(tmp_path, "--config", str(config), serial=pty)
    try:
        run.wait_up()
        with open_stage_session(run.bus) as session:
            before = _segments(session, run.vehicle, 45)
            refused = _param(run, "set", "hough.threshold=0")
            assert refused.returncode == 2 and "threshold must be >= 1" in refused.stderr, refused.stderr
            assert _param(run, "get", "hough.threshold").stdout == "hough.threshold = 15\n"
            changed = _param(run, "set", "hough.threshold=70", "pid.kp=1.5", "--config", str(config), "--save")
            assert changed.returncode == 0, changed.stderr
            assert "hough.threshold = 70  (was 15)" in changed.stdout
            assert "pid.kp = 1.5  (was (unset))" in changed.stdout
            _segments(session, run.vehicle, 5)
            after = _segments(session, run.vehicle, 45)
        assert len(before) == len(after) == 45
        assert sum(after) / len(after) < 0.8 * sum(before) / len(before), (before, after)
        assert _param(run, "get", "hough.threshold", "pid.kp").stdout == "hough.threshold = 70\npid.kp = 1.5\n"
        listed = _param(run, "list")
        assert listed.returncode == 0 and "tracking.smoothing = \"kalman\"" in listed.stdout
        assert {"hough.threshold", "preprocess.canny_low", "pid.kd"} <= set(re.findall(r"^(\S+) =", listed.stdout,
                                                                                      re.M))
        assert ("P", "1.5") in _config_frames(bytes(pty.raw)), "PID gains reach the wire as config frames"
        assert "threshold = 70  # ours" in config.read_text() and load_config(config).pid.kp == 1.5
    finally:
        run.stop()
        run.close()
        pty.close()
