"""The firmware's plain C++ core on the host (principle 9), and the AVR build's size against the Uno."""

from __future__ import annotations

import logging
import re
import runpy
import shutil
import subprocess
from pathlib import Path

import pytest

from lanepilot.firmware import toolchain

log = logging.getLogger(__name__)


def test_host_unit_tests_pass(tmp_path: Path) -> None:
    """Parser, PID, mixer, watchdog and 1,000,000-byte fuzz runs, built with -Wall -Wextra -Werror."""
    for tool in ("make", "g++"):
        if shutil.which(tool) is None:
            pytest.skip(f"{tool} not installed")
    proc = subprocess.run(
        ["make", "-C", str(toolchain.firmware_dir()), "host-test", f"BUILD={tmp_path}"],
        capture_output=True, text=True, check=False, timeout=600,
    )
    summary = re.search(r"^(\d+) passed, (\d+) failed$", proc.stdout, re.MULTILINE)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert summary is not None, proc.stdout[-2000:]
    passed, failed = int(summary.group(1)), int(summary.group(2))
    log.info("host firmware tests: %d passed, %d failed", passed, failed)
    assert failed == 0
    assert passed >= 50


def test_avr_build_fits_the_uno(avr_elf: Path) -> None:
    """The sketch links for atmega328p, and its flash and static RAM stay inside the Uno's limits."""
    out = avr_elf.parent.parent
    size = toolchain.read_size(out)
    log.info("AVR build: %s", size)
    assert size.flash_max == 32256 and size.ram_max == 2048
    assert 0 < size.flash <= size.flash_max
    # Static RAM only; leave at least a quarter of the 2 KB for the stack and Serial's buffers' headroom.
    assert 0 < size.ram <= size.ram_max * 3 // 4
    hex_text = avr_elf.with_suffix(".hex").read_text()
    assert hex_text.startswith(":") and hex_text.rstrip().endswith(":00000001FF")


def test_avr_build_paper_default(avr_elf: Path, tmp_path: Path) -> None:
    """The build-time switch to the paper's format also builds."""
    hex_path = toolchain.build(tmp_path, protocol="paper")
    assert hex_path.exists()


def test_package_data_globs_are_enough_to_build(tmp_path: Path) -> None:
    """An install ships only PACKAGE_DATA (no symlink, no build/): every make target must still work."""
    # Read from the file, so this works before the install maps lanepilot.firmware as a package.
    package_data = runpy.run_path(str(toolchain.firmware_dir() / "__init__.py"))["PACKAGE_DATA"]
    for tool in ("make", "avr-gcc", "g++"):
        if shutil.which(tool) is None:
            pytest.skip(f"{tool} not installed")
    src = toolchain.firmware_dir()
    dst = tmp_path / "firmware"
    for pattern in package_data:
        matches = [p for p in src.glob(pattern) if p.is_file()]
        assert matches, f"package-data glob {pattern!r} matches nothing"
        for p in matches:
            target = dst / p.relative_to(src)
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(p, target)
    targets = ["avr", "host-lib"] + (["sim"] if Path("/usr/include/simavr/sim_avr.h").exists() else [])
    proc = subprocess.run(["make", "-C", str(dst), *targets, f"BUILD={tmp_path / 'b'}"],
                          capture_output=True, text=True, check=False, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
