"""Deprecated: durable memory moved to :mod:`ctxmem.runtime`.

``GroceryReminder.open(path, ...)`` makes a reminder that a database keeps (the class
``DurableReminder`` is no more: storage is composed into the reminder); the database's
file, events and checks are in :mod:`ctxmem.runtime`. Each name below is still found
here, with a :class:`DeprecationWarning`. This module goes in ctxmem 0.3.
"""

from __future__ import annotations

import os
import warnings
from typing import Any

from ctxmem._deprecation import REMOVED_IN, deprecated_alias
from ctxmem.runtime import GroceryReminder
from ctxmem.runtime import check as _check
from ctxmem.runtime import log as _log

#: What moved: the database file and its events to :mod:`ctxmem.runtime.log`, its check to
#: :mod:`ctxmem.runtime.check` (both also importable from :mod:`ctxmem.runtime`).
_MOVED = {
    **dict.fromkeys(_log.__all__, "ctxmem.runtime.log"),
    **dict.fromkeys(_check.__all__, "ctxmem.runtime.check"),
}


class _DurableReminderType(type):
    """``DurableReminder(path, ...)`` opens a durable reminder; ``isinstance`` asks if one is."""

    def __instancecheck__(cls, instance: Any) -> bool:
        return isinstance(instance, GroceryReminder) and instance.durable

    def __call__(cls, path: str | os.PathLike[str], **params: Any) -> GroceryReminder:
        return GroceryReminder.open(path, **params)


class _DurableReminder(metaclass=_DurableReminderType):
    """What ``ctxmem.store.DurableReminder`` was: a reminder bound to a database.

    Calling it is ``GroceryReminder.open(path, **params)``; a reminder is an instance of
    it when a database keeps it (:attr:`GroceryReminder.durable`).
    """


def __getattr__(name: str) -> Any:
    if name == "DurableReminder":
        warnings.warn(
            "ctxmem.store.DurableReminder is no more: GroceryReminder.open(path, ...) makes "
            "a durable reminder (import GroceryReminder from ctxmem.runtime; the old path "
            f"goes in ctxmem {REMOVED_IN}).",
            DeprecationWarning,
            stacklevel=2,
        )
        return _DurableReminder
    if name in _MOVED:
        return deprecated_alias(__name__, name, _MOVED[name])
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*_MOVED, "DurableReminder"])
