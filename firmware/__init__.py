"""lanepilot Arduino firmware: sources, Makefile, simavr harness and protocol spec.

Installed as the package ``lanepilot.firmware`` with its sources as package data, so that
``lanepilot firmware build`` can run ``make`` on them from an installed copy, not only from a checkout.
"""

from pathlib import Path

#: The folder holding the Makefile, ``src/``, ``lanepilot_fw/``, ``host/`` and ``sim/``.
FIRMWARE_DIR: Path = Path(__file__).resolve().parent

#: Package-data globs (relative to this folder) that an install must ship for every make target to work.
#: ``lanepilot_fw/src`` is a symlink for the Arduino IDE only; the Makefile does not need it.
PACKAGE_DATA: list[str] = [
    "Makefile",
    "PROTOCOL.md",
    "README.md",
    "apt-packages.txt",
    "src/*.h",
    "src/*.cpp",
    "host/*.h",
    "host/*.cpp",
    "lanepilot_fw/*.ino",
    "sim/*.c",
    "tests/*.h",
    "tests/*.cpp",
]

__all__ = ["FIRMWARE_DIR", "PACKAGE_DATA"]
