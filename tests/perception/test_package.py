"""The package's lazy public surface."""

from __future__ import annotations

import importlib

import pytest
from tests.fresh_python import run_python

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


def _refused_without_torch(before: str, expressions: list[str], hint: str = "") -> None:
    """Where torch cannot be imported, ``before`` runs and each expression raises
    MissingDependencyError, with ``hint`` in its message."""
    code = "import ctxmem.perception as p\nfrom ctxmem.exceptions import MissingDependencyError\n"
    code += before
    for expression in expressions:
        code += (
            f"try:\n    {expression}\nexcept MissingDependencyError as e:\n"
            f"    assert {hint!r} in str(e)\nelse:\n    raise SystemExit({expression!r})\n"
        )
    done = run_python(code + "print('ok')\n", blocked=["torch"])
    assert done.stdout.strip() == "ok", done.stderr


def test_the_torch_free_names_resolve_without_torch() -> None:
    _refused_without_torch(
        "assert p.NearestClassMean and p.load_classifier and p.find_category_images\n",
        [f"p.{name}" for name in ("PerceptionPipeline", "crop_boxes", "load_backbone")],
        hint="pip install 'ctxmem[perception]'",
    )


def test_perception_modules_without_torch_raise_missing_dependency() -> None:
    modules = ("pipeline", "backbone", "preprocess", "efficientnet", "resnet")
    imports = [f"import ctxmem.perception.{name}" for name in modules]
    _refused_without_torch("", [*imports, "p.PerceptionPipeline"])
