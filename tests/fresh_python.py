"""A new interpreter of this environment for the tests: what a script prints, what an import
pulls in."""

from __future__ import annotations

import ast
import subprocess
import sys
from collections.abc import Sequence


def run_python(code: str, *, blocked: Sequence[str] = ()) -> subprocess.CompletedProcess[str]:
    """``code`` run by a new interpreter, as if the modules ``blocked`` were not installed;
    its output captured (``sys`` is imported before the code runs)."""
    lines = ["import sys", *(f"sys.modules[{m!r}] = None  # as if not installed" for m in blocked)]
    script = "\n".join([*lines, code])
    return subprocess.run([sys.executable, "-c", script], capture_output=True, text=True)


def imported(code: str, modules: Sequence[str]) -> list[str]:
    """Those of ``modules``, sorted, that a new interpreter has imported after running ``code``."""
    done = run_python(f"{code}\nprint(sorted(m for m in {tuple(modules)!r} if m in sys.modules))")
    assert done.returncode == 0, done.stderr
    found: list[str] = ast.literal_eval(done.stdout.strip())
    return found
