"""Deprecated: the grocery list moved to :mod:`ctxmem.runtime`.

Each name is still found here, with a :class:`DeprecationWarning`; import it from
:mod:`ctxmem.runtime` instead. This module goes in ctxmem 0.3.
"""

from __future__ import annotations

from ctxmem._deprecation import moved_names
from ctxmem.runtime import grocery as _new

__all__ = list(_new.__all__)
__getattr__, __dir__ = moved_names(__name__, dict.fromkeys(__all__, "ctxmem.runtime"))
