"""Fixtures of the browser tests: one Debian Chromium per module, a fresh demo server per test."""

from __future__ import annotations

import shutil
from collections.abc import Iterator
from typing import Any

import pytest
from tests.gui.browser import Server, chromium, serve


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    """Debian's headless Chromium with a fresh profile (the modules skip without it)."""
    executable = shutil.which("chromium")
    assert executable is not None
    with chromium(executable) as context:
        yield context


@pytest.fixture
def demo() -> Iterator[Server]:
    """A fresh simulated home (seed 0) for one test."""
    with serve("--demo", "--seed", "0") as server:
        yield server
