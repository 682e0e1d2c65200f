"""Contract tests through a real ``lanepilot run``: the launcher, real stage processes, a pty as the car's port.

The capture stage imports the picamera2 stand-in (through PYTHONPATH); a camera that fails must give the user
one line, no traceback, and leave a stop as the last value on the wire.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from lanepilot.stages.shell import EXIT_STARTUP
from tests.contracts.standin import use_standin
from tests.pipeline import Run, TestPty

pytestmark = pytest.mark.slow


def _camera_lines(err: str) -> list[str]:
    return [line for line in err.splitlines() if "Raspberry Pi camera" in line]


def test_a_camera_that_stalls_mid_run_ends_it_with_one_line_and_a_stop(tmp_path: Path, pty: TestPty,
                                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    record = tmp_path / "picamera2.jsonl"
    use_standin(monkeypatch, scene="road", stall_after=150, record=str(record))
    run = Run(tmp_path, "--source", "picamera", "--fps", "30", serial=pty)
    try:
        code = run.wait(120)
    finally:
        run.close()
    err = run.stderr()
    assert code == EXIT_STARTUP, f"exit code {code}\n{err}"
    lines = _camera_lines(err)
    assert len(lines) == 1 and "stopped delivering frames: no frame within 2 s" in lines[0], err
    assert "Traceback" not in err, err
    assert pty.drain(), "the port kept receiving after the run ended"
    wire = [v for _, v in pty.snapshot()]
    assert any(v != 0 for v in wire), "the car never drove on the stand-in's road: the test would prove nothing"
    assert wire[-1] == 0, "the last value on the wire must be a stop"
    calls = [json.loads(line) for line in record.read_text().splitlines()]
    (configured,) = [c[1] for c in calls if c[0] == "configure"]
    assert configured["main"]["size"] == [640, 480] and configured["main"]["format"] == "RGB888"
    assert configured["controls"]["FrameDurationLimits"] == [33333, 33333]
    assert [c[0] for c in calls][-2:] == ["stop", "close"]


@pytest.mark.parametrize(("scenario", "needle"), [
    ({"cameras": 0}, "no Raspberry Pi camera found"),
    ({"busy": True}, "Raspberry Pi camera did not open"),
])
def test_a_camera_that_cannot_open_is_one_line_and_a_stop(tmp_path: Path, pty: TestPty,
                                                          monkeypatch: pytest.MonkeyPatch, scenario: dict,  # type: ignore[type-arg]
                                                          needle: str) -> None:
    use_standin(monkeypatch, **scenario)
    run = Run(tmp_path, "--source", "picamera", serial=pty)
    try:
        code = run.wait(90)
    finally:
        run.close()
    err = run.stderr()
    assert code == EXIT_STARTUP, f"exit code {code}\n{err}"
    assert any(needle in line for line in err.splitlines()), err
    assert "Traceback" not in err, err
    assert pty.drain()
    wire = [v for _, v in pty.snapshot()]
    assert wire and set(wire) == {0}, f"a run without a camera may only send stops: {wire}"
