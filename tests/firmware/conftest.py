"""Fixtures for the firmware tests: one AVR build and one simavr harness build per test session.

Each fixture skips with a one-line reason when its toolchain is missing, so a machine without the
Debian packages of firmware/apt-packages.txt still runs everything else.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from lanepilot.firmware import toolchain


@pytest.fixture(scope="session")
def fw_build_root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A private build folder, so tests never touch (or depend on) firmware/build."""
    return tmp_path_factory.mktemp("fw-build")


@pytest.fixture(scope="session")
def avr_elf(fw_build_root: Path) -> Path:
    """The sketch built for the Uno; the ELF is what simavr loads, the .hex what avrdude flashes."""
    for tool in ("make", "avr-gcc", "avr-g++"):
        if shutil.which(tool) is None:
            pytest.skip(f"{tool} not installed (see firmware/apt-packages.txt)")
    if not Path("/usr/share/arduino/hardware/arduino/avr/cores/arduino/Arduino.h").exists():
        pytest.skip("Debian's Arduino core (arduino-core-avr) not installed")
    hex_path = toolchain.build(fw_build_root)
    return hex_path.with_suffix(".elf")


@pytest.fixture(scope="session")
def sim_bin(fw_build_root: Path) -> Path:
    """The simavr harness (firmware/sim/lp_sim.c) linked against libsimavr."""
    if shutil.which("gcc") is None or shutil.which("make") is None:
        pytest.skip("gcc/make not installed")
    if not Path("/usr/include/simavr/sim_avr.h").exists():
        pytest.skip("simavr headers not installed (libsimavr-dev)")
    return toolchain.build_sim(fw_build_root)
