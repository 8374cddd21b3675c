"""Deprecated: the simulator's commands moved to :mod:`ctxmem.cli.sim`.

Each name is still found here, with a :class:`DeprecationWarning`; the command line's
shared values (``parse_seeds``, ``MAX_SEEDS``, ``MAX_SEED``) are in
:mod:`ctxmem.cli.options`. This module goes in ctxmem 0.3.
"""

from __future__ import annotations

from ctxmem._deprecation import moved_names

_MOVED = {
    **dict.fromkeys(("MAX_SEED", "MAX_SEEDS", "parse_seeds"), "ctxmem.cli.options"),
    **dict.fromkeys(
        (
            "MAX_GRID_VALUES",
            "MAX_WORK",
            "MAX_WORKERS",
            "MAX_WORK_CEILING",
            "SWEEP_FILES",
            "check_out_folder",
            "check_work",
            "parse_int_list",
        ),
        "ctxmem.cli.sim",
    ),
}
__all__ = sorted(_MOVED)
__getattr__, __dir__ = moved_names(__name__, _MOVED)
