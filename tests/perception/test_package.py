"""The package's lazy public surface."""

from __future__ import annotations

import importlib

import pytest

import ctxmem.perception as perception


def test_every_public_name_resolves() -> None:
    pytest.importorskip("torch", reason="perception needs torch (ctxmem[perception])")
    for name in perception.__all__:
        obj = getattr(perception, name)
        module = importlib.import_module(obj.__module__)
        assert getattr(module, name) is obj
    assert sorted(dir(perception)) == sorted(perception.__all__)


def test_unknown_name_is_an_attribute_error() -> None:
    with pytest.raises(AttributeError, match="no attribute 'Yolo9000'"):
        _ = perception.Yolo9000
