"""``ctxmem context``: list, forget and rename the taught places of a database, or drop a view.

``ctxmem context views --db FILE NAME`` lists a place's taught views, numbered from 0;
``ctxmem context forget --db FILE NAME`` forgets a place, ``ctxmem context rename --db FILE
OLD NEW`` renames one and ``ctxmem context drop-view --db FILE NAME INDEX`` drops one view.
Each change is recorded in the database, so every program that opens it sees it; a learned
memory learns again at once, keeping what the reasoner believes of the items still taught.
"""

from __future__ import annotations

import json
from typing import TYPE_CHECKING, Any

from ctxmem.cli.options import (
    add_command,
    add_command_group,
    add_int,
    add_json,
    existing_database,
)
from ctxmem.exceptions import ValidationError

if TYPE_CHECKING:
    from ctxmem.runtime import GroceryReminder

__all__ = ["register"]


def register(subparsers: Any) -> None:
    """Add ``ctxmem context`` and its sub-commands to the ``ctxmem`` parser."""
    actions = add_command_group(
        subparsers,
        "context",
        "show, forget or rename a taught place, or drop one of its views",
        "List the taught views of a place, forget a place, rename one, or drop one taught "
        "view: a mistaken place or view is undone. Each change is recorded in the database; a "
        "learned memory learns again at once, keeping what the reasoner believes of the items "
        "still taught.",
        "an action",
        dest="context_command",
        metavar="{views,forget,rename,drop-view}",
    )

    views = add_command(actions, "views", _cmd_views)
    _database_and_place(views)
    add_json(views, "print the views as JSON")

    forget = add_command(actions, "forget", _cmd_forget)
    _database_and_place(forget)

    rename = add_command(actions, "rename", _cmd_rename)
    _database_and_place(rename)
    rename.add_argument("new", metavar="NEW", help="its new name")

    drop = add_command(actions, "drop-view", _cmd_drop_view)
    _database_and_place(drop)
    add_int(
        drop,
        "index",
        0,
        None,
        metavar="INDEX",
        help="the view's number, as 'ctxmem context views' shows it",
    )


def _database_and_place(p: Any) -> None:
    p.add_argument("--db", required=True, metavar="FILE", help="the database file")
    p.add_argument("name", metavar="NAME", help="the place (matched as item names are)")


def _open(db: str) -> GroceryReminder:
    from ctxmem.runtime import GroceryReminder

    return GroceryReminder.open(existing_database(db))


def _place(reminder: GroceryReminder, name: str) -> str:
    """The taught place NAME names, or the command's own error (the closest named)."""
    from ctxmem._validation import did_you_mean
    from ctxmem.exceptions import UnknownContextError

    try:
        return reminder.place_name(name, taught=True)
    except (UnknownContextError, ValidationError):
        taught = ", ".join(reminder.contexts) or "none yet"
        hint = did_you_mean(name, reminder.contexts) or "."
        raise UnknownContextError(
            f"NAME must be a place taught in {reminder.path} ({taught}). Got {name!r} instead{hint}"
        ) from None


def _cmd_views(args: Any) -> int:
    """The taught views of a place, numbered from 0.

    List the items of each taught view of a place, numbered as 'ctxmem context drop-view' takes
    them. Changes nothing.
    """
    with _open(args.db) as reminder:
        name = _place(reminder, args.name)
        views = reminder.taught_views(name)
        role = "storage" if name in reminder.storage_contexts else "patrolled"
    if args.json:
        doc = {"db": args.db, "context": name, "views": [list(v) for v in views]}
        print(json.dumps(doc, indent=2, ensure_ascii=False))
        return 0
    print(f"{name} ({role}): {len(views)} view{'' if len(views) == 1 else 's'}")
    for k, items in enumerate(views):
        print(f"  {k}: {', '.join(items) or 'no object'}")
    return 0


def _cmd_forget(args: Any) -> int:
    """Forget a taught place.

    Forget a place: its taught views, and its patrol views not yet reported. Recorded in the
    database; a learned memory learns again at once.
    """
    with _open(args.db) as reminder:
        name = _place(reminder, args.name)
        reminder.forget_context(name)
        left = ", ".join(reminder.contexts) or "none"
        seq = reminder.last_seq
    print(f"forgot {name!r} (event {seq}); places taught: {left}")
    return 0


def _cmd_rename(args: Any) -> int:
    """Rename a taught place.

    Rename a place, keeping its views, patrol views and beliefs; a storage place stays storage.
    Recorded in the database. Rename it in the robot's poses file too.
    """
    with _open(args.db) as reminder:
        name = _place(reminder, args.name)
        clash = reminder.place_name(args.new, new_context=True)
        if clash in reminder.contexts and clash != name:
            raise ValidationError(
                f"NEW must be a name no other place has. Got {args.new!r}, the name of the "
                f"taught {clash!r}, instead."
            )
        reminder.rename_context(name, args.new)
        new = reminder.place_name(args.new)
        seq = reminder.last_seq
    print(f"renamed {name!r} to {new!r} (event {seq}); rename it in the robot's poses file too")
    return 0


def _cmd_drop_view(args: Any) -> int:
    """Drop one taught view of a place.

    Drop one taught view of a place, numbered as 'ctxmem context views' lists them; the last
    view takes the place with it. Recorded in the database; a learned memory learns again at
    once.
    """
    with _open(args.db) as reminder:
        name = _place(reminder, args.name)
        n = reminder.ltcm.n_examples()[name]
        if args.index >= n:
            raise ValidationError(
                f"INDEX must be the number of one of the {n} views of {name!r} (0 to {n - 1}, "
                f"as 'ctxmem context views' lists them). Got {args.index} instead."
            )
        reminder.drop_view(name, args.index)
        left = reminder.ltcm.n_examples().get(name, 0)
        seq = reminder.last_seq
    then = f"{left} view{'' if left == 1 else 's'} left" if left else "the place is forgotten"
    print(f"dropped view {args.index} of {name!r} (event {seq}); {then}")
    return 0
