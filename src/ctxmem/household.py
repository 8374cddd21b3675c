"""Deprecated: the runtime's reminder moved to :mod:`ctxmem.runtime`.

Each name is still found here, with a :class:`DeprecationWarning`; import it from
:mod:`ctxmem.runtime` instead. This module goes in ctxmem 0.3.
"""

from __future__ import annotations

from ctxmem._deprecation import moved_names

_MOVED = {
    "MAX_EPOCHS": "ctxmem.runtime",
    "GroceryReminder": "ctxmem.runtime",
    "Look": "ctxmem.runtime",
}
__all__ = sorted(_MOVED)
__getattr__, __dir__ = moved_names(__name__, _MOVED)
