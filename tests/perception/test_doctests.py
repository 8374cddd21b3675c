"""The examples in the perception docstrings run."""

from __future__ import annotations

import doctest
import importlib

import pytest

MODULES = ["ncm", "resnet", "efficientnet", "preprocess", "detector", "backbone", "pipeline"]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name: str) -> None:
    if name != "ncm":
        pytest.importorskip("torch", reason="perception needs torch (ctxmem[perception])")
    module = importlib.import_module(f"ctxmem.perception.{name}")
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS)
    assert result.failed == 0
