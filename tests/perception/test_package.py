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


def test_the_torch_free_names_resolve_without_torch() -> None:
    import subprocess
    import sys

    code = (
        "import sys\n"
        "sys.modules['torch'] = None\n"
        "import ctxmem.perception as p\n"
        "from ctxmem.exceptions import MissingDependencyError\n"
        "assert p.NearestClassMean and p.load_classifier and p.find_category_images\n"
        "for name in ('PerceptionPipeline', 'crop_boxes', 'load_backbone'):\n"
        "    try:\n"
        "        getattr(p, name)\n"
        "    except MissingDependencyError as e:\n"
        "        assert \"pip install 'ctxmem[perception]'\" in str(e)\n"
        "    else:\n"
        "        raise SystemExit(name)\n"
        "print('ok')\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.stdout.strip() == "ok", done.stderr
