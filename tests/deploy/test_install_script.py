"""deploy/: the Raspberry Pi install script, the systemd units, the udev rule and the example config.

The script is run for real, as a Pi would run it, but into a temporary fake root (``LANEPILOT_ROOT``) with
recording stubs for every system command (tests/deploy/fake_system.py). PATH holds only those stubs and an
allowlist of harmless file tools, so a command the stubs do not cover fails the run instead of reaching the
machine running the tests. A Pi is installed once and then again: the second run must change nothing.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shlex
import shutil
import stat
import subprocess
import tomllib
from dataclasses import dataclass
from pathlib import Path

import pytest
from fake_system import install_stub

REPO = Path(__file__).resolve().parents[2]
DEPLOY = REPO / "deploy"
UNITS = {"single": "lanepilot.service", "A": "lanepilot-board-a.service", "B": "lanepilot-board-b.service"}
RUN_ARGS = {
    "single": ["--profile", "single-board"],
    "A": ["--profile", "two-board", "--board", "A"],
    "B": ["--profile", "two-board", "--board", "B"],
}
CAMERA_ROLES = {"single", "A"}
ARDUINO_ROLES = {"single", "B"}
VENV_LANEPILOT = "/opt/lanepilot/venv/bin/lanepilot"
CONFIG_PATH = "/etc/lanepilot/lanepilot.toml"
CMDLINE = "console=serial0,115200 console=tty1 root=PARTUUID=6c586e13-02 rootfstype=ext4 fsck.repair=yes rootwait\n"
STUBS = ("id", "getent", "useradd", "usermod", "dpkg-query", "apt-get", "apt-cache", "systemctl", "udevadm",
         "raspi-config", "rpicam-hello")
# Real tools the script may use: they only read or write files, and every path it writes is under the root.
REAL_TOOLS = ("bash", "env", "cat", "cp", "mv", "rm", "ln", "mkdir", "install", "cmp", "chmod", "readlink", "stat",
              "find", "sort", "xargs", "sha256sum", "cut", "tar", "grep", "sed", "head", "tail", "tr", "mktemp",
              "dirname", "uname", "timeout")


# ---- the sandbox ------------------------------------------------------------------------------------------


def snapshot(*dirs: Path) -> dict[str, tuple[object, ...]]:
    """Everything observable about the files under DIRS: type, mode, size, mtime, content or link target."""
    seen: dict[str, tuple[object, ...]] = {}
    for top in dirs:
        for path in [top, *sorted(top.rglob("*"))]:
            st = path.lstat()
            if stat.S_ISLNK(st.st_mode):
                detail: object = os.readlink(path)
            elif stat.S_ISREG(st.st_mode):
                detail = hashlib.sha256(path.read_bytes()).hexdigest()
            else:
                detail = None
            seen[str(path)] = (stat.S_IFMT(st.st_mode), stat.S_IMODE(st.st_mode), st.st_size, st.st_mtime_ns, detail)
    return seen


@dataclass
class Result:
    rc: int
    out: str
    err: str
    calls: list[dict[str, object]]

    @property
    def mutating(self) -> list[dict[str, object]]:
        return [c for c in self.calls if c["mutating"]]

    def called(self, cmd: str) -> list[list[str]]:
        return [list(c["args"]) for c in self.calls if c["cmd"] == cmd]  # type: ignore[call-overload]


class Pi:
    """A fake Raspberry Pi: a root directory, the fakes' state, and a way to run the install script on it."""

    def __init__(self, tmp: Path, checkout: Path) -> None:
        self.root = tmp / "root"
        self.state = tmp / "state"
        self.tmpdir = tmp / "tmpdir"
        self.log = tmp / "calls.jsonl"
        self.checkout = checkout
        self.script = checkout / "deploy" / "install-pi.sh"
        bin_dir = tmp / "bin"
        for d in (self.root / "boot/firmware", self.state / "pkgs", self.tmpdir, bin_dir):
            d.mkdir(parents=True)
        (self.root / "boot/firmware/cmdline.txt").write_text(CMDLINE)
        # A booted Pi: systemd and udev are running (their markers; a chroot has neither).
        (self.root / "run/systemd/system").mkdir(parents=True)
        (self.root / "run/udev").mkdir(parents=True)
        (self.root / "run/udev/control").touch()
        # A stock Raspberry Pi OS Lite already has these.
        for pkg in ("python3-venv",):
            (self.state / "pkgs" / pkg).touch()
        for name in STUBS:
            install_stub(bin_dir / name, name)
        self.system_python = tmp / "system-python3"
        install_stub(self.system_python, "system_python")
        for tool in REAL_TOOLS:
            real = shutil.which(tool)
            assert real is not None, f"{tool} is needed to run the install script"
            (bin_dir / tool).symlink_to(real)
        self.env = {
            "PATH": str(bin_dir),
            "HOME": str(tmp),
            "LC_ALL": "C",
            "TMPDIR": str(self.tmpdir),
            "LANEPILOT_ROOT": str(self.root),
            "LANEPILOT_PYTHON": str(self.system_python),
            "FAKE_STATE": str(self.state),
            "FAKE_LOG": str(self.log),
            "FAKE_UID": "0",
            "FAKE_NUMPY_VERSION": "1.24.2",
        }
        self.bash = str(bin_dir / "bash")

    def run(self, *args: str, **env: str) -> Result:
        start = self.log.stat().st_size if self.log.exists() else 0
        proc = subprocess.run([self.bash, str(self.script), *args], env={**self.env, **env}, capture_output=True,
                              text=True, check=False, timeout=120)
        calls = []
        if self.log.exists():
            with self.log.open(encoding="utf-8") as f:
                f.seek(start)
                calls = [json.loads(line) for line in f]
        return Result(proc.returncode, proc.stdout, proc.stderr, calls)

    def files(self) -> dict[str, tuple[object, ...]]:
        return snapshot(self.root, self.state)

    def path(self, system_path: str) -> Path:
        return self.root / system_path.lstrip("/")

    def enabled(self, unit: str) -> bool:
        return self.path(f"/etc/systemd/system/multi-user.target.wants/{unit}").is_symlink()


@pytest.fixture(scope="module")
def checkout(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A frozen copy of what the script needs from the checkout, so edits in the working tree mid-run do not
    change the source digest between the two runs of an idempotency test."""
    dest = tmp_path_factory.mktemp("checkout")
    shutil.copytree(DEPLOY, dest / "deploy", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy2(REPO / "pyproject.toml", dest / "pyproject.toml")
    return dest


@pytest.fixture
def pi(tmp_path: Path, checkout: Path) -> Pi:
    return Pi(tmp_path, checkout)


def change_lines(result: Result) -> list[str]:
    return [line for line in result.out.splitlines() if ": change: " in line]


# ---- dry run and root -------------------------------------------------------------------------------------


@pytest.mark.parametrize("role", sorted(UNITS))
def test_dry_run_lists_every_change_and_makes_none(pi: Pi, role: str) -> None:
    """--dry-run is how a person previews the install on a real Pi: it must show each step and touch nothing,
    even run as a normal user."""
    before = pi.files()
    result = pi.run("--role", role, "--dry-run", FAKE_UID="1000")
    assert result.rc == 0, result.err
    assert pi.files() == before
    assert result.mutating == []
    assert change_lines(result) == []
    would = "\n".join(line for line in result.out.splitlines() if ": would: " in line)
    for expected in ("apt-get install", "useradd", "usermod -aG dialout", "usermod -aG video", "-m venv",
                     "pip install", f"/etc/systemd/system/{UNITS[role]}", f"enable {UNITS[role]}", CONFIG_PATH):
        assert expected in would, f"dry run does not mention {expected!r}:\n{result.out}"
    assert ("99-lanepilot-arduino.rules" in would) == (role in ARDUINO_ROLES)
    assert ("serial console" in would) == (role in ARDUINO_ROLES)
    assert list(pi.tmpdir.iterdir()) == []


def test_refuses_to_run_without_root(pi: Pi) -> None:
    """A half-run install as a normal user would fail midway; it must stop before the first change, clearly."""
    before = pi.files()
    result = pi.run(FAKE_UID="1000")
    assert result.rc != 0
    assert "must run as root" in result.err
    assert "--dry-run" in result.err
    assert result.mutating == []
    assert pi.files() == before


@pytest.mark.parametrize("args", [["--role", "C"], ["--bogus"], ["--role"]])
def test_bad_arguments_are_usage_errors(pi: Pi, args: list[str]) -> None:
    """A typo in the role must not fall back to some default role and install the wrong unit."""
    result = pi.run(*args)
    assert result.rc == 2
    assert result.mutating == []


def test_help(pi: Pi) -> None:
    """--help must work anywhere (no root, no Pi) and name the roles and the dry run."""
    result = pi.run("--help", FAKE_UID="1000")
    assert result.rc == 0
    for word in ("--role single|A|B", "--dry-run"):
        assert word in result.out


# ---- a real install into the fake root ---------------------------------------------------------------------


@pytest.mark.parametrize("role", sorted(UNITS))
def test_install_then_again_changes_nothing(pi: Pi, role: str) -> None:
    """The first run installs what the role needs and no more; the second run (the update path after a
    `git pull`) must make no change at all: no apt, no useradd, no pip, no file written."""
    first = pi.run("--role", role)
    assert first.rc == 0, first.err

    unit = UNITS[role]
    assert pi.path(f"/etc/systemd/system/{unit}").read_bytes() == (DEPLOY / "systemd" / unit).read_bytes()
    assert pi.enabled(unit)
    assert [u for u in UNITS.values() if u != unit and pi.path(f"/etc/systemd/system/{u}").exists()] == []
    assert pi.path(CONFIG_PATH).read_bytes() == (DEPLOY / "lanepilot.toml.example").read_bytes()
    assert pi.path("/etc/lanepilot/certs").is_dir()
    groups = (pi.state / "users" / "lanepilot").read_text().split()
    assert {"dialout", "video"} <= set(groups)
    installed = {p.name for p in (pi.state / "pkgs").iterdir()}
    assert ("python3-picamera2" in installed) == (role in CAMERA_ROLES)
    assert ("avrdude" in installed) == (role in ARDUINO_ROLES)
    rule = pi.path("/etc/udev/rules.d/99-lanepilot-arduino.rules")
    assert rule.exists() == (role in ARDUINO_ROLES)
    cmdline = pi.path("/boot/firmware/cmdline.txt").read_text()
    assert ("console=serial0" in cmdline) == (role not in ARDUINO_ROLES)
    assert first.called("raspi-config") == []  # it would edit the live /boot, not the fake root
    assert [c for c in first.called("system_python") if c[:2] == ["-m", "venv"]] == [
        ["-m", "venv", "--system-site-packages", str(pi.path("/opt/lanepilot/venv"))]]
    pip = [c for c in first.calls if c["cmd"] == "venv_python" and c["args"][:2] == ["-m", "pip"]]
    assert len(pip) == 1
    assert pip[0]["source_has_pyproject"] is True
    assert not str(pip[0]["args"][-1]).endswith("]"), "install without the [pi] extra: picamera2 comes from apt"
    exec_start = shlex.split(unit_settings(DEPLOY / "systemd" / unit)["ExecStart"][0])
    assert pi.path(exec_start[0]).is_file(), "the unit runs lanepilot from the venv the script makes"
    assert os.readlink(pi.path("/usr/local/bin/lanepilot")) == VENV_LANEPILOT
    assert list(pi.tmpdir.iterdir()) == []

    after_first = pi.files()
    second = pi.run("--role", role)
    assert second.rc == 0, second.err
    assert second.mutating == []
    assert change_lines(second) == []
    assert "0 change(s)" in second.out
    assert pi.files() == after_first

    dry = pi.run("--role", role, "--dry-run")
    assert "0 change(s)" in dry.out
    assert pi.files() == after_first


def test_apt_gets_only_missing_packages(pi: Pi) -> None:
    """On a Pi that already has the packages, apt must not run at all (no `apt-get update` on every update)."""
    for pkg in ("python3-picamera2", "avrdude"):
        (pi.state / "pkgs" / pkg).touch()
    result = pi.run()
    assert result.rc == 0, result.err
    assert result.called("apt-get") == []


@pytest.mark.parametrize("role", sorted(CAMERA_ROLES))
def test_no_picamera2_in_apt_is_one_line_and_everything_else_installs(pi: Pi, role: str) -> None:
    """Plain Debian (or an emulated arm64 root) has no Raspberry Pi archive: picamera2 cannot be installed.
    The install must say so once and do everything else; a second run must still change nothing."""
    result = pi.run("--role", role, FAKE_APT_UNAVAILABLE="python3-picamera2")
    assert result.rc == 0, result.err
    # (the other warning, here: this machine is not aarch64)
    warnings = [line for line in result.err.splitlines() if "WARNING" in line and "camera" in line]
    assert len(warnings) == 1 and "python3-picamera2 is not in this system's apt sources" in warnings[0], result.err
    assert "camera:N" in warnings[0]
    installs = [a for a in result.called("apt-get") if "install" in a]
    assert all("python3-picamera2" not in a for a in installs)
    assert ("avrdude" in {p.name for p in (pi.state / "pkgs").iterdir()}) == (role in ARDUINO_ROLES)
    assert pi.enabled(UNITS[role]) and pi.path(CONFIG_PATH).is_file()
    assert os.readlink(pi.path("/usr/local/bin/lanepilot")) == VENV_LANEPILOT
    assert result.called("rpicam-hello") == [], "no camera tools without the camera stack: no second line"

    after = pi.files()
    again = pi.run("--role", role, FAKE_APT_UNAVAILABLE="python3-picamera2")
    assert again.rc == 0, again.err
    assert again.mutating == [] and "0 change(s)" in again.out
    assert [line for line in again.err.splitlines() if "WARNING" in line and "camera" in line] == warnings
    assert pi.files() == after


def test_firmware_tools_option(pi: Pi) -> None:
    """`lanepilot firmware build` on the Pi needs avr-gcc and Debian's Arduino core; the option brings them."""
    result = pi.run("--role", "B", "--firmware-tools")
    assert result.rc == 0, result.err
    installed = {p.name for p in (pi.state / "pkgs").iterdir()}
    assert {"gcc-avr", "avr-libc", "arduino-core-avr", "make", "avrdude"} <= installed
    install = [a for a in result.called("apt-get") if "install" in a]
    assert install and "--no-install-recommends" in install[0]


@pytest.mark.parametrize(
    ("system_numpy", "pinned"),
    [("1.24.2", True), ("2.2.4", False), ("", False)],
)
def test_numpy_stays_on_the_system_major(pi: Pi, system_numpy: str, pinned: bool) -> None:
    """apt's simplejpeg (imported by picamera2) is built against Debian's numpy; a numpy 2 in the venv over a
    numpy 1 system breaks `import picamera2`, so the pip install is constrained to the system's major."""
    result = pi.run(FAKE_NUMPY_VERSION=system_numpy)
    assert result.rc == 0, result.err
    pip = [c for c in result.calls if c["cmd"] == "venv_python" and c["args"][:2] == ["-m", "pip"]]
    assert len(pip) == 1
    assert ("numpy<2" in str(pip[0].get("constraints", ""))) == pinned


def test_changed_checkout_reinstalls_only_lanepilot(pi: Pi, tmp_path: Path) -> None:
    """After a `git pull` the script must reinstall the package (and nothing else); without one it must not."""
    checkout = tmp_path / "checkout"
    shutil.copytree(pi.checkout, checkout)
    pi.script = checkout / "deploy" / "install-pi.sh"
    assert pi.run().rc == 0
    (checkout / "pyproject.toml").write_text((checkout / "pyproject.toml").read_text() + "\n# changed\n")
    (checkout / "stray" / "__pycache__").mkdir(parents=True)
    (checkout / "stray" / "__pycache__" / "x.pyc").write_bytes(b"cache")
    result = pi.run()
    assert result.rc == 0, result.err
    assert len(change_lines(result)) == 1
    pip = [c for c in result.mutating if c["cmd"] == "venv_python"]
    assert len(pip) == 1
    assert pip[0]["source_has_caches"] is False, "the build must not see caches from the checkout"
    again = pi.run()
    assert again.mutating == []


def test_existing_config_is_kept(pi: Pi) -> None:
    """The config holds the user's tuning and certificate paths: a re-install must never overwrite it."""
    config = pi.path(CONFIG_PATH)
    config.parent.mkdir(parents=True)
    config.write_text('vehicle = "mine"\n')
    result = pi.run()
    assert result.rc == 0, result.err
    assert config.read_text() == 'vehicle = "mine"\n'


def test_changed_unit_is_reinstalled_and_reloaded(pi: Pi) -> None:
    """A unit edited by hand (or an older version) is replaced by the checkout's, and systemd is told."""
    assert pi.run().rc == 0
    pi.path("/etc/systemd/system/lanepilot.service").write_text("[Service]\nExecStart=/bin/true\n")
    result = pi.run()
    assert result.rc == 0, result.err
    assert pi.path("/etc/systemd/system/lanepilot.service").read_bytes() == (
        DEPLOY / "systemd/lanepilot.service").read_bytes()
    assert ["daemon-reload"] in result.called("systemctl")


def test_in_a_chroot_nothing_talks_to_systemd_or_udev(pi: Pi) -> None:
    """Installing into an image or an emulated root (deploy/arm64-root.sh): no daemons run there, so
    daemon-reload and udevadm control would fail; the unit is still installed and enabled."""
    shutil.rmtree(pi.path("/run"))
    result = pi.run()
    assert result.rc == 0, result.err
    assert ["daemon-reload"] not in result.called("systemctl") and result.called("udevadm") == []
    assert pi.enabled("lanepilot.service") and pi.path("/etc/udev/rules.d/99-lanepilot-arduino.rules").is_file()
    assert "systemd is not running" in result.out and "udev is not running" in result.out


def test_role_change_disables_the_old_unit(pi: Pi) -> None:
    """Two launchers on one board would fight over the router port and the serial port."""
    assert pi.run("--role", "single").rc == 0
    assert pi.enabled("lanepilot.service")
    result = pi.run("--role", "B")
    assert result.rc == 0, result.err
    assert not pi.enabled("lanepilot.service")
    assert pi.enabled("lanepilot-board-b.service")


def test_recreates_a_venv_without_system_site_packages(pi: Pi) -> None:
    """A venv made without --system-site-packages cannot import apt's picamera2: it is made again, properly."""
    venv = pi.path("/opt/lanepilot/venv")
    (venv / "bin").mkdir(parents=True)
    install_stub(venv / "bin" / "python", "venv_python")
    (venv / "pyvenv.cfg").write_text("include-system-site-packages = false\n")
    result = pi.run()
    assert result.rc == 0, result.err
    assert ["-m", "venv", "--clear", "--system-site-packages", str(venv)] in result.called("system_python")
    assert "include-system-site-packages = true" in (venv / "pyvenv.cfg").read_text()


@pytest.mark.parametrize(("camera", "warned"), [("1", False), ("0", True)])
def test_camera_check_warns_but_does_not_fail(pi: Pi, camera: str, warned: bool) -> None:
    """No camera is worth a warning at install time (the ribbon may go in later), never a failed install."""
    result = pi.run(FAKE_CAMERA=camera)
    assert result.rc == 0, result.err
    assert ("found no camera" in result.err) == warned
    assert (" camera found: 0 : ov5647" in result.out) == (not warned)


def test_missing_group_is_a_warning(pi: Pi) -> None:
    """An image without a `video` group still installs; the operator is told what is missing."""
    result = pi.run(FAKE_MISSING_GROUPS="video")
    assert result.rc == 0, result.err
    assert "group video does not exist" in result.err
    assert all(c[:2] != ["-aG", "video"] for c in result.called("usermod"))


# ---- the serial console -------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("before", "after"),
    [
        (CMDLINE, "console=tty1 root=PARTUUID=6c586e13-02 rootfstype=ext4 fsck.repair=yes rootwait\n"),
        ("console=tty1 console=ttyAMA0,115200 root=/dev/mmcblk0p2 rootwait quiet\n",
         "console=tty1 root=/dev/mmcblk0p2 rootwait quiet\n"),
        ("console=ttyS0,115200  console=tty1 root=/dev/sda2", "console=tty1 root=/dev/sda2\n"),
        ("console=tty1 root=/dev/mmcblk0p2 rootwait\n", None),
    ],
)
def test_serial_console_is_removed_and_nothing_else(pi: Pi, before: str, after: str | None) -> None:
    """cmdline.txt boots the Pi: only the serial console tokens may go, the rest stays as it was, the original
    is kept once, and a cmdline without a serial console is not rewritten at all."""
    cmdline = pi.path("/boot/firmware/cmdline.txt")
    cmdline.write_text(before)
    result = pi.run()
    assert result.rc == 0, result.err
    backup = cmdline.with_name("cmdline.txt.lanepilot-orig")
    if after is None:
        assert cmdline.read_text() == before
        assert not backup.exists()
    else:
        assert cmdline.read_text() == after
        assert backup.read_text() == before
        assert "reboot" in result.out


def test_legacy_boot_cmdline(pi: Pi) -> None:
    """Before Bookworm the file was /boot/cmdline.txt; Bookworm leaves a note there that must not be edited."""
    (pi.path("/boot/firmware/cmdline.txt")).unlink()
    legacy = pi.path("/boot/cmdline.txt")
    legacy.write_text(CMDLINE)
    assert pi.run().rc == 0
    assert "console=serial0" not in legacy.read_text()

    note = "DO NOT EDIT THIS FILE\n\nThe file you are looking for has moved to /boot/firmware/cmdline.txt\n"
    legacy.write_text(note)
    pi.path("/boot/firmware/cmdline.txt").write_text(CMDLINE)
    assert pi.run().rc == 0
    assert legacy.read_text() == note
    assert "console=serial0" not in pi.path("/boot/firmware/cmdline.txt").read_text()


# ---- shellcheck -----------------------------------------------------------------------------------------------


def test_shellcheck() -> None:
    """Quoting and set -e mistakes in an installer run as root are the ones that hurt."""
    shellcheck = shutil.which("shellcheck")
    if shellcheck is None:
        pytest.skip("shellcheck not installed (apt-get install shellcheck)")
    proc = subprocess.run([shellcheck, "-x", str(DEPLOY / "install-pi.sh")], capture_output=True, text=True,
                          check=False)
    assert proc.returncode == 0, proc.stdout + proc.stderr


# ---- systemd units ------------------------------------------------------------------------------------------


def unit_settings(path: Path) -> dict[str, list[str]]:
    """KEY -> values of a unit file (keys repeat in systemd, e.g. Environment=)."""
    settings: dict[str, list[str]] = {}
    for line in path.read_text().splitlines():
        line = line.strip()
        if not line or line[0] in "#;[":
            continue
        key, _, value = line.partition("=")
        settings.setdefault(key.strip(), []).append(value.strip())
    return settings


def systemd_unit_dir() -> Path | None:
    for d in (Path("/usr/lib/systemd/system"), Path("/lib/systemd/system")):
        if (d / "sysinit.target").exists():
            return d
    return None


def test_units_verify(tmp_path: Path) -> None:
    """systemd-analyze catches misspelt keys and bad values that systemd itself would only log and ignore."""
    analyze = shutil.which("systemd-analyze")
    units = systemd_unit_dir()
    if analyze is None or units is None:
        pytest.skip("systemd-analyze or the system's unit files are not available")
    # A root with the system's units and the venv's lanepilot, so verify can check the targets and ExecStart.
    root = tmp_path / "root"
    shutil.copytree(units, root / "usr/lib/systemd/system", symlinks=True)
    exe = root / VENV_LANEPILOT.lstrip("/")
    exe.parent.mkdir(parents=True)
    exe.write_text("#!/bin/sh\n")
    exe.chmod(0o755)
    dest = root / "etc/systemd/system"
    dest.mkdir(parents=True)
    for unit in UNITS.values():
        shutil.copy2(DEPLOY / "systemd" / unit, dest / unit)
    proc = subprocess.run([analyze, "verify", "--man=no", f"--root={root}", *(str(dest / u) for u in UNITS.values())],
                          capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout + proc.stderr == "", "systemd-analyze reported problems"


@pytest.mark.parametrize("role", sorted(UNITS))
def test_unit_settings(role: str) -> None:
    """The settings the safety story depends on: a clean stop that writes the stop byte, restarts, the serial
    and camera groups, and hardening that leaves the devices reachable."""
    s = unit_settings(DEPLOY / "systemd" / UNITS[role])
    one = {k: v[-1] for k, v in s.items()}
    assert one["User"] == "lanepilot"
    assert {"dialout", "video"} <= set(one["SupplementaryGroups"].split())
    assert one["Restart"] == "on-failure"
    assert float(one["RestartSec"]) > 0
    assert one["KillSignal"] == "SIGTERM"
    assert one["KillMode"] == "mixed"
    assert one["TimeoutStopSec"] == "15"
    assert one["RuntimeDirectory"] == "lanepilot"
    assert "XDG_RUNTIME_DIR=/run/lanepilot" in s["Environment"]
    assert one["ProtectSystem"] == "strict"
    assert "/run/lanepilot" in one["ReadWritePaths"].split()
    assert one["PrivateTmp"] == "yes"
    assert one["NoNewPrivileges"] == "yes"
    assert one.get("PrivateDevices", "no") == "no", "PrivateDevices hides /dev/ttyACM0 and the camera"
    assert one.get("DevicePolicy", "auto") == "auto", "a device policy would need every camera node listed"
    assert one["StandardOutput"] == "journal"
    after, wants = " ".join(s["After"]).split(), " ".join(s["Wants"]).split() if "Wants" in s else []
    if role in ("A", "B"):
        assert "network-online.target" in after
        assert "network-online.target" in wants
    if role in ("single", "B"):  # the boards with the Arduino: after its port (the udev rule's name) exists
        assert "dev-lanepilot\\x2darduino.device" in after and "dev-lanepilot\\x2darduino.device" in wants
    assert one["AmbientCapabilities"] == one["CapabilityBoundingSet"] == "CAP_SYS_NICE", "stages raise their priority"
    assert set(one["Conflicts"].split()) == set(UNITS.values()) - {UNITS[role]}


def test_units_differ_only_in_their_role() -> None:
    """Hardening or stop settings fixed in one unit and forgotten in the others would be a silent gap."""
    role_keys = ("Description", "ExecStart", "After", "Wants", "SyslogIdentifier", "Conflicts")

    def common(unit: str) -> list[str]:
        lines = (DEPLOY / "systemd" / unit).read_text().splitlines()
        return [x for x in lines if x.strip() and not x.startswith("#") and not x.startswith(role_keys)]

    assert common(UNITS["single"]) == common(UNITS["A"]) == common(UNITS["B"])


@pytest.mark.parametrize("role", sorted(UNITS))
def test_unit_exec_start_is_a_valid_command_line(role: str) -> None:
    """ExecStart must be a command line the real CLI accepts, or the unit fails on the Pi at boot."""
    from lanepilot.cli import build_parser

    argv = shlex.split(unit_settings(DEPLOY / "systemd" / UNITS[role])["ExecStart"][0])
    assert argv[0] == VENV_LANEPILOT
    assert argv[1:] == ["run", *RUN_ARGS[role], "--config", CONFIG_PATH]
    try:
        args = build_parser().parse_args(argv[1:])
    except SystemExit as exc:
        raise AssertionError(f"lanepilot rejects {shlex.join(argv[1:])}") from exc
    assert args.command == "run"
    assert args.profile == RUN_ARGS[role][1]
    assert args.config == Path(CONFIG_PATH)
    if role != "single":
        assert args.board == role


def test_launcher_uses_the_units_runtime_dir(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    """The unit gives the service a writable /run/lanepilot through XDG_RUNTIME_DIR (everything else is read-only
    under ProtectSystem=strict), so the launcher must put its runtime files there."""
    from lanepilot.launch.launcher import run_dir

    monkeypatch.setenv("XDG_RUNTIME_DIR", str(tmp_path))
    assert run_dir("car").parent == tmp_path


# ---- udev rule and the example config ----------------------------------------------------------------------------


def udev_rules() -> list[list[tuple[str, str, str]]]:
    """Each rule line as (key, operator, value) triples."""
    rules = []
    for line in (DEPLOY / "udev/99-lanepilot-arduino.rules").read_text().splitlines():
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        pairs = re.findall(r'([A-Za-z_]+(?:\{[^}]+\})?)\s*(==|!=|\+=|:=|=)\s*"([^"]*)"\s*(?:,|$)', line)
        rebuilt = ", ".join(f'{k}{op}"{v}"' for k, op, v in pairs)
        assert rebuilt == line.strip(), f"cannot parse udev rule line: {line}"
        rules.append(pairs)
    return rules


def udev_links(attrs: dict[str, str]) -> list[str]:
    """The symlinks the rules give a tty device with these USB attributes (matches: == only)."""
    links = []
    for rule in udev_rules():
        matches = [(k, v) for k, op, v in rule if op == "=="]
        if all((attrs.get(k) == v) for k, v in matches):
            links += [v for k, op, v in rule if k == "SYMLINK" and op == "+="]
    return links


@pytest.mark.parametrize(
    ("vendor", "product", "linked"),
    [("2341", "0043", True), ("2341", "0001", True), ("2a03", "0043", True), ("1a86", "7523", True),
     ("0403", "6001", False), ("1a86", "5523", False), ("10c4", "ea60", False)],
)
def test_udev_rule_names_uno_boards_only(vendor: str, product: str, linked: bool) -> None:
    """Genuine Unos and the CH340 clones get /dev/lanepilot-arduino; an FTDI or CP210x adapter must not,
    or the car would steer through a GPS dongle."""
    attrs = {"SUBSYSTEM": "tty", "ATTRS{idVendor}": vendor, "ATTRS{idProduct}": product}
    assert udev_links(attrs) == (["lanepilot-arduino"] if linked else [])
    assert udev_links({**attrs, "SUBSYSTEM": "usb"}) == []


def test_example_config_is_valid_and_points_at_the_udev_name() -> None:
    """The installed default must load as it is and use the name the udev rule makes and the Pi camera."""
    from lanepilot.base.config import load_config

    config = load_config(DEPLOY / "lanepilot.toml.example")
    assert config.capture.source == "picamera"
    links = {v for rule in udev_rules() for k, op, v in rule if k == "SYMLINK"}
    assert links == {"lanepilot-arduino"}
    assert config.serial.port == "/dev/lanepilot-arduino"


def uncommented_bus_block() -> str:
    text = (DEPLOY / "lanepilot.toml.example").read_text()
    block = text[text.index("# [bus]"):]
    return "\n".join(line.removeprefix("# ") for line in block.splitlines() if line.startswith("# "))


def test_example_two_board_block_names_the_files_lanepilot_certs_makes() -> None:
    """The commented [bus] block is what a two-board user uncomments: it must name a TLS link to board B and
    board A's files from `lanepilot certs` as copied to /etc/lanepilot/certs/ (deploy/README.md)."""
    pytest.importorskip("cryptography", reason="lanepilot certs needs cryptography")
    from lanepilot.deploy.certs import ca_file, role_files

    bus = tomllib.loads(uncommented_bus_block())["bus"]
    certs = Path("/etc/lanepilot/certs")
    assert bus["link_endpoint"] == "tls/board-b.local:7448"
    assert bus["tls_ca"] == str(ca_file(certs))
    assert bus["tls_cert"] == str(role_files(certs, "board-a").cert)
    assert bus["tls_key"] == str(role_files(certs, "board-a").key)


def test_example_two_board_block_loads(tmp_path: Path) -> None:
    """Uncommented, the example must load as it is with the two-board profile: no misspelt key."""
    from lanepilot.base.config import load_config

    text = (DEPLOY / "lanepilot.toml.example").read_text()
    path = tmp_path / "two-board.toml"
    path.write_text(text[:text.index("# [bus]")] + uncommented_bus_block() + "\n")
    config = load_config(path, profile="two-board")
    assert config.bus.link_endpoint == "tls/board-b.local:7448"
    assert config.bus.tls
