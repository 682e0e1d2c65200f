"""deploy/arm64-root.sh, the emulated arm64 install (a release check, run by hand: see deploy/README.md).

The full run needs root, debootstrap, qemu-user-static and binfmt_misc, and takes minutes to hours; these
tests only check what can be checked anywhere: the script is clean shell, explains itself, and refuses bad
arguments before touching anything.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[2] / "deploy" / "arm64-root.sh"


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(["bash", str(SCRIPT), *args], capture_output=True, text=True, check=False, timeout=60)


def test_shellcheck_is_clean() -> None:
    shellcheck = shutil.which("shellcheck")
    if shellcheck is None:
        pytest.skip("shellcheck not installed (apt-get install shellcheck)")
    proc = subprocess.run([shellcheck, "-x", str(SCRIPT)], capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stdout


def test_help_names_the_steps_and_the_exit_codes() -> None:
    proc = _run("--help")
    assert proc.returncode == 0, proc.stderr
    for words in ("debootstrap", "qemu-user-static", "install-pi.sh", "systemd-analyze verify", "lanepilot doctor",
                  "--frames 200", "3 blocked by the environment"):
        assert words in proc.stdout, words


@pytest.mark.parametrize(("args", "needle"), [
    (["--role", "C"], "expected single, A or B"),
    (["--work", "relative/dir"], "absolute path"),
    (["--bogus"], "unknown argument"),
])
def test_bad_arguments_stop_before_anything_runs(args: list[str], needle: str) -> None:
    proc = _run(*args)
    assert proc.returncode == 1 and needle in proc.stderr, proc.stderr
    assert "----" not in proc.stdout, "no step may start"
