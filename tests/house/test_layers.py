"""The house keeps its shape: layers, no circle, modules of one size, and the build fails
when someone breaks it.

``lint-imports`` checks the contracts of ``pyproject.toml`` (``.ci/run`` runs it too). The
tests below run it on the package as it is, and on copies of it with one import added that a
newcomer might add, to show that each such import fails the build.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = ROOT / "src" / "ctxmem"
LINT_IMPORTS = Path(sys.executable).with_name("lint-imports")
#: Modules allowed over :data:`MAX_LINES`: the Darknet parser, one grammar and its layers.
LONG_MODULES = {"perception/darknet.py"}
MAX_LINES = 1000

pytestmark = pytest.mark.skipif(
    not LINT_IMPORTS.exists(), reason="import-linter is not installed (pip install -e '.[test]')"
)


def lint_imports(root: Path) -> subprocess.CompletedProcess[str]:
    """``lint-imports`` on the package under ``root/src`` with ``root/pyproject.toml``."""
    env = {**os.environ, "PYTHONPATH": str(root / "src")}
    return subprocess.run(
        [str(LINT_IMPORTS), "--no-cache", "--no-logo", str(root / "pyproject.toml")],
        cwd=root,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )


def copy_with(tmp_path: Path, module: str, added: str) -> Path:
    """A copy of the package and its contracts, with ``added`` appended to ``module``."""
    shutil.copytree(PACKAGE, tmp_path / "src" / "ctxmem", ignore=shutil.ignore_patterns("*.pyc"))
    shutil.copy(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    target = tmp_path / "src" / "ctxmem" / module
    with target.open("a", encoding="utf-8") as f:
        f.write("\n" + added + "\n")
    return tmp_path


def test_the_package_keeps_its_layers_and_has_no_circle() -> None:
    result = lint_imports(ROOT)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "0 broken" in result.stdout


@pytest.mark.parametrize(
    ("module", "added", "said"),
    [
        # the model reaching up into the runtime, even only for a type
        (
            "encoding.py",
            "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n"
            "    from ctxmem.runtime import GroceryReminder",
            "ctxmem.encoding is not allowed to import ctxmem.runtime",
        ),
        # a reasoner reaching into the command line from inside a function
        (
            "reasoning/product.py",
            "def _late() -> None:\n    from ctxmem.cli import main",
            "ctxmem.reasoning is not allowed to import ctxmem.cli",
        ),
        # a circle inside a package: the metrics importing the runner that imports them
        ("sim/metrics.py", "import ctxmem.sim.runner", "No cycles are allowed in ctxmem.sim"),
    ],
)
def test_an_upward_import_or_a_circle_fails_the_build(
    tmp_path: Path, module: str, added: str, said: str
) -> None:
    result = lint_imports(copy_with(tmp_path, module, added))
    assert result.returncode == 1, result.stdout
    assert said in " ".join(result.stdout.split()), result.stdout


def test_a_module_in_no_layer_fails_the_build(tmp_path: Path) -> None:
    root = copy_with(tmp_path, "encoding.py", "")
    (root / "src" / "ctxmem" / "newpart.py").write_text('"""A part nobody placed."""\n')
    result = lint_imports(root)
    assert result.returncode == 1 and "ctxmem.newpart" in result.stdout, result.stdout


def test_no_module_is_over_a_thousand_lines() -> None:
    long = {
        str(p.relative_to(PACKAGE)): n
        for p in PACKAGE.rglob("*.py")
        if (n := len(p.read_text(encoding="utf-8").splitlines())) > MAX_LINES
    }
    assert set(long) <= LONG_MODULES, long
