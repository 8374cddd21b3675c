"""The examples in the core's docstrings run and print what they say."""

from __future__ import annotations

import doctest
import importlib

import pytest

MODULES = [
    "ctxmem._optional",
    "ctxmem.encoding",
    "ctxmem.stcm",
    "ctxmem.ltcm",
    "ctxmem.predict",
    "ctxmem.runtime.backup",
    "ctxmem.robot.driver",
    "ctxmem.runtime.grocery",
    "ctxmem.runtime.reminder",
    "ctxmem.sustain",
    "ctxmem._sustain_equations",
    "ctxmem._json",
    "ctxmem._catlearn",
    "ctxmem.reasoning.decision",
    "ctxmem.reasoning.patrol",
    "ctxmem._deprecation",
    "ctxmem._parallel",
    "ctxmem._render",
    "ctxmem.sim.calibration",
    "ctxmem.sim.compare",
    "ctxmem.gui.demo",
]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name: str) -> None:
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 0, f"{name} has no docstring example"
    assert result.failed == 0
