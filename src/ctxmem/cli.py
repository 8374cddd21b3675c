"""The ``ctxmem`` command.

Each sub-command lives in the module that owns its work and exposes
``register(subparsers)``, which adds its parser and sets ``func`` on it. This
module only assembles them, so ``ctxmem --help`` stays cheap: heavy imports
(torch, matplotlib, dask) happen inside the command functions.

It also holds what every sub-command shares: the value types of the flags
(:func:`int_option`, :func:`choice`), which refuse a bad value with one line
naming the flag, the rule and the value, and :func:`main`, which turns every
error into one line on stderr and an exit status:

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
import importlib
import math
import os
import re
import sys
from collections.abc import Callable, Sequence
from typing import NoReturn

from ctxmem import __version__
from ctxmem.exceptions import CtxmemError
from ctxmem.perception.threads import prefer_passive_wait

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
]

#: Exit status of a bad command line, flag value or input file.
EXIT_USAGE = 2
#: Exit status of an unexpected failure (reported in one line).
EXIT_FAILURE = 1
#: Exit status after Ctrl-C, as a shell reports a process stopped by SIGINT.
EXIT_INTERRUPTED = 130
#: Exit status when the output's reader went away, as a shell reports SIGPIPE.
EXIT_BROKEN_PIPE = 141

#: Modules that contribute sub-commands, in the order ``--help`` lists them.
COMMAND_MODULES: tuple[str, ...] = (
    "ctxmem.demo",
    "ctxmem.sim.cli",
    "ctxmem.perception.cli",
    "ctxmem.bench",
    "ctxmem.fit",
    "ctxmem.store_cli",
    "ctxmem.robot.cli",
    "ctxmem.gui.cli",
)

#: Set this environment variable to see the traceback of an unexpected failure.
DEBUG_ENV = "CTXMEM_DEBUG"


class BadValue(argparse.ArgumentTypeError):
    """A flag's value breaks its rule; :class:`CommandParser` reports it in one line.

    Parameters
    ----------
    constraint : str
        What the value must be ("an integer in [1, 256]").
    value : str
        The text given on the command line.
    """

    def __init__(self, constraint: str, value: str) -> None:
        super().__init__(constraint)
        self.constraint = constraint
        self.value = value


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


class CommandParser(argparse.ArgumentParser):
    """An argument parser whose errors read the same in every sub-command.

    A flag given a bad value (a :class:`BadValue` from its type) is one line,
    ``ctxmem simulate: error: The '--seeds' option must be …. Got '…' instead.``;
    a command line of the wrong shape (an unknown flag, a missing value, flags
    that exclude each other) is the usage of the sub-command at fault, then one
    error line. Both exit with status 2 on stderr.
    """

    def parse_known_args(  # type: ignore[override]  # the same call, stricter
        self, args: Sequence[str] | None = None, namespace: argparse.Namespace | None = None
    ) -> tuple[argparse.Namespace, list[str]]:
        """As argparse's, but a word this parser does not know is an error *here*.

        argparse hands a sub-command's unknown words up to the top-level parser, which
        would show its own usage; refusing them where they were met shows the usage
        of the sub-command at fault.
        """
        ns, extras = super().parse_known_args(args, namespace)
        if extras:
            self.error(f"unrecognized arguments: {' '.join(extras)}")
        return ns, extras

    def error(self, message: str) -> NoReturn:
        exc = sys.exc_info()[1]
        cause = exc.__context__ if isinstance(exc, argparse.ArgumentError) else None
        if isinstance(exc, argparse.ArgumentError) and isinstance(cause, BadValue):
            names = (exc.argument_name or "value").split("/")
            name = max(names, key=len)  # '--experiment', not '-e'
            kind = "option" if name.startswith("-") else "argument"
            self.exit(
                EXIT_USAGE,
                f"{self.prog}: error: "
                + _one_line(
                    f"The {name!r} {kind} must be {cause.constraint}. Got {cause.value!r} instead."
                )
                + "\n",
            )
        self.print_usage(sys.stderr)
        self.exit(EXIT_USAGE, f"{self.prog}: error: {_one_line(message)}\n")


def _parse_int(text: str, constraint: str) -> int:
    t = text.strip().replace("_", "")
    if not re.fullmatch(r"[+-]?[0-9]{1,30}", t):  # \d would take other scripts' digits
        raise BadValue(constraint, text)
    return int(t)


def _bound_text(low: int | None, high: int | None) -> str:
    if low is not None and high is not None:
        return f"an integer in [{low}, {high}]"
    if low is not None:
        return f"an integer >= {low}"
    if high is not None:
        return f"an integer <= {high}"
    return "an integer"


def int_option(low: int | None = None, high: int | None = None) -> Callable[[str], int]:
    """The type of an integer flag in ``[low, high]`` (``None``: no bound).

    Examples
    --------
    >>> int_option(1, 8)("3")
    3
    >>> int_option(1, 8)("9")
    Traceback (most recent call last):
    ...
    ctxmem.cli.BadValue: an integer in [1, 8]
    """
    constraint = _bound_text(low, high)

    def parse(text: str) -> int:
        v = _parse_int(text, constraint)
        if (low is not None and v < low) or (high is not None and v > high):
            raise BadValue(constraint, text)
        return v

    parse.__name__ = "integer"
    return parse


def number_option(
    low: float | None = None, high: float | None = None, *, low_inclusive: bool = True
) -> Callable[[str], float]:
    """The type of a finite-number flag in ``[low, high]`` (``(low, high]`` without
    ``low_inclusive``; ``None``: no bound).

    Examples
    --------
    >>> number_option(0.0)("1.5")
    1.5
    >>> number_option(0.0)("nan")
    Traceback (most recent call last):
    ...
    ctxmem.cli.BadValue: a finite number >= 0
    """
    op = ">=" if low_inclusive else ">"
    if low is not None and high is not None:
        constraint = f"a finite number in {'[' if low_inclusive else '('}{low:g}, {high:g}]"
    elif low is not None:
        constraint = f"a finite number {op} {low:g}"
    elif high is not None:
        constraint = f"a finite number <= {high:g}"
    else:
        constraint = "a finite number"

    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise BadValue(constraint, text) from None
        if (
            not math.isfinite(v)
            or (low is not None and (v < low or (v == low and not low_inclusive)))
            or (high is not None and v > high)
        ):
            raise BadValue(constraint, text)
        return v

    parse.__name__ = "number"
    return parse


def choice(options: Sequence[str]) -> Callable[[str], str]:
    """The type of a flag that takes one of ``options`` (exact spelling)."""
    shown = ", ".join(repr(o) for o in options)

    def parse(text: str) -> str:
        if text not in options:
            raise BadValue(f"one of {shown}", text)
        return text

    parse.__name__ = "choice"
    return parse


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
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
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
    for key in ("command", "bench_command"):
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
        print(f"{prog}: error: {_one_line(message)}", file=sys.stderr)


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
        _report(prog, str(e))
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
