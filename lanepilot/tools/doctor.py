"""``lanepilot doctor``: is this machine ready to drive? One line per check, with a fix hint.

It checks what a run needs, with the run's own config (same flags as ``run``): the frame source gives a
frame, the serial port opens and the lanepilot firmware answers, the other board's Zenoh hub is
reachable (two boards), this board's hub port is free or held by lanepilot, the clock is sane, and the
Pi's CPU governor, temperature and power supply, memory and shared memory. Each check says ``ok``,
``warn`` or ``FAIL``; the exit code is 1 when any check fails (``--strict``: or warns), so a systemd
unit or a script can gate on it. Checks that do not apply here (no Pi, no second board) say ``skip``.
"""

from __future__ import annotations

import argparse
import glob
import importlib
import os
import shutil
import socket
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from lanepilot.base.config import AppConfig

OK, WARN, FAIL, SKIP = "ok", "warn", "FAIL", "skip"
MIN_YEAR = 2024
HOT_C, TOO_HOT_C = 70.0, 80.0
LOW_MEMORY_MB, TOO_LITTLE_MEMORY_MB = 500, 200
FIRMWARE_WAIT_S = 3.0


@dataclass(frozen=True)
class Check:
    name: str
    status: str
    detail: str
    fix: str = ""

    def line(self) -> str:
        text = f"{self.status:<4} {self.name:<10} {self.detail}"
        return text + (f" -- fix: {self.fix}" if self.fix and self.status in (WARN, FAIL) else "")


def check_source(config: AppConfig) -> Check:
    from lanepilot.base.lifecycle import StartupError
    from lanepilot.stages.capture.step import open_configured

    spec = config.capture.source
    try:
        source, rate = open_configured(config.capture)
    except StartupError as error:
        fix = {"picamera": "on a Pi: sudo apt install python3-picamera2, and make the venv with "
                           "--system-site-packages (README, On a Raspberry Pi)"}.get(spec.lower(), "")
        if spec.lower().startswith("camera:"):
            fix = "check the cable and `ls /dev/video*`; the user must be in the video group"
        return Check("source", FAIL, f"{spec}: {error}", fix or "give an existing video, folder or camera to --source")
    with source:
        try:
            shot = source.read()
        except Exception as error:  # noqa: BLE001 - any driver error is the answer here
            return Check("source", FAIL, f"{spec} opened but reading failed: {error}", "try another --source")
    if shot is None:
        return Check("source", FAIL, f"{spec} opened but gave no frame", "is the file empty or the camera busy?")
    height, width = shot.image.shape[:2]
    return Check("source", OK, f"{spec}: {width}x{height} frames at {rate:g} fps")


def _serial_candidates() -> list[str]:
    return sorted(glob.glob("/dev/ttyACM*") + glob.glob("/dev/ttyUSB*"))


def check_serial(config: AppConfig) -> Check:
    from lanepilot.base.protocol import STOP_VALUE, Encoder
    from lanepilot.stages.serial.port import PortLink

    url = config.serial.port
    if not url:
        found = _serial_candidates()
        hint = f"; ports here: {', '.join(found)}" if found else ""
        return Check("serial", SKIP, f"no port configured: runs use the launcher's virtual port{hint}")
    link = PortLink(url, config.serial.baud, config.serial.write_timeout_s, FIRMWARE_WAIT_S, 0.5)
    if not link.exists():
        found = _serial_candidates()
        return Check("serial", FAIL, f"{url} does not exist",
                     f"plug the Arduino in (ports here: {', '.join(found)})" if found
                     else "plug the Arduino in over USB; it shows up as /dev/ttyACM0")
    if not link.try_open(time.monotonic()):
        return Check("serial", FAIL, f"cannot open {url}",
                     "is a lanepilot run holding it? is the user in the dialout group?")
    try:
        deadline = time.monotonic() + FIRMWARE_WAIT_S
        said: list[bytes] = []
        link.write(Encoder(config.serial.protocol).encode(STOP_VALUE))
        while time.monotonic() < deadline and not any(line.startswith(b"LP ") for line in said):
            said += link.poll_lines()
            time.sleep(0.02)
    finally:
        link.close()
    if link.firmware:
        return Check("serial", OK, f"{url}: firmware says {link.firmware!r}")
    answers = [line for line in said if line.startswith(b"LP ")]
    if answers:
        return Check("serial", OK, f"{url}: firmware answers ({answers[0].decode(errors='replace')})")
    return Check("serial", FAIL, f"{url} opened but no lanepilot firmware answered within {FIRMWARE_WAIT_S:g} s",
                 f"flash it with `lanepilot firmware flash --port {url}`; check the baud rate "
                 f"({config.serial.baud})")


def _port_of(endpoint: str) -> tuple[str, int] | None:
    try:
        _, address = endpoint.split("/", 1)
        host, port = address.rsplit(":", 1)
        return host.strip("[]"), int(port)
    except ValueError:
        return None


def check_local_hub(config: AppConfig) -> Check:
    """The router port: free (a run can start) or held by a running lanepilot (fine), else a clash."""
    where = _port_of(config.bus.router_endpoint)
    if where is None:
        return Check("hub", WARN, f"cannot read the endpoint {config.bus.router_endpoint}", "use tcp/HOST:PORT")
    with socket.socket() as probe:
        probe.settimeout(0.5)
        if probe.connect_ex(where) != 0:
            return Check("hub", OK, f"{config.bus.router_endpoint} free: no lanepilot running here")
    from lanepilot.bus.session import stage_config_dict, to_zenoh

    conf = stage_config_dict(config.bus)
    conf["connect"].update({"timeout_ms": 2000, "exit_on_failure": True})
    import zenoh

    try:
        zenoh.open(to_zenoh(conf)).close()
    except zenoh.ZError:
        return Check("hub", FAIL, f"{config.bus.router_endpoint} is held by something that is not Zenoh",
                     "stop it, or move lanepilot with --router tcp/127.0.0.1:PORT")
    return Check("hub", OK, f"a lanepilot hub is running on {config.bus.router_endpoint}")


def check_other_board(config: AppConfig) -> Check:
    if not config.bus.link_endpoint:
        return Check("link", SKIP, "single board (no [bus] link_endpoint)")
    where = _port_of(config.bus.link_endpoint)
    if where is None:
        return Check("link", FAIL, f"cannot read {config.bus.link_endpoint}", "use tls/HOST:PORT")
    if config.bus.board == "B":
        return Check("link", OK, f"this is board B: it listens on {config.bus.link_endpoint}")
    try:
        socket.create_connection(where, timeout=3).close()
    except OSError as error:
        return Check("link", FAIL, f"board B at {config.bus.link_endpoint} unreachable: {error}",
                     "is board B up and running lanepilot? same network? firewall?")
    missing = [p for p in (config.bus.tls_ca, config.bus.tls_cert, config.bus.tls_key) if p and not Path(p).is_file()]
    if missing:
        return Check("link", FAIL, f"TLS files missing: {', '.join(missing)}", "make them with `lanepilot certs`")
    return Check("link", OK, f"board B reachable at {config.bus.link_endpoint}")


def check_clock() -> Check:
    year = time.gmtime().tm_year
    if year < MIN_YEAR:
        return Check("clock", FAIL, f"the date is {time.strftime('%Y-%m-%d')}",
                     "no network time yet (a Pi has no RTC): connect it, or `sudo timedatectl set-ntp true`")
    if shutil.which("timedatectl"):
        out = subprocess.run(["timedatectl", "show", "-p", "NTPSynchronized", "--value"], capture_output=True,
                             text=True, timeout=5).stdout.strip()
        if out == "no":
            return Check("clock", WARN, f"{time.strftime('%Y-%m-%d %H:%M')} UTC, not NTP-synchronised",
                         "recordings from two boards will not line up: `sudo timedatectl set-ntp true`")
    return Check("clock", OK, f"{time.strftime('%Y-%m-%d %H:%M')} UTC")


def _is_pi() -> bool:
    try:
        return "raspberry pi" in Path("/proc/device-tree/model").read_text().lower()
    except OSError:
        return False


def check_governor() -> Check:
    files = sorted(glob.glob("/sys/devices/system/cpu/cpu[0-9]*/cpufreq/scaling_governor"))
    if not files:
        return Check("governor", SKIP, "no cpufreq here (a VM or container)")
    governors = {Path(f).read_text().strip() for f in files}
    if governors == {"performance"}:
        return Check("governor", OK, "performance")
    status = WARN if _is_pi() else OK
    return Check("governor", status, f"{', '.join(sorted(governors))}",
                 "frame times vary with the clock: echo performance | sudo tee "
                 "/sys/devices/system/cpu/cpu*/cpufreq/scaling_governor")


def check_temperature() -> Check:
    if not _is_pi():
        return Check("pi", SKIP, "not a Raspberry Pi")
    try:
        celsius = int(Path("/sys/class/thermal/thermal_zone0/temp").read_text()) / 1000
    except (OSError, ValueError):
        return Check("pi", WARN, "no temperature sensor readable", "is /sys mounted?")
    throttled = ""
    if shutil.which("vcgencmd"):
        out = subprocess.run(["vcgencmd", "get_throttled"], capture_output=True, text=True, timeout=5).stdout
        throttled = out.strip().partition("=")[2]
    if throttled and int(throttled, 16) & 0x1:
        return Check("pi", FAIL, f"{celsius:.0f} C, under-voltage now ({throttled})",
                     "use the official 5.1 V / 3 A supply; motors on their own battery")
    if celsius >= TOO_HOT_C:
        return Check("pi", FAIL, f"{celsius:.0f} C: the CPU throttles", "a heatsink or a fan")
    if celsius >= HOT_C or (throttled and int(throttled, 16)):
        return Check("pi", WARN, f"{celsius:.0f} C, throttled flags {throttled or '0'}",
                     "a heatsink or a fan; check the supply")
    return Check("pi", OK, f"{celsius:.0f} C, throttled flags {throttled or 'unknown'}")


def check_memory() -> Check:
    try:
        info = dict(line.split(":", 1) for line in Path("/proc/meminfo").read_text().splitlines())
        available_mb = int(info["MemAvailable"].split()[0]) // 1024
    except (OSError, KeyError, ValueError):
        return Check("memory", WARN, "cannot read /proc/meminfo", "")
    if available_mb < TOO_LITTLE_MEMORY_MB:
        return Check("memory", FAIL, f"{available_mb} MB available; five stages need about 400 MB",
                     "stop other programs (a desktop session costs 200 MB)")
    if available_mb < LOW_MEMORY_MB:
        return Check("memory", WARN, f"{available_mb} MB available", "stop other programs")
    return Check("memory", OK, f"{available_mb} MB available")


def check_shm(config: AppConfig) -> Check:
    if not config.bus.shared_memory:
        return Check("shm", SKIP, "shared memory off in [bus]")
    try:
        usage = shutil.disk_usage("/dev/shm")
    except OSError:
        return Check("shm", FAIL, "/dev/shm missing", "mount a tmpfs on /dev/shm, or set bus.shared_memory=false")
    if not os.access("/dev/shm", os.W_OK):
        return Check("shm", FAIL, "/dev/shm not writable", "fix its permissions (1777)")
    if usage.free < 4 * config.bus.shm_pool_bytes:
        return Check("shm", WARN, f"/dev/shm has {usage.free >> 20} MB free",
                     f"each stage maps {config.bus.shm_pool_bytes >> 20} MB: enlarge /dev/shm")
    return Check("shm", OK, f"/dev/shm {usage.free >> 20} MB free")


def check_python() -> Check:
    missing = []
    for module, package in (("cv2", "opencv-python-headless"), ("zenoh", "eclipse-zenoh"), ("filterpy", "filterpy"),
                            ("serial", "pyserial"), ("mcap", "mcap")):
        try:
            importlib.import_module(module)
        except ImportError:
            missing.append(package)
    if missing:
        return Check("python", FAIL, f"missing {', '.join(missing)}", f"{sys.executable} -m pip install -e .")
    return Check("python", OK, f"Python {sys.version.split()[0]}, every dependency imports")


def run_checks(config: AppConfig) -> list[Check]:
    checks: list[Callable[[], Check]] = [
        check_python, lambda: check_source(config), lambda: check_serial(config), lambda: check_local_hub(config),
        lambda: check_other_board(config), check_clock, check_governor, check_temperature, check_memory,
        lambda: check_shm(config),
    ]
    return [check() for check in checks]


def cmd_doctor(args: argparse.Namespace) -> int:
    from lanepilot.base.options import config_from_args

    config = config_from_args(args)
    results = run_checks(config)
    for result in results:
        sys.stdout.write(result.line() + "\n")
    bad = [r for r in results if r.status == FAIL or (args.strict and r.status == WARN)]
    sys.stdout.write(f"{len(bad)} problem{'s' if len(bad) != 1 else ''} found\n" if bad else "all good\n")
    return 1 if bad else 0


def register(sub: argparse._SubParsersAction) -> None:
    from lanepilot.base.options import add_config_flags

    doctor = sub.add_parser("doctor", help="check camera, serial and firmware, boards, clock, CPU, memory")
    add_config_flags(doctor)
    doctor.add_argument("--profile", default=None, help="deployment profile, as for run")
    doctor.add_argument("--strict", action="store_true", help="warnings fail too")
    doctor.set_defaults(func=cmd_doctor)
