"""The commands on a durable reminder's database.

``ctxmem check --db FILE`` checks it, ``ctxmem status --db FILE`` shows the current list and
why, ``ctxmem history --db FILE`` what was seen day by day, ``ctxmem learn --db FILE``
learns the taught contexts, and ``ctxmem backup --db FILE COPY`` copies it whole, even while
a robot writes to it. ``check``, ``status``, ``history`` and ``backup`` only read the file:
they never change what it holds.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ctxmem.cli.options import (
    add_choice,
    add_command,
    add_database,
    add_int,
    existing_database,
)
from ctxmem.exceptions import (
    EmptyMemoryError,
    ValidationError,
)

if TYPE_CHECKING:
    from ctxmem.runtime import GroceryReminder

__all__ = ["EVENT_KINDS", "HISTORY_FORMAT", "STATUS_FORMAT", "register"]

#: The kinds ``ctxmem history --kind`` takes (those of :data:`ctxmem.runtime.KINDS`; kept here
#: so that ``ctxmem --help`` does not load the store).
EVENT_KINDS: tuple[str, ...] = (
    "teach",
    "learn",
    "observe",
    "end_day",
    "reset",
    "user_list",
    "forget_context",
    "rename_context",
    "drop_view",
)
#: The ``format`` fields of ``ctxmem status --json`` and ``ctxmem history --json``.
STATUS_FORMAT = "ctxmem.status/1"
HISTORY_FORMAT = "ctxmem.history/1"


def register(subparsers: Any) -> None:
    """Add ``ctxmem check``, ``status``, ``history``, ``learn`` and ``backup`` to the ``ctxmem``
    parser."""

    check = add_command(subparsers, "check", _cmd_check)
    check.add_argument("--db", required=True, metavar="FILE", help="the database file")

    status = add_command(subparsers, "status", _cmd_status)
    status.add_argument("--db", required=True, metavar="FILE", help="the database file")
    status.add_argument("--json", action="store_true", help=f"print a {STATUS_FORMAT} document")

    history = add_command(subparsers, "history", _cmd_history)
    history.add_argument("--db", required=True, metavar="FILE", help="the database file")
    history.add_argument("--item", metavar="NAME", help="only what concerns this item")
    add_choice(
        history,
        "--kind",
        EVENT_KINDS,
        help=f"only events of this kind ({', '.join(EVENT_KINDS)})",
        metavar=None,
    )
    add_int(history, "--day", 0, None, help="only day N")
    history.add_argument("--json", action="store_true", help=f"print a {HISTORY_FORMAT} document")

    learn = add_command(subparsers, "learn", _cmd_learn)
    learn.add_argument("--db", required=True, metavar="FILE", help="the database file")

    backup = add_command(subparsers, "backup", _cmd_backup)
    add_database(backup, "the database file to copy")
    backup.add_argument("copy", metavar="COPY", help="the file to write the copy to")
    backup.add_argument(
        "--force", action="store_true", help="replace COPY if it exists (never while in use)"
    )


# -- shared ---------------------------------------------------------------------------------


def _database(db: str) -> str:
    """``db`` if it names an existing file, else :class:`ValidationError` (nothing created)."""
    return existing_database(db)


def _open_read_only(db: str) -> GroceryReminder:
    from ctxmem.runtime import GroceryReminder

    return GroceryReminder.open(_database(db), read_only=True)


def _print_json(document: Mapping[str, Any]) -> None:
    print(json.dumps(document, indent=2, ensure_ascii=False))


def _print_lines(lines: Iterable[str]) -> None:
    from ctxmem._render import WIDTH

    for line in lines:
        text = "".join(ch if ch.isprintable() else " " for ch in line)
        print(text if len(text) <= WIDTH else text[: WIDTH - 1] + "…")


def _names(items: Sequence[str]) -> str:
    return ", ".join(items) if items else "—"


# -- ctxmem check -----------------------------------------------------------------------------


def _cmd_check(args: Any) -> int:
    """Check a ctxmem database.

    Check a ctxmem database without changing it: that it is one, SQLite's integrity check, that it
    was not copied without its write-ahead log while in use, and that replaying its log reproduces
    every recorded report. Prints OK and what it holds, or one line naming the problem (exit status
    2); what it cannot be sure of is a warning on stderr.
    """
    from ctxmem.runtime import MEMORY, check_database  # late: numpy and the reminder load here

    if not args.db.strip() or args.db == MEMORY:
        raise ValidationError(
            f"The '--db' option must be a database file. Got {args.db!r} instead."
        )
    result = check_database(args.db)
    for warning in result.warnings:
        print(f"ctxmem check: warning: {warning}", file=sys.stderr)
    counts = ", ".join(f"{n} {kind}" for kind, n in result.counts.items())
    last = "no day yet" if result.last_day is None else f"last day {result.last_day}"
    reports = f"{result.reports} report{'' if result.reports == 1 else 's'}"
    print(
        f"OK {result.path}: schema version {result.schema_version}, {result.events} events "
        f"({counts}), {last}, {reports} reproduced"
    )
    return 0


# -- ctxmem status ----------------------------------------------------------------------------


def _status_lines(doc: Mapping[str, Any]) -> list[str]:
    from ctxmem._render import text, text_table
    from ctxmem.predict import unchecked_text

    contexts = doc["contexts"]
    learned = "learned" if doc["learned"] else "not learned (run 'ctxmem learn --db FILE')"
    closed = doc["last_closed_day"]
    lines = [
        f"database: {doc['database']}",
        f"{doc['events']} events · {doc['reasoner']} reasoner · contexts {learned}",
        f"patrolled: {_names(contexts['patrolled'])} · storage: {_names(contexts['storage'])}",
        "last closed day: " + ("none" if closed is None else str(closed)),
    ]
    if doc["report_day"] is None:
        lines.append("list: empty (no report since the last shopping)")
        return lines
    lines.append(
        f"list of day {doc['report_day']}: to buy {_names(doc['missing'])} · "
        f"in storage {_names(doc['in_storage'])}"
        + (f" · not checked recently {_names(doc['unchecked'])}" if doc["unchecked"] else "")
    )
    if not doc["items"]:
        return lines
    probabilistic = any(i["probability"] is not None for i in doc["items"])
    head = ["item", "P(gone)" if probabilistic else "strength", "to do", "last seen", "expected in"]
    rows = []
    for i in doc["items"]:
        value = i["probability"] if i["probability"] is not None else i["strength"]
        todo = f"fetch: {i['spare_in']}" if i["in_storage"] and i["spare_in"] else i["to_do"]
        if i["to_do"] == "check":
            todo = unchecked_text(i["last_checked"])
        last = "never" if i["last_seen"] is None else text(i["last_seen"])
        rows.append([i["name"], f"{value:.3g}", todo, last, text(i["expected_in"])])
    return [*lines, *text_table(head, rows).splitlines()]


def _cmd_status(args: Any) -> int:
    """The current list of a ctxmem database, and why.

    Show the current grocery list of a ctxmem database and, for each item, why: its P(gone) or
    strength, where and when it was last seen, where it is expected, a spare in storage; then the
    contexts and whether they are learned. Read-only.
    """
    from ctxmem.runtime import status_document

    with _open_read_only(args.db) as reminder:
        doc = status_document(reminder)
    if args.json:
        _print_json(doc)
    else:
        _print_lines(_status_lines(doc))
    return 0


# -- ctxmem history ---------------------------------------------------------------------------


def _detections_text(detections: Sequence[Mapping[str, Any]]) -> str:
    if not detections:
        return "nothing"
    return ", ".join(
        d["label"] if d["confidence"] >= 1.0 else f"{d['label']} ({d['confidence']:.2f})"
        for d in detections
    )


def _entry_line(entry: Mapping[str, Any], item: str | None) -> str:
    p = entry["payload"]
    head = f"  #{entry['seq']} {entry['kind']}"
    kind = entry["kind"]
    if kind in ("teach", "observe"):
        mark = ""
        if item is not None and kind == "observe":
            mark = f" [{'saw' if entry['saw_item'] else 'did not see'} {item}]"
        return f"{head} {p['context']}: {_detections_text(p['detections'])}{mark}"
    if kind == "end_day":
        report = p.get("report")
        if report is None:
            return f"{head}: no report"
        looked = "" if p.get("looks") is None else f" · looked into {_names(sorted(p['looks']))}"
        return (
            f"{head}: report · to buy {_names(report['missing'])} · "
            f"in storage {_names(report['in_storage'])}{looked}"
        )
    if kind == "user_list":
        return f"{head}: {_names(p['user_list'])} · suggested {_names(p['result'])}"
    return head


def _history_lines(doc: Mapping[str, Any]) -> list[str]:
    what = f" about {doc['item']}" if doc["item"] is not None else ""
    entries = doc["events"]
    lines = [f"{doc['database']}: {len(entries)} events{what}"]
    current: object = object()
    for entry in entries:
        day = entry["day"]
        if day != current:
            lines.append("(no day)" if day is None else f"day {day}")
            current = day
        lines.append(_entry_line(entry, doc["item"]))
    return lines


def _cmd_history(args: Any) -> int:
    """What a ctxmem database saw, day by day.

    List the recorded events of a ctxmem database in order: each patrol view (day, context,
    detections) and each end of day (its report). --item keeps the views that saw the item or should
    have (of contexts where it is expected) and the reports naming it. Read-only.
    """
    from ctxmem.runtime import history_document

    with _open_read_only(args.db) as reminder:
        doc = history_document(reminder, args.item, args.kind, args.day)
    if args.json:
        _print_json(doc)
    else:
        _print_lines(_history_lines(doc))
    return 0


# -- ctxmem learn -----------------------------------------------------------------------------


def _cmd_learn(args: Any) -> int:
    """Learn the taught contexts of a ctxmem database.

    Learn the contexts taught into a ctxmem database (SUSTAIN) and record it; prints the contexts
    and the clusters learned.
    """
    from collections import Counter

    from ctxmem.runtime import GroceryReminder

    with GroceryReminder.open(_database(args.db)) as reminder:
        try:
            reminder.learn_contexts()
        except EmptyMemoryError as e:
            raise EmptyMemoryError(_nothing_to_learn(args.db, reminder, e)) from None
        clusters = Counter(reminder.ltcm.cluster_contexts_)
        views = reminder.ltcm.n_examples()
        lines = [
            f"learned {len(reminder.contexts)} contexts, {sum(clusters.values())} clusters, "
            f"{len(reminder.vocabulary)} items (recorded as event {reminder.last_seq})"
        ]
        for context in reminder.contexts:
            role = "storage" if context in reminder.storage_contexts else "patrolled"
            n = clusters.get(context, 0)
            held = _names(reminder.ltcm.items_of(context))
            lines.append(
                f"  {context} ({role}): {views.get(context, 0)} views, "
                f"{n} cluster{'' if n == 1 else 's'}, items {held}"
            )
    _print_lines(lines)
    return 0


# -- ctxmem backup ----------------------------------------------------------------------------


def _cmd_backup(args: Any) -> int:
    """Copy a ctxmem database whole, even while a robot writes to it.

    Copy --db FILE to COPY through SQLite's online backup: the copy holds every event committed
    when it began, its write-ahead log included (a plain cp of a database in use misses those).
    It is made beside COPY, checked (integrity, the events) and only then moved into place; an
    existing COPY is kept unless --force. To restore, stop what uses the database and back the copy
    up onto it with --force.
    """
    from ctxmem.runtime import backup_database

    db = _database(args.db)
    copy = Path(args.copy)
    if not args.copy.strip() or copy.is_dir():
        raise ValidationError(
            f"The 'COPY' argument must be a file path. Got {args.copy!r} instead."
        )
    if copy.resolve() == Path(db).resolve():
        raise ValidationError(
            f"The 'COPY' argument must be another file than '--db'. Got {args.copy!r} instead."
        )
    if copy.exists() and not args.force:
        raise ValidationError(
            f"The 'COPY' argument must be a file that does not exist yet (or give '--force' to "
            f"replace it). Got {args.copy!r}, which exists, instead."
        )
    done = backup_database(db, copy, overwrite=args.force)
    last = "no day yet" if done.last_day is None else f"last day {done.last_day}"
    print(
        f"backed up {done.database} to {args.copy}: {done.events} events ({last}), "
        f"{done.size:,} bytes; checked: SQLite's integrity check, every event"
    )
    return 0


def _nothing_to_learn(db: str, reminder: GroceryReminder, error: Exception) -> str:
    """Why ``ctxmem learn`` could not learn, in the command's words."""
    if not reminder.contexts:
        what = "holds no taught place"
    elif not reminder.patrolled_contexts:
        what = f"holds only storage places ({', '.join(reminder.contexts)}), none to patrol"
    elif not len(reminder.vocabulary):
        what = "holds views with no object"
    else:  # learn_contexts refuses for no other reason today
        return str(error)
    return (
        f"{db} {what}: teach the places first, with 'ctxmem teach --db {db} --context NAME' "
        "where the robot stands in each. Nothing was learned."
    )
