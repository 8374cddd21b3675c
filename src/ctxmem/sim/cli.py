"""Deprecated: the simulator's commands moved to :mod:`ctxmem.cli.sim`.

Each of its names is still found here, with a :class:`DeprecationWarning`; the command
line's shared values (``parse_seeds``, ``MAX_SEEDS``, ``MAX_SEED``) are defined in
:mod:`ctxmem.cli.options`. This module goes in ctxmem 0.3.
"""

from __future__ import annotations

from ctxmem._deprecation import moved_module

__getattr__, __dir__ = moved_module(__name__, "ctxmem.cli.sim")
