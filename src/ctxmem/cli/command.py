"""The ``ctxmem`` command: its sub-commands assembled, and every error made one line.

Each sub-command lives in a module of this package that exposes
``register(subparsers)``, which adds its parser and sets ``func`` on it; the options
several commands share are written once in :mod:`ctxmem.cli.options`. This module only
assembles them, so ``ctxmem --help`` stays cheap: heavy imports (torch, matplotlib, dask,
the robot's binding) happen inside the command functions.

:func:`main` turns every error into one line on stderr and an exit status:

======  ==================================================================
status  meaning
======  ==================================================================
0       done
1       an unexpected failure (a bug or the system: one line, no traceback)
2       a bad command line, a bad value or a bad input file
130     interrupted (Ctrl-C)
141     the reader of the output went away (``ctxmem ... | head``)
======  ==================================================================
"""

from __future__ import annotations

import argparse
import contextlib
import os
import re
import sys
from collections.abc import Sequence
from types import ModuleType

from ctxmem import __version__
from ctxmem.cli import context, demo, gui, perception, robot, shj, sim, store
from ctxmem.cli.options import EXIT_USAGE, CommandParser, command_parser, in_cli_terms, one_line
from ctxmem.exceptions import CtxmemError
from ctxmem.perception.threads import prefer_passive_wait

__all__ = [
    "COMMANDS",
    "EXIT_BROKEN_PIPE",
    "EXIT_FAILURE",
    "EXIT_INTERRUPTED",
    "EXIT_USAGE",
    "build_parser",
    "main",
]

#: Exit status of an unexpected failure (reported in one line).
EXIT_FAILURE = 1
#: Exit status after Ctrl-C, as a shell reports a process stopped by SIGINT.
EXIT_INTERRUPTED = 130
#: Exit status when the output's reader went away, as a shell reports SIGPIPE.
EXIT_BROKEN_PIPE = 141

#: The modules that contribute sub-commands, in the order ``--help`` lists them.
COMMANDS: tuple[ModuleType, ...] = (demo, sim, perception, shj, store, context, robot, gui)

#: Set this environment variable to see the traceback of an unexpected failure.
DEBUG_ENV = "CTXMEM_DEBUG"


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every registered sub-command."""
    parser = CommandParser(
        prog="ctxmem",
        description="Contextual memory for household robots: a grocery reminder that "
        "remembers what it saw and does not nag.",
        epilog="Exit status: 0 done, 2 bad command line or input, 1 unexpected failure, "
        "130 interrupted, 141 output closed early.",
    )
    parser.add_argument("--version", action="version", version=f"ctxmem {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for module in COMMANDS:
        module.register(sub)
    return parser


#: A value that starts with a dash followed by a digit or a dot (``-3:2``, ``-1-6``,
#: ``-.5``): argparse would take it for an unknown option, so :func:`_join_dashed_values`
#: glues it to its flag (``--seeds=-3:2``) and the flag's own type judges it.
_DASHED_VALUE = re.compile(r"-(\d|\.\d|inf|nan)", re.IGNORECASE)


def _flags_without_value(parser: argparse.ArgumentParser) -> set[str]:
    """Every flag, in ``parser`` and its sub-commands, that takes no value (``--json``)."""
    out: set[str] = set()
    todo = [parser]
    while todo:
        p = todo.pop()
        for action in p._actions:  # argparse keeps no public list of a parser's actions
            if isinstance(action, argparse._SubParsersAction):
                todo.extend(action.choices.values())
            elif action.option_strings and action.nargs == 0:
                out.update(action.option_strings)
    return out


def _join_dashed_values(argv: Sequence[str], no_value: set[str]) -> list[str]:
    """Glue a dashed value to its long flag (``--seeds -3:2`` -> ``--seeds=-3:2``)."""
    out: list[str] = []
    i = 0
    while i < len(argv):
        a = argv[i]
        if a == "--":
            out.extend(argv[i:])
            break
        nxt = argv[i + 1] if i + 1 < len(argv) else None
        if (
            a.startswith("--")
            and "=" not in a
            and a not in no_value
            and nxt is not None
            and _DASHED_VALUE.match(nxt)
        ):
            out.append(f"{a}={nxt}")
            i += 2
            continue
        out.append(a)
        i += 1
    return out


def _exit_code(e: SystemExit) -> int:
    if e.code is None:
        return 0
    return e.code if isinstance(e.code, int) else EXIT_USAGE


def _command_name(args: argparse.Namespace) -> str:
    parts = ["ctxmem"]
    for key in ("command", "bench_command", "context_command"):
        v = getattr(args, key, None)
        if isinstance(v, str):
            parts.append(v)
    return " ".join(parts)


def _quiet_stdout() -> None:
    """Point stdout at the null device, so the interpreter's last flush cannot fail."""
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):
        return  # not a real file (a test's capture): nothing left to flush into a pipe
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, fd)
    os.close(devnull)


def _report(prog: str, message: str) -> None:
    with contextlib.suppress(OSError, ValueError):  # stderr is gone too: nothing to say
        print(f"{prog}: error: {one_line(message)}", file=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``ctxmem`` command; returns the exit status (never raises).

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments after ``ctxmem`` (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        0 done; 2 a bad command line, value or input file; 1 an unexpected
        failure; 130 interrupted; 141 the output's reader went away. Every
        error is one line on stderr (a command line of the wrong shape also
        shows the sub-command's usage); no traceback reaches the user (set
        ``CTXMEM_DEBUG=1`` to see one of an unexpected failure).
    """
    prog = "ctxmem"
    parser: argparse.ArgumentParser | None = None
    args: argparse.Namespace | None = None
    # before anything imports torch: its idle OpenMP threads then sleep instead of spinning
    # on cores the robot shares (see ctxmem.perception.threads)
    prefer_passive_wait()
    try:
        parser = build_parser()
        raw = list(sys.argv[1:] if argv is None else argv)
        try:
            args = parser.parse_args(_join_dashed_values(raw, _flags_without_value(parser)))
        except SystemExit as e:  # argparse: --help, --version or a usage error
            sys.stdout.flush()
            return _exit_code(e)
        prog = _command_name(args)
        if getattr(args, "func", None) is None:
            try:
                parser.error("give a command (ctxmem --help lists them)")
            except SystemExit as e:
                return _exit_code(e)
        try:
            status = args.func(args)
        except SystemExit as e:  # a sub-command's parser.error()
            sys.stdout.flush()
            return _exit_code(e)
        sys.stdout.flush()
        return int(status or 0)
    except CtxmemError as e:
        message = str(e)
        if parser is not None:  # the API's parameters named as the command's options
            message = in_cli_terms(message, command_parser(parser, args), args)
        _report(prog, message)
        return EXIT_USAGE
    except KeyboardInterrupt:
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        _quiet_stdout()
        return EXIT_BROKEN_PIPE
    except OSError as e:
        where = f" {e.filename!r}" if e.filename else ""
        _report(prog, f"{e.strerror or e}{':' if where else ''}{where}")
        return EXIT_FAILURE
    except Exception as e:
        if os.environ.get(DEBUG_ENV):
            raise
        _report(
            prog,
            f"unexpected {type(e).__name__}: {e} (this is a bug in ctxmem; "
            f"run again with {DEBUG_ENV}=1 to see where, and report it)",
        )
        return EXIT_FAILURE


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
