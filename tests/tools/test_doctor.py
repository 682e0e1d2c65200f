"""``lanepilot doctor`` on this machine: plain words for what is missing, and a firmware answering on a pty."""

from __future__ import annotations

import os
import subprocess
import sys
import threading
from pathlib import Path

from tests.pipeline import TestPty, free_port


def _doctor(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "lanepilot.cli", "doctor", "--router",
                           f"tcp/127.0.0.1:{free_port()}", *args], capture_output=True, text=True, timeout=120)


def _lines(out: str) -> dict[str, str]:
    return {line.split()[1]: line for line in out.splitlines() if len(line.split()) > 1 and line[:4].strip() in (
        "ok", "warn", "FAIL", "skip")}


def test_doctor_passes_on_this_machine_with_the_built_in_source() -> None:
    result = _doctor()
    lines = _lines(result.stdout)
    assert result.returncode == 0, result.stdout
    assert lines["source"].startswith("ok") and "640x480" in lines["source"]
    assert lines["serial"].startswith("skip") and "virtual port" in lines["serial"]
    assert {"python", "hub", "clock", "memory", "shm", "governor", "pi", "link"} <= set(lines)
    assert result.stdout.rstrip().endswith("all good")


def test_doctor_names_what_is_missing_with_a_fix(tmp_path: Path) -> None:
    result = _doctor("--serial", str(tmp_path / "ttyNOPE"), "--source", str(tmp_path / "nothing.mp4"))
    lines = _lines(result.stdout)
    assert result.returncode == 1
    assert lines["serial"].startswith("FAIL") and "does not exist" in lines["serial"] and "fix: plug" in lines["serial"]
    assert lines["source"].startswith("FAIL") and "not found" in lines["source"] and "fix:" in lines["source"]
    assert "2 problems found" in result.stdout and "Traceback" not in result.stderr


def test_doctor_hears_the_firmware_and_reports_silence(tmp_path: Path) -> None:
    pty = TestPty(tmp_path / "tty")
    stop = threading.Event()

    def firmware() -> None:
        while not stop.wait(0.1):
            if pty.raw:
                os.write(pty.master, b"LP READY 0.1.0 framed\n")

    speaker = threading.Thread(target=firmware, daemon=True)
    speaker.start()
    try:
        answered = _doctor("--serial", str(pty.link))
    finally:
        stop.set()
        speaker.join()
        pty.close()
    assert "LP READY 0.1.0 framed" in _lines(answered.stdout)["serial"], answered.stdout
    assert answered.returncode == 0
    silent_pty = TestPty(tmp_path / "tty2")
    try:
        silent = _doctor("--serial", str(silent_pty.link))
    finally:
        silent_pty.close()
    line = _lines(silent.stdout)["serial"]
    assert silent.returncode == 1 and "no lanepilot firmware answered" in line and "lanepilot firmware flash" in line
