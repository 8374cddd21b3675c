"""Fixtures the runtime's tests share."""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

WORKER = Path(__file__).with_name("_workers.py")


@pytest.fixture
def holder(db: Path) -> Iterator[Callable[[int], int]]:
    """Start a second process that records views and keeps ``db`` open; returns its seq."""
    procs: list[subprocess.Popen[str]] = []

    def start(views: int) -> int:
        proc = subprocess.Popen(
            [sys.executable, str(WORKER), "hold", str(db), str(views)],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        procs.append(proc)
        assert proc.stdout is not None
        line = proc.stdout.readline()
        assert line.startswith("ready "), proc.stderr.read() if proc.stderr else line
        return int(line.split()[1])

    yield start
    for proc in procs:
        proc.communicate(timeout=60)
        assert proc.returncode == 0
