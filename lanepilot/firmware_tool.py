"""Build, flash and simulate the Arduino firmware (``lanepilot firmware build|flash``).

The firmware is built by ``firmware/Makefile`` (avr-gcc against Debian's Arduino core), so the CLI, CI
and a person at a shell all run the same build. This module only finds the sources, calls ``make`` and
``avrdude``, and turns a missing tool into one clear line instead of a traceback. It also starts the
simavr harness (``firmware/sim/lp_sim.c``) for tests that run the real ELF.
"""

from __future__ import annotations

import argparse
import ctypes
import logging
import os
import re
import shutil
import subprocess
import tempfile
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

log = logging.getLogger(__name__)

#: Uno defaults, as the Arduino IDE flashes it (optiboot at 115200 baud).
UNO_MCU = "atmega328p"
UNO_PROGRAMMER = "arduino"
UNO_BAUD = 115200

APT_HINT = "install the Debian packages in firmware/apt-packages.txt"


class FirmwareError(RuntimeError):
    """A build or flash step failed; the message is one line meant for the user."""


def firmware_dir() -> Path:
    """Where the firmware sources are: the installed ``lanepilot.firmware`` package or the checkout."""
    try:
        from lanepilot.firmware import FIRMWARE_DIR  # installed layout

        return FIRMWARE_DIR
    except ImportError:
        # Running from a checkout whose install does not map lanepilot.firmware (yet).
        return Path(__file__).resolve().parent.parent / "firmware"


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


# ---- CLI ----------------------------------------------------------------------------------------------


def _cmd_build(args: argparse.Namespace) -> int:
    try:
        hex_path = build(args.out, protocol=args.protocol)
    except FirmwareError as exc:
        log.error("%s", exc)
        return 1
    log.info("firmware image: %s", hex_path)
    return 0


def _cmd_flash(args: argparse.Namespace) -> int:
    try:
        flash(args.port, args.hex, dry_run=args.dry_run)
    except (FirmwareError, ValueError) as exc:
        log.error("%s", exc)
        return 1
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``firmware build`` and ``firmware flash --port PORT``; each sets ``func(args) -> exit code``."""
    fw = subparsers.add_parser("firmware", help="build or flash the Arduino firmware")
    sub = fw.add_subparsers(dest="firmware_command", metavar="{build,flash}")
    sub.required = True
    b = sub.add_parser("build", help="build the Uno firmware with avr-gcc (Debian's Arduino core)")
    b.add_argument("--out", type=Path, default=None, help="build folder (default: firmware/build)")
    b.add_argument("--protocol", choices=("framed", "paper"), default="framed",
                   help="wire format when the board's protocol jumper is open (default: framed)")
    b.set_defaults(func=_cmd_build)
    f = sub.add_parser("flash", help="flash the firmware to an Uno with avrdude")
    f.add_argument("--port", required=True, help="serial port of the board, e.g. /dev/ttyACM0")
    f.add_argument("--hex", type=Path, default=None, help="image to flash (default: build it first)")
    f.add_argument("--dry-run", action="store_true", help="print the avrdude command, do not run it")
    f.set_defaults(func=_cmd_flash)


def main(argv: Sequence[str] | None = None) -> int:
    """Standalone entry point (``python -m lanepilot.firmware_tool``) until the main CLI hooks it up."""
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    parser = argparse.ArgumentParser(prog="lanepilot")
    register(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    return int(args.func(args))


# ---- simavr harness ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class MotorSample:
    """One ``MOT`` line of the harness: motor pin state at a simulated time."""

    t_us: int
    left: int
    right: int
    left_dir: str  # INA, INB as "10" (forward), "01" (reverse), "00" (brake/stop)
    right_dir: str
    left_en: str
    right_en: str

    @classmethod
    def parse(cls, line: str) -> MotorSample:
        f = dict(kv.split("=", 1) for kv in line.split()[1:])
        return cls(int(f["t_us"]), int(f["l"]), int(f["r"]), f["la"] + f["lb"], f["ra"] + f["rb"], f["le"], f["re"])


class SimProcess:
    """The firmware ELF running under ``lp_sim``, its UART on a pty.

    Simulated time (``t_us`` in the harness output) is the clock for anything the firmware times; the wall
    clock is only used for timeouts. With ``speed=1`` the simulator is throttled to real time, so a sender
    pacing itself by the wall clock (the serial stage's keepalive) looks the same to the firmware as on a
    board.
    """

    def __init__(self, sim: Path, elf: Path, *, speed: float = 1.0, paper_jumper: bool = False,
                 link: Path | None = None, extra: Sequence[str] = ()) -> None:
        cmd = [str(sim), "--speed", str(speed), *extra]
        if paper_jumper:
            cmd.append("--paper-jumper")
        if link is not None:
            cmd += ["--link", str(link)]
        cmd.append(str(elf))
        # stderr goes to a file, never a pipe nobody drains (a full pipe would stall the simulation).
        self._stderr = tempfile.TemporaryFile(mode="w+")
        self._proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=self._stderr, text=True)
        self._lines: list[str] = []
        self._stderr_text = ""
        self._cond = threading.Condition()
        self._reader = threading.Thread(target=self._read, name="lp_sim-stdout", daemon=True)
        self._reader.start()
        self._fd: int | None = None
        try:
            first = self.wait_for(lambda line: line.startswith("PTY "), timeout=10.0)
        except TimeoutError:
            self.close()
            err = (self._stderr_text or "no output").strip().splitlines()[-1:]
            raise FirmwareError(f"lp_sim did not start: {err[0] if err else 'no output'}") from None
        self.pty = first.split(" ", 1)[1]
        self._fd = os.open(self.pty, os.O_RDWR | os.O_NOCTTY)

    def _read(self) -> None:
        assert self._proc.stdout is not None
        for raw in self._proc.stdout:
            with self._cond:
                self._lines.append(raw.rstrip("\n"))
                self._cond.notify_all()
        with self._cond:
            self._cond.notify_all()

    @property
    def lines(self) -> list[str]:
        """Every line the harness has printed so far."""
        with self._cond:
            return list(self._lines)

    def mark(self) -> int:
        """A position in the output; ``since(mark)`` and ``wait_for(..., start=mark)`` look after it."""
        with self._cond:
            return len(self._lines)

    def since(self, mark: int) -> list[str]:
        """Lines printed after ``mark``."""
        with self._cond:
            return self._lines[mark:]

    def wait_for(self, pred: Callable[[str], bool], timeout: float = 5.0, start: int = 0) -> str:
        """The first line from ``start`` on matching ``pred``; raises TimeoutError (wall clock)."""
        deadline = time.monotonic() + timeout
        i = start
        with self._cond:
            while True:
                while i < len(self._lines):
                    if pred(self._lines[i]):
                        return self._lines[i]
                    i += 1
                left = deadline - time.monotonic()
                if left <= 0 or (self._proc.poll() is not None and not self._reader.is_alive()):
                    raise TimeoutError(f"no matching line from lp_sim within {timeout:.1f} s")
                self._cond.wait(min(left, 0.1))

    def motors(self, start: int = 0) -> list[MotorSample]:
        """All ``MOT`` samples after ``start``."""
        return [MotorSample.parse(x) for x in self.since(start) if x.startswith("MOT ")]

    def write(self, data: bytes) -> None:
        """Send bytes to the firmware's UART, as the Pi would."""
        assert self._fd is not None
        view = memoryview(data)
        while view:
            n = os.write(self._fd, view)
            view = view[n:]

    def close(self) -> None:
        """Stop the simulator and release the pty."""
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None
        if self._proc.poll() is None:
            self._proc.terminate()
            try:
                self._proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self._proc.kill()
                self._proc.wait()
        self._reader.join(timeout=2)
        if not self._stderr.closed:
            self._stderr.seek(0)
            self._stderr_text = self._stderr.read()
            self._stderr.close()
        if self._proc.stdout is not None:
            self._proc.stdout.close()

    def __enter__(self) -> SimProcess:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# ---- the same core on the host ----------------------------------------------------------------------


class HostCore:
    """The firmware's own parser, PID, mixer and watchdog, in-process through ``liblpcore.so``.

    For the simulator: the simulated car is driven by the firmware's code, not a Python copy of it. Time
    is an argument, as in the firmware: pass the simulation's clock in milliseconds.
    """

    def __init__(self, lib_path: Path, *, protocol: str = "framed", now_ms: int = 0) -> None:
        lib = ctypes.CDLL(str(lib_path))
        lib.lp_core_new.restype = ctypes.c_void_p
        lib.lp_core_new.argtypes = [ctypes.c_int, ctypes.c_uint32]
        lib.lp_core_free.argtypes = [ctypes.c_void_p]
        lib.lp_core_feed.argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctypes.c_size_t, ctypes.c_uint32]
        lib.lp_core_tick.argtypes = [ctypes.c_void_p, ctypes.c_uint32]
        i16p, intp, u32p = (ctypes.POINTER(t) for t in (ctypes.c_int16, ctypes.c_int, ctypes.c_uint32))
        lib.lp_core_motors.argtypes = [ctypes.c_void_p, i16p, i16p, intp]
        lib.lp_core_read_output.restype = ctypes.c_size_t
        lib.lp_core_read_output.argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctypes.c_size_t]
        lib.lp_core_counters.argtypes = [ctypes.c_void_p, u32p, u32p, u32p, u32p]
        self._lib = lib
        self._core = lib.lp_core_new(0 if protocol == "paper" else 1, now_ms & 0xFFFFFFFF)

    def feed(self, data: bytes, now_ms: int) -> None:
        """Bytes from the Pi, received at ``now_ms``."""
        self._lib.lp_core_feed(self._core, data, len(data), now_ms & 0xFFFFFFFF)

    def tick(self, now_ms: int) -> None:
        """One pass of the sketch's loop: watchdog, PID at its sample time, telemetry."""
        self._lib.lp_core_tick(self._core, now_ms & 0xFFFFFFFF)

    def motors(self) -> tuple[int, int, bool]:
        """(left PWM, right PWM, enabled)."""
        left, right, enabled = ctypes.c_int16(), ctypes.c_int16(), ctypes.c_int()
        self._lib.lp_core_motors(self._core, ctypes.byref(left), ctypes.byref(right), ctypes.byref(enabled))
        return left.value, right.value, bool(enabled.value)

    def read_output(self) -> str:
        """Lines the firmware sent since the last call (ready, CFG/ERR, STAT)."""
        chunks = []
        buf = ctypes.create_string_buffer(512)
        while n := self._lib.lp_core_read_output(self._core, buf, len(buf)):
            chunks.append(buf.raw[:n].decode("ascii", "replace"))
        return "".join(chunks)

    def counters(self) -> dict[str, int]:
        """Accepted values, CRC errors, discarded partial frames and watchdog trips."""
        vals = [ctypes.c_uint32() for _ in range(4)]
        self._lib.lp_core_counters(self._core, *(ctypes.byref(v) for v in vals))
        return dict(zip(("values", "crc_errors", "discards", "watchdog_trips"), (v.value for v in vals), strict=True))

    def close(self) -> None:
        """Free the core."""
        if self._core:
            self._lib.lp_core_free(self._core)
            self._core = None

    def __enter__(self) -> HostCore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


if __name__ == "__main__":
    raise SystemExit(main())
