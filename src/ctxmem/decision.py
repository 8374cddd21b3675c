"""Deprecated: the decision rules moved to :mod:`ctxmem.reasoning.decision`.

Each name is still found here, with a :class:`DeprecationWarning`; import it from
:mod:`ctxmem.reasoning.decision` instead. This module goes in ctxmem 0.3.
"""

from __future__ import annotations

from ctxmem._deprecation import moved_names
from ctxmem.reasoning import decision as _new

__all__ = list(_new.__all__)
__getattr__, __dir__ = moved_names(__name__, dict.fromkeys(__all__, "ctxmem.reasoning.decision"))
