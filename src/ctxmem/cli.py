"""The ``ctxmem`` command.

Each sub-command lives in the module that owns its work and exposes
``register(subparsers)``, which adds its parser and sets ``func`` on it. This
module only assembles them, so ``ctxmem --help`` stays cheap: heavy imports
(torch, matplotlib, dask) happen inside the command functions.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from ctxmem import __version__
from ctxmem.exceptions import CtxmemError

__all__ = ["build_parser", "main"]

#: Modules that contribute sub-commands, in the order ``--help`` lists them.
COMMAND_MODULES: tuple[str, ...] = (
    "ctxmem.demo",
    "ctxmem.sim.cli",
    "ctxmem.perception.cli",
    "ctxmem.bench",
    "ctxmem.store_cli",
)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every registered sub-command."""
    parser = argparse.ArgumentParser(
        prog="ctxmem",
        description="Contextual memory for household robots: a grocery reminder that "
        "remembers what it saw and does not nag.",
    )
    parser.add_argument("--version", action="version", version=f"ctxmem {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``ctxmem`` command; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "func", None) is None:
        parser.print_help()
        return 2
    try:
        status = args.func(args)
    except CtxmemError as e:
        print(f"ctxmem {args.command}: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    return int(status or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
