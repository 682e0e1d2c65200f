"""``lanepilot firmware build|flash`` glue, tested without a board or (for errors) without a toolchain."""

from __future__ import annotations

import argparse
import logging
import shutil
from pathlib import Path

import pytest

from lanepilot.firmware import toolchain
from lanepilot.tools import firmware as firmware_cli


def test_flash_command_for_uno(tmp_path: Path) -> None:
    """The avrdude line the Arduino IDE uses for an Uno with optiboot."""
    hex_path = tmp_path / "fw.hex"
    assert toolchain.flash_command("/dev/ttyACM0", hex_path) == [
        "avrdude", "-p", "atmega328p", "-c", "arduino", "-P", "/dev/ttyACM0", "-b", "115200", "-D",
        "-U", f"flash:w:{hex_path}:i",
    ]


def test_flash_command_options(tmp_path: Path) -> None:
    cmd = toolchain.flash_command(
        "/dev/ttyUSB1", tmp_path / "a.hex", avrdude="/opt/avrdude", baud=57600,
        config=Path("/etc/avrdude.conf"), verbose=True,
    )
    assert cmd[:4] == ["/opt/avrdude", "-C", "/etc/avrdude.conf", "-v"]
    assert cmd[cmd.index("-b") + 1] == "57600"
    assert cmd[cmd.index("-P") + 1] == "/dev/ttyUSB1"


def test_flash_command_rejects_colon_in_path() -> None:
    """avrdude splits -U on ':'; such a path would silently mean something else."""
    with pytest.raises(ValueError):
        toolchain.flash_command("/dev/ttyACM0", Path("/tmp/a:b.hex"))


def test_flash_dry_run_runs_nothing(tmp_path: Path) -> None:
    hex_path = tmp_path / "fw.hex"
    hex_path.write_text(":00000001FF\n")
    cmd = toolchain.flash("/dev/ttyACM0", hex_path, dry_run=True)
    assert cmd[-1] == f"flash:w:{hex_path}:i"


def test_flash_missing_image_is_one_line(tmp_path: Path) -> None:
    with pytest.raises(toolchain.FirmwareError) as err:
        toolchain.flash("/dev/ttyACM0", tmp_path / "missing.hex")
    assert "\n" not in str(err.value)


def test_build_without_avr_gcc_is_one_clear_line(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    real_which = shutil.which
    monkeypatch.setattr(shutil, "which", lambda name, *a, **k: None if name == "avr-gcc" else real_which(name))
    with pytest.raises(toolchain.FirmwareError) as err:
        toolchain.build(tmp_path)
    msg = str(err.value)
    assert "avr-gcc" in msg and "apt-packages.txt" in msg and "\n" not in msg


def _parse(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="lanepilot")
    firmware_cli.register(parser.add_subparsers(dest="command", required=True))
    return parser.parse_args(argv)


def test_register_adds_build_and_flash() -> None:
    args = _parse(["firmware", "flash", "--port", "/dev/ttyACM0"])
    assert args.port == "/dev/ttyACM0" and args.hex is None and callable(args.func)
    args = _parse(["firmware", "build", "--protocol", "paper"])
    assert args.protocol == "paper" and callable(args.func)
    with pytest.raises(SystemExit):
        _parse(["firmware", "flash"])  # --port is required


def test_cli_build_error_exit_code(monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture) -> None:
    """A missing toolchain gives exit code 1 and one logged line, not a traceback."""
    real_which = shutil.which
    monkeypatch.setattr(shutil, "which", lambda name, *a, **k: None if name == "avr-gcc" else real_which(name))
    args = _parse(["firmware", "build"])
    with caplog.at_level(logging.ERROR, logger="lanepilot.tools.firmware"):
        assert args.func(args) == 1
    errors = [r for r in caplog.records if r.levelno >= logging.ERROR]
    assert len(errors) == 1 and "avr-gcc" in errors[0].getMessage()


def test_cli_flash_dry_run(tmp_path: Path) -> None:
    hex_path = tmp_path / "fw.hex"
    hex_path.write_text(":00000001FF\n")
    args = _parse(["firmware", "flash", "--port", "/dev/ttyACM0", "--hex", str(hex_path), "--dry-run"])
    assert args.func(args) == 0


def test_firmware_sources_are_findable() -> None:
    """The build needs the Makefile and sources next to the module, in a checkout or an install."""
    fw = toolchain.firmware_dir()
    for rel in ("Makefile", "src/lp_protocol.h", "src/lp_config.h", "lanepilot_fw/lanepilot_fw.ino",
                "sim/lp_sim.c", "PROTOCOL.md"):
        assert (fw / rel).is_file(), rel
