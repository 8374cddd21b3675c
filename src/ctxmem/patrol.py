"""Deprecated: the patrol policies moved to :mod:`ctxmem.reasoning.patrol`.

Each name is still found here, with a :class:`DeprecationWarning`; import it from
:mod:`ctxmem.reasoning.patrol` instead. This module goes in ctxmem 0.3.
"""

from __future__ import annotations

from ctxmem._deprecation import moved_names

_MOVED = {
    "PATROL_POLICIES": "ctxmem.reasoning.patrol",
    "ActivePatrol": "ctxmem.reasoning.patrol",
    "CyclicPatrol": "ctxmem.reasoning.patrol",
    "PatrolPolicy": "ctxmem.reasoning.patrol",
    "RandomPatrol": "ctxmem.reasoning.patrol",
    "ScheduledPatrol": "ctxmem.reasoning.patrol",
    "make_patrol": "ctxmem.reasoning.patrol",
    "register_patrol": "ctxmem.reasoning.patrol",
}
__all__ = sorted(_MOVED)
__getattr__, __dir__ = moved_names(__name__, _MOVED)
