"""Checking a ctxmem database without changing it: ``ctxmem check``.

:func:`check_database` refuses a foreign or newer file, runs SQLite's integrity check,
and replays the whole log through this ctxmem, checking every recorded report.
"""

from __future__ import annotations

import os
import sqlite3
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ctxmem._validation import must
from ctxmem.exceptions import StoreError, ValidationError
from ctxmem.runtime.journal import param_from_json
from ctxmem.runtime.log import (
    KINDS,
    MEMORY,
    SCHEMA_VERSION,
    file_uri,
    path_text,
    probe,
    read_events,
    read_params,
    refuse_foreign,
)
from ctxmem.runtime.reminder import GroceryReminder, _parameters

__all__ = ["DatabaseCheck", "check_database"]


@dataclass(frozen=True, slots=True)
class DatabaseCheck:
    """What :func:`check_database` found in a sound ctxmem database.

    Attributes
    ----------
    path : str
    schema_version : int
    params : dict
        The creation parameters, as stored (JSON values).
    counts : dict of str to int
        Events per kind, for every kind of :data:`KINDS`.
    events : int
        Events in all.
    last_day : int or None
        The latest logical day recorded.
    reports : int
        Reports recorded (each reproduced by replay).
    """

    path: str
    schema_version: int
    params: dict[str, Any]
    counts: dict[str, int]
    events: int
    last_day: int | None
    reports: int


def check_database(path: str | os.PathLike[str]) -> DatabaseCheck:
    """Check a ctxmem database without writing to it.

    Refuses a foreign or newer file, runs ``PRAGMA integrity_check``, and
    replays the whole log through this ctxmem, checking every recorded report.

    Raises
    ------
    StoreError
        The first problem found, in one line.
    """
    where = path_text(path)
    if where == MEMORY:
        raise ValidationError(must("path", "check_database", "a database file", path))
    p = Path(where)
    if not p.exists():
        raise StoreError(f"{p} does not exist.")
    refuse_foreign(p)
    version = probe(p)
    try:
        conn = sqlite3.connect(file_uri(p, "ro"), uri=True, isolation_level=None)
    except sqlite3.Error as e:
        raise StoreError(f"{p} cannot be opened: {e}.") from e
    try:
        problems = [str(r[0]) for r in conn.execute("PRAGMA integrity_check")]
        if problems != ["ok"]:
            raise StoreError(f"{p} is corrupt: {problems[0]} ({len(problems)} problems).")
        if version < SCHEMA_VERSION:
            raise StoreError(
                f"{p} has schema version {version}; opening it with "
                f"GroceryReminder.open() brings it to {SCHEMA_VERSION}."
            )
        stored = read_params(conn, where)
        events = list(read_events(conn, where))
    except sqlite3.DatabaseError as e:
        raise StoreError(f"{p} is corrupt or unreadable ({e}).") from e
    finally:
        conn.close()
    params = {
        name: param_from_json(name, stored[name]) if name in stored else value
        for name, value in _parameters().items()
    }
    reminder = GroceryReminder(**params)
    counts = dict.fromkeys(KINDS, 0)
    for i, event in enumerate(events, start=1):
        if event.seq != i:
            raise StoreError(f"{p}: the event log jumps from {i - 1} to {event.seq}.")
        reminder._replay(event, where)
        counts[event.kind] = counts.get(event.kind, 0) + 1
    days = [e.day for e in events if e.day is not None]
    reports = sum(1 for e in events if e.kind == "end_day" and e.payload.get("report"))
    return DatabaseCheck(
        where, version, stored, counts, len(events), max(days) if days else None, reports
    )
