"""The command line: ``ctxmem`` and its sub-commands.

:func:`main` runs the command (:mod:`ctxmem.cli.command`); the options several commands
share, and the value types of every flag, are in :mod:`ctxmem.cli.options`; each
subsystem's sub-commands are a module here (``demo``, ``sim``, ``perception``, ``shj``,
``store``, ``robot``, ``gui``). The command line is the top layer: it may import every
part of ctxmem, and nothing imports it.
"""

from __future__ import annotations

from ctxmem.cli.command import (
    EXIT_BROKEN_PIPE,
    EXIT_FAILURE,
    EXIT_INTERRUPTED,
    build_parser,
    main,
)
from ctxmem.cli.options import (
    EXIT_USAGE,
    BadValue,
    CommandParser,
    choice,
    int_option,
    number_option,
)

__all__ = [
    "EXIT_BROKEN_PIPE",
    "EXIT_FAILURE",
    "EXIT_INTERRUPTED",
    "EXIT_USAGE",
    "BadValue",
    "CommandParser",
    "build_parser",
    "choice",
    "int_option",
    "main",
    "number_option",
]
