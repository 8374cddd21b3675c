"""Late imports of optional dependencies, with the extra to install in the message."""

from __future__ import annotations

import importlib
from types import ModuleType

from ctxmem.exceptions import MissingDependencyError

__all__ = ["require"]


def require(module: str, extra: str) -> ModuleType:
    """Import ``module`` or raise :class:`MissingDependencyError` naming ``extra``.

    Examples
    --------
    >>> np = require("numpy", "core")
    >>> np.__name__
    'numpy'
    """
    try:
        return importlib.import_module(module)
    except ImportError as e:
        raise MissingDependencyError(
            f"{module!r} is needed for this; install it with: pip install 'ctxmem[{extra}]'"
        ) from e
