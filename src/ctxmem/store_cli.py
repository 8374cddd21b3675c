"""``ctxmem check --db FILE``: check a durable reminder's database without changing it."""

from __future__ import annotations

from typing import Any

__all__ = ["register"]


def register(subparsers: Any) -> None:
    """Add ``ctxmem check`` to the ``ctxmem`` parser."""
    check = subparsers.add_parser(
        "check",
        help="check a ctxmem database",
        description="Check a ctxmem database without changing it: that it is one, SQLite's "
        "integrity check, and that replaying its log reproduces every recorded report. "
        "Prints OK and what it holds, or one line naming the problem (exit status 2).",
    )
    check.add_argument("--db", required=True, metavar="FILE", help="the database file")
    check.set_defaults(func=_cmd_check)


def _cmd_check(args: Any) -> int:
    from ctxmem.exceptions import ValidationError
    from ctxmem.store import MEMORY, check_database  # late: numpy and the reminder load here

    if not args.db.strip() or args.db == MEMORY:
        raise ValidationError(
            f"The '--db' option must be a database file. Got {args.db!r} instead."
        )
    result = check_database(args.db)
    counts = ", ".join(f"{n} {kind}" for kind, n in result.counts.items())
    last = "no day yet" if result.last_day is None else f"last day {result.last_day}"
    reports = f"{result.reports} report{'' if result.reports == 1 else 's'}"
    print(
        f"OK {result.path}: schema version {result.schema_version}, {result.events} events "
        f"({counts}), {last}, {reports} reproduced"
    )
    return 0
