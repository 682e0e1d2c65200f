"""The layers contract (pyproject.toml, run by ``./dev lint``) holds on the tree, and would catch a break."""

from __future__ import annotations

import importlib.util
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LINT = Path(sys.executable).with_name("lint-imports")

pytestmark = pytest.mark.skipif(not LINT.exists(), reason="import-linter is not installed (the dev extra)")


def _lay_out(target: Path) -> None:
    spec = importlib.util.spec_from_file_location("lint_imports", ROOT / ".ci" / "lint_imports.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    module.lay_out(target)


def _lint(tree: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(LINT), str(ROOT / "pyproject.toml"), "--no-cache"], cwd=tree, capture_output=True,
                          text=True, env={"PYTHONPATH": str(tree), "PATH": "/usr/bin:/bin"}, timeout=300)


def test_the_tree_keeps_both_contracts(tmp_path: Path) -> None:
    _lay_out(tmp_path)
    result = _lint(tmp_path)
    assert result.returncode == 0, result.stdout[-3000:]
    assert "Contracts: 2 kept, 0 broken." in result.stdout


@pytest.mark.parametrize(("where", "imports"), [
    ("base/bad.py", "import lanepilot.launch.launcher"),
    ("bus/bad.py", "import lanepilot.stages.transform"),
    ("stages/bad.py", "import lanepilot.tools.top"),
])
def test_an_upward_import_breaks_the_contract(tmp_path: Path, where: str, imports: str) -> None:
    _lay_out(tmp_path)
    (tmp_path / "lanepilot" / where).write_text(f'"""Planted."""\n\n{imports}\n')
    result = _lint(tmp_path)
    assert result.returncode != 0
    assert "layers: cli, tools, launcher, stages and the simulated world, bus, base BROKEN" in result.stdout
    assert f"{where.replace('/', '.').removesuffix('.py')}" in result.stdout


def test_a_cycle_between_packages_breaks_the_contract(tmp_path: Path) -> None:
    _lay_out(tmp_path)
    (tmp_path / "lanepilot" / "tools" / "evaluation" / "bad.py").write_text(
        '"""Planted."""\n\nimport lanepilot.tools.view\n')
    view = tmp_path / "lanepilot" / "tools" / "view" / "bad.py"
    view.write_text('"""Planted."""\n\nimport lanepilot.tools.evaluation\n')
    result = _lint(tmp_path)
    assert result.returncode != 0
    assert "no import cycles between packages BROKEN" in result.stdout
    shutil.rmtree(tmp_path / "lanepilot")
