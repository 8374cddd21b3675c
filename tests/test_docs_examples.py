"""The Python examples of the user guides run as written."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

DOCS = Path(__file__).resolve().parents[1] / "docs"


def python_blocks(page: str) -> list[str]:
    text = (DOCS / page).read_text(encoding="utf-8")
    return re.findall(r"```python\n(.*?)```", text, flags=re.S)


def test_core_guide_runs_and_says_what_it_shows() -> None:
    (block,) = python_blocks("core.md")
    namespace: dict[str, object] = {}
    exec(compile(block, "docs/core.md", "exec"), namespace)
    report = namespace["report"]
    assert (report.missing, report.in_storage) == (("milk",), ("cereal",))  # type: ignore[attr-defined]


@pytest.mark.parametrize("page", ["sustain.md"])
def test_guides_run(page: str) -> None:
    for block in python_blocks(page):
        exec(compile(block, f"docs/{page}", "exec"), {})
