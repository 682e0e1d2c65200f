"""Build and flash the Arduino firmware: ``make`` on ``firmware/Makefile`` (avr-gcc against Debian's
Arduino core) and ``avrdude``, so the CLI, CI and a person at a shell run the same build. A missing tool
is one clear line (``FirmwareError``), not a traceback.
"""

from __future__ import annotations

import logging
import os
import re
import shutil
import subprocess
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from lanepilot.firmware import FIRMWARE_DIR

log = logging.getLogger(__name__)

#: Uno defaults, as the Arduino IDE flashes it (optiboot at 115200 baud).
UNO_MCU = "atmega328p"
UNO_PROGRAMMER = "arduino"
UNO_BAUD = 115200

APT_HINT = "install the Debian packages in firmware/apt-packages.txt"


class FirmwareError(RuntimeError):
    """A build or flash step failed; the message is one line meant for the user."""


def firmware_dir() -> Path:
    """Where the firmware sources are: this package's folder, in a checkout and an install alike."""
    return FIRMWARE_DIR


def default_build_dir() -> Path:
    """``firmware/build`` when writable (a checkout), else a per-user cache (a read-only install)."""
    fw = firmware_dir()
    if os.access(fw, os.W_OK):
        return fw / "build"
    cache = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return cache / "lanepilot" / "firmware"


def _require(tool: str, what: str) -> str:
    path = shutil.which(tool)
    if path is None:
        raise FirmwareError(f"{tool} not found, needed to {what}: {APT_HINT}")
    return path


def _first_error(proc: subprocess.CompletedProcess[str]) -> str:
    """The most telling line of a failed tool's output: its first error line, else its last line."""
    lines = [x.strip() for x in (proc.stderr + "\n" + proc.stdout).splitlines() if x.strip()]
    for line in lines:
        if re.search(r"error|cannot|can't|not found|no such", line, re.IGNORECASE):
            return line
    return lines[-1] if lines else "no output"


def _make(target: str, out_dir: Path, extra: Sequence[str] = ()) -> str:
    make = _require("make", f"build the firmware target '{target}'")
    cmd = [make, "-C", str(firmware_dir()), target, f"BUILD={out_dir}", *extra]
    log.debug("running %s", " ".join(cmd))
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise FirmwareError(f"make {target} failed (exit {proc.returncode}): {_first_error(proc)}")
    return proc.stdout


@dataclass(frozen=True)
class SizeReport:
    """Static flash and RAM use of the ELF against the Uno's limits."""

    flash: int
    flash_max: int
    ram: int
    ram_max: int

    def __str__(self) -> str:
        return (
            f"flash {self.flash}/{self.flash_max} B ({100 * self.flash / self.flash_max:.0f}%), "
            f"RAM {self.ram}/{self.ram_max} B ({100 * self.ram / self.ram_max:.0f}%) static"
        )


def read_size(out_dir: Path) -> SizeReport:
    """Parse ``avr/size.txt`` written by ``make avr`` (``flash=N flash_max=N ram=N ram_max=N``)."""
    text = (out_dir / "avr" / "size.txt").read_text()
    fields = dict(re.findall(r"(\w+)=(\d+)", text))
    return SizeReport(*(int(fields[k]) for k in ("flash", "flash_max", "ram", "ram_max")))


def build(out_dir: Path | None = None, *, protocol: str = "framed") -> Path:
    """Build the Uno firmware and return the ``.hex``; ``out_dir`` is the build root (``avr/`` inside).

    ``protocol`` is the build-time default wire format (``framed`` or ``paper``); a jumper on the board
    can still select ``paper`` (see firmware/src/lp_config.h).
    """
    if protocol not in ("framed", "paper"):
        raise ValueError(f"protocol must be 'framed' or 'paper', not {protocol!r}")
    _require("avr-gcc", "build the firmware")
    out = (out_dir or default_build_dir()).resolve()
    out.mkdir(parents=True, exist_ok=True)
    _make("avr", out, [f"PROTOCOL={protocol}"])
    hex_path = out / "avr" / "lanepilot_fw.hex"
    log.info("built %s: %s", hex_path, read_size(out))
    return hex_path


def build_sim(out_dir: Path | None = None) -> Path:
    """Build the simavr harness and return its executable (``sim/lp_sim`` under ``out_dir``)."""
    _require("gcc", "build the simavr harness")
    out = (out_dir or default_build_dir()).resolve()
    out.mkdir(parents=True, exist_ok=True)
    if not Path("/usr/include/simavr/sim_avr.h").exists() and shutil.which("pkg-config") is None:
        raise FirmwareError(f"simavr headers not found: {APT_HINT}")
    _make("sim", out)
    return out / "sim" / "lp_sim"


def build_host_lib(out_dir: Path | None = None) -> Path:
    """Build the firmware core as a host shared library (``host/liblpcore.so``) and return its path."""
    _require("g++", "build the firmware core for the host")
    out = (out_dir or default_build_dir()).resolve()
    out.mkdir(parents=True, exist_ok=True)
    _make("host-lib", out)
    return out / "host" / "liblpcore.so"


def flash_command(
    port: str,
    hex_path: Path,
    *,
    avrdude: str = "avrdude",
    mcu: str = UNO_MCU,
    programmer: str = UNO_PROGRAMMER,
    baud: int = UNO_BAUD,
    config: Path | None = None,
    verbose: bool = False,
) -> list[str]:
    """The avrdude command line that flashes ``hex_path`` to an Uno on ``port``.

    ``-D`` skips the chip erase, as the Arduino IDE does: the bootloader erases pages as it writes.
    """
    if ":" in str(hex_path):
        # avrdude splits -U on ':'; such a path would be read as another memory operation.
        raise ValueError(f"hex path must not contain ':' (avrdude -U syntax): {hex_path}")
    cmd = [avrdude]
    if config is not None:
        cmd += ["-C", str(config)]
    if verbose:
        cmd.append("-v")
    cmd += ["-p", mcu, "-c", programmer, "-P", port, "-b", str(baud), "-D", "-U", f"flash:w:{hex_path}:i"]
    return cmd


def flash(
    port: str,
    hex_path: Path | None = None,
    *,
    dry_run: bool = False,
    avrdude: str = "avrdude",
    baud: int = UNO_BAUD,
) -> list[str]:
    """Flash the firmware (building it first when no ``hex_path`` is given); returns the command run.

    Opening the port resets the Uno into its bootloader, so no button press is needed.
    """
    hex_file = hex_path if hex_path is not None else build()
    if not hex_file.exists():
        raise FirmwareError(f"no firmware image at {hex_file}: run 'lanepilot firmware build' first")
    cmd = flash_command(port, hex_file, avrdude=avrdude, baud=baud)
    if dry_run:
        log.info("would run: %s", " ".join(cmd))
        return cmd
    cmd[0] = _require(cmd[0], "flash the board")
    log.info("flashing %s to %s", hex_file.name, port)
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise FirmwareError(f"avrdude failed on {port} (exit {proc.returncode}): {_first_error(proc)}")
    log.info("flashed %s", port)
    return cmd


