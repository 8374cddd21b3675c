"""Old import paths that still work, with a warning: how a moved name stays reachable.

When a public name moves to another module, the module it left keeps a table of what
moved where and a module-level ``__getattr__`` that hands the name over through
:func:`deprecated_alias`. The name is looked up by its new module's *name*, at first use:
the old module imports nothing from the new one, so a module low in the layers (such as
:mod:`ctxmem.predict`) can point at one above it without an import running upwards.

Examples
--------
>>> import warnings
>>> with warnings.catch_warnings(record=True) as caught:
...     warnings.simplefilter("always")
...     fn = deprecated_alias("ctxmem.old", "dumps", "json")
>>> fn({"milk": 1})
'{"milk": 1}'
>>> print(caught[0].message)
ctxmem.old.dumps moved to json.dumps; import it from there (the old path goes in ctxmem 0.3).
"""

from __future__ import annotations

import importlib
import warnings
from collections.abc import Mapping
from typing import Any

__all__ = ["REMOVED_IN", "deprecated_alias", "moved_module", "moved_names"]

#: The release that drops the old paths.
REMOVED_IN = "0.3"


def deprecated_alias(old_module: str, name: str, new_module: str) -> Any:
    """``new_module.name``, with a :class:`DeprecationWarning` that it left ``old_module``.

    Parameters
    ----------
    old_module : str
        The module the name was imported from (it calls this from its ``__getattr__``).
    name : str
        The name, the same in both modules.
    new_module : str
        The module that holds it now.
    """
    warnings.warn(
        f"{old_module}.{name} moved to {new_module}.{name}; import it from there "
        f"(the old path goes in ctxmem {REMOVED_IN}).",
        DeprecationWarning,
        stacklevel=3,  # the user's line: this function, the module's __getattr__, the caller
    )
    return getattr(importlib.import_module(new_module), name)


def moved_names(old_module: str, moved: Mapping[str, str]) -> tuple[Any, Any]:
    """A module's ``__getattr__`` and ``__dir__`` for the names of ``moved`` (name -> module).

    For a module that only forwards names that left it::

        __getattr__, __dir__ = moved_names(__name__, {"GroceryReminder": "ctxmem.runtime"})
    """

    def __getattr__(name: str) -> Any:
        if name in moved:
            return deprecated_alias(old_module, name, moved[name])
        raise AttributeError(f"module {old_module!r} has no attribute {name!r}")

    def __dir__() -> list[str]:
        return sorted(moved)

    return __getattr__, __dir__


def moved_module(old_module: str, new_module: str) -> tuple[Any, Any]:
    """A module's ``__getattr__`` and ``__dir__`` for a module that moved whole.

    Every public name of ``new_module`` is found on the old one, with a
    :class:`DeprecationWarning`; ``new_module`` is imported at the first such lookup.
    """

    def __getattr__(name: str) -> Any:
        if not name.startswith("_") and hasattr(importlib.import_module(new_module), name):
            return deprecated_alias(old_module, name, new_module)
        raise AttributeError(f"module {old_module!r} has no attribute {name!r}")

    def __dir__() -> list[str]:
        return sorted(n for n in dir(importlib.import_module(new_module)) if not n.startswith("_"))

    return __getattr__, __dir__
