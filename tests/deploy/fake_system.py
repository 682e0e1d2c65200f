"""Recording stand-ins for the system commands deploy/install-pi.sh runs, so it can run for real into a fake root.

Each stub on PATH is a two-line shell wrapper: ``exec python fake_system.py NAME "$0" "$@"``. Every call is appended
to ``$FAKE_LOG`` as a JSON line (name, argv, whether it would change the system), and the fakes keep just enough
state under ``$FAKE_STATE`` (users, groups, packages) for a second run to see what the first one did. That is
what lets the tests prove the script idempotent: the second run must make no mutating call at all.

Unknown invocations exit 97 with a message, so a script change that calls a command in a new way fails the
tests instead of being silently accepted.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

UNKNOWN = 97


def out(text: str) -> None:
    """What the real command would print on stdout."""
    sys.stdout.write(text + "\n")


def wrapper(name: str) -> str:
    """The text of the stub called NAME: this module under the running interpreter."""
    return f'#!/bin/sh\nexec "{sys.executable}" "{Path(__file__).resolve()}" {name} "$0" "$@"\n'


def install_stub(path: Path, name: str) -> None:
    path.write_text(wrapper(name))
    path.chmod(0o755)


class Fake:
    def __init__(self, name: str, path: str, args: list[str]) -> None:
        self.name = name
        self.path = Path(path)
        self.args = args
        self.state = Path(os.environ["FAKE_STATE"])
        self.mutating = False
        self.extra: dict[str, object] = {}

    def log(self) -> None:
        record = {"cmd": self.name, "args": self.args, "mutating": self.mutating, **self.extra}
        with open(os.environ["FAKE_LOG"], "a", encoding="utf-8") as f:
            f.write(json.dumps(record) + "\n")

    def unknown(self) -> int:
        sys.stderr.write(f"fake {self.name}: unexpected arguments {self.args}\n")
        return UNKNOWN

    # ---- users and groups ----------------------------------------------------------------------------

    def _user(self, name: str) -> Path:
        return self.state / "users" / name

    def id(self) -> int:
        if self.args == ["-u"]:
            out(os.environ.get("FAKE_UID", "0"))
            return 0
        if len(self.args) == 2 and self.args[0] == "-nG":
            user = self._user(self.args[1])
            if not user.exists():
                sys.stderr.write(f"id: '{self.args[1]}': no such user\n")
                return 1
            out(" ".join(user.read_text().split()))
            return 0
        return self.unknown()

    def getent(self) -> int:
        if len(self.args) != 2:
            return self.unknown()
        db, key = self.args
        if db == "passwd":
            if not self._user(key).exists():
                return 2
            out(f"{key}:x:999:999::/var/lib/{key}:/usr/sbin/nologin")
            return 0
        if db == "group":
            if key in os.environ.get("FAKE_MISSING_GROUPS", "").split():
                return 2
            out(f"{key}:x:20:")
            return 0
        return self.unknown()

    def useradd(self) -> int:
        self.mutating = True
        name = self.args[-1]
        user = self._user(name)
        if user.exists():
            sys.stderr.write(f"useradd: user '{name}' already exists\n")
            return 9
        user.parent.mkdir(parents=True, exist_ok=True)
        user.write_text(name + "\n")
        return 0

    def usermod(self) -> int:
        self.mutating = True
        if len(self.args) != 3 or self.args[0] != "-aG":
            return self.unknown()
        user = self._user(self.args[2])
        if not user.exists():
            return 6
        user.write_text(user.read_text() + self.args[1] + "\n")
        return 0

    # ---- packages --------------------------------------------------------------------------------------

    def dpkg_query(self) -> int:
        if len(self.args) != 3 or self.args[0] != "-W" or not self.args[1].startswith("-f="):
            return self.unknown()
        if (self.state / "pkgs" / self.args[2]).exists():
            sys.stdout.write("ii ")
            return 0
        sys.stderr.write(f"dpkg-query: no packages found matching {self.args[2]}\n")
        return 1

    def apt_get(self) -> int:
        self.mutating = True
        self.extra["env"] = os.environ.get("DEBIAN_FRONTEND")
        if "update" in self.args:
            return 0
        if "install" in self.args:
            pkgs = [a for a in self.args[self.args.index("install") + 1:] if not a.startswith("-")]
            for pkg in pkgs:
                (self.state / "pkgs").mkdir(parents=True, exist_ok=True)
                (self.state / "pkgs" / pkg).touch()
            return 0
        return self.unknown()

    def apt_cache(self) -> int:
        """`apt-cache policy PKG`: a candidate for every package but those in FAKE_APT_UNAVAILABLE, of which
        apt's lists know nothing (as plain Debian knows nothing of the Raspberry Pi archive's picamera2)."""
        if len(self.args) != 2 or self.args[0] != "policy":
            return self.unknown()
        pkg = self.args[1]
        if pkg in os.environ.get("FAKE_APT_UNAVAILABLE", "").split():
            return 0
        installed = "1.0" if (self.state / "pkgs" / pkg).exists() else "(none)"
        out(f"{pkg}:\n  Installed: {installed}\n  Candidate: 1.0\n  Version table:\n     1.0 500")
        return 0

    # ---- systemd, udev, raspi-config, camera -------------------------------------------------------------

    def systemctl(self) -> int:
        args = list(self.args)
        root = None
        if args and args[0].startswith("--root="):
            root = Path(args.pop(0)[len("--root="):])
        if args == ["daemon-reload"]:
            self.mutating = True
            return 0
        if len(args) != 2 or args[0] not in ("is-enabled", "enable", "disable"):
            return self.unknown()
        if root is None:
            sys.stderr.write("fake systemctl: refusing to touch the live system without --root\n")
            return UNKNOWN
        verb, unit = args
        link = root / "etc/systemd/system/multi-user.target.wants" / unit
        if verb == "is-enabled":
            enabled = link.is_symlink()
            out("enabled" if enabled else "disabled")
            return 0 if enabled else 1
        self.mutating = True
        if verb == "enable":
            link.parent.mkdir(parents=True, exist_ok=True)
            link.symlink_to(f"/etc/systemd/system/{unit}")
        elif link.is_symlink():
            link.unlink()
        return 0

    def udevadm(self) -> int:
        self.mutating = True
        return 0

    def raspi_config(self) -> int:
        self.mutating = True
        return 0

    def rpicam_hello(self) -> int:
        if self.args != ["--list-cameras"]:
            return self.unknown()
        if os.environ.get("FAKE_CAMERA") == "1":
            out("Available cameras\n-----------------\n0 : ov5647 [2592x1944 10-bit GBRG] (/base/soc/i2c0/ov5647@36)")
        else:
            out("No cameras available!")
        return 0

    # ---- Python: the system interpreter and the venv's ------------------------------------------------

    def system_python(self) -> int:
        if self.args[:2] == ["-m", "venv"]:
            self.mutating = True
            opts = self.args[2:-1]
            venv = Path(self.args[-1])
            if "--clear" in opts and venv.exists():
                shutil.rmtree(venv)
            (venv / "bin").mkdir(parents=True, exist_ok=True)
            install_stub(venv / "bin" / "python", "venv_python")
            system = "true" if "--system-site-packages" in opts else "false"
            (venv / "pyvenv.cfg").write_text(f"home = /usr/bin\ninclude-system-site-packages = {system}\n")
            return 0
        if len(self.args) == 2 and self.args[0] == "-c":
            if "numpy" in self.args[1]:
                version = os.environ.get("FAKE_NUMPY_VERSION")
                if not version:
                    sys.stderr.write("ModuleNotFoundError: No module named 'numpy'\n")
                    return 1
                out(version)
                return 0
            return subprocess.run([sys.executable, *self.args], check=False).returncode
        return self.unknown()

    def venv_python(self) -> int:
        if self.args[:3] == ["-m", "pip", "install"]:
            self.mutating = True
            if "-c" in self.args:
                self.extra["constraints"] = Path(self.args[self.args.index("-c") + 1]).read_text()
            source = Path(self.args[-1])
            self.extra["source_has_pyproject"] = (source / "pyproject.toml").is_file()
            self.extra["source_has_caches"] = any(source.rglob("__pycache__"))
            script = self.path.parent / "lanepilot"
            script.write_text("#!/bin/sh\necho fake lanepilot\n")
            script.chmod(0o755)
            return 0
        if self.args == ["-c", "import picamera2"]:
            return 0 if os.environ.get("FAKE_PICAMERA2") == "1" else 1
        return self.unknown()


def main(argv: list[str]) -> int:
    name, path, args = argv[0], argv[1], argv[2:]
    fake = Fake(name, path, args)
    handler = getattr(fake, name.replace("-", "_"), None)
    code = fake.unknown() if handler is None else handler()
    fake.extra["rc"] = code
    fake.log()
    return code


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
