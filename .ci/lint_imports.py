"""Run import-linter's contracts (pyproject.toml) on lanepilot as installed, without installing it.

The checkout maps folders to packages (``bus/`` is ``lanepilot.bus``, see ``[tool.setuptools]
package-dir``); import-linter reads a package's folder tree. So the Python files are laid out in a
temporary folder as an install would lay them out, and lint-imports runs on that.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def lay_out(target: Path) -> None:
    package_dir = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["package-dir"]
    for package, folder in sorted(package_dir.items(), key=lambda item: item[0].count(".")):
        dest = target.joinpath(*package.split("."))
        shutil.copytree(ROOT / folder, dest, dirs_exist_ok=True,
                        ignore=lambda d, names: [n for n in names if not (n.endswith(".py") or os.path.isdir(
                            os.path.join(d, n))) or n in ("__pycache__", "build", "tests")])


def main() -> int:
    with tempfile.TemporaryDirectory(prefix="lanepilot-layers-") as tmp:
        lay_out(Path(tmp))
        env = {**os.environ, "PYTHONPATH": tmp}
        lint = Path(sys.executable).with_name("lint-imports")
        return subprocess.run([str(lint), str(ROOT / "pyproject.toml"), "--no-cache"], cwd=tmp, env=env).returncode


if __name__ == "__main__":
    raise SystemExit(main())
