"""Deprecated: the decision rules moved to :mod:`ctxmem.reasoning.decision`.

Each name is still found here, with a :class:`DeprecationWarning`; import it from
:mod:`ctxmem.reasoning.decision` instead. This module goes in ctxmem 0.3.
"""

from __future__ import annotations

from ctxmem._deprecation import moved_names

_MOVED = {
    "best_f1_set": "ctxmem.reasoning.decision",
    "cost_set": "ctxmem.reasoning.decision",
    "expected_f1": "ctxmem.reasoning.decision",
    "expected_f1_by_size": "ctxmem.reasoning.decision",
}
__all__ = sorted(_MOVED)
__getattr__, __dir__ = moved_names(__name__, _MOVED)
