"""Checking a ctxmem database without changing it: ``ctxmem check``.

:func:`check_database` refuses a foreign or newer file, runs SQLite's integrity check,
notices a file copied without its write-ahead log, and replays the whole log through this
ctxmem, checking every recorded report.
"""

from __future__ import annotations

import os
import sqlite3
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ctxmem._validation import must
from ctxmem.exceptions import StoreError, ValidationError
from ctxmem.runtime.dbfile import corrupt, failure, header, reading, unattended_wal, wal_path
from ctxmem.runtime.journal import param_from_json
from ctxmem.runtime.log import (
    KINDS,
    MEMORY,
    SCHEMA_VERSION,
    WHOLE_WHEN_CLOSED,
    Event,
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
    warnings : tuple of str
        What may be wrong but cannot be told from the file alone (``()`` when nothing).
    """

    path: str
    schema_version: int
    params: dict[str, Any]
    counts: dict[str, int]
    events: int
    last_day: int | None
    reports: int
    warnings: tuple[str, ...] = ()


def _without_wal(where: str, wal: Path, events: int, sure: bool) -> str:
    """What a file in write-ahead-log mode without its ``-wal`` beside it means."""
    held = f"{events} event{'' if events == 1 else 's'}"
    said = (
        f"{where} has lost its write-ahead log: its header says a program had it open, but "
        f"{wal.name} is not beside it"
    )
    if sure:
        return (
            f"{said}, so it was copied or moved without that file while in use (or the file "
            "was deleted). The events committed since SQLite's last checkpoint are missing; "
            f"the file cannot say how many (it holds {held}). Copy a database in use with "
            "'ctxmem backup --db FILE COPY'."
        )
    return (
        f"{said}. Either a ctxmem that did not fold its write-ahead log when closing "
        "(one without 'ctxmem backup') closed it last, and nothing is missing, or it was copied "
        f"without that file while in use, and the events committed since SQLite's last "
        f"checkpoint are missing (it holds {held}); the file cannot tell which."
    )


def _read(p: Path, version: int) -> tuple[dict[str, Any], list[Event], bool]:
    """The stored parameters and events of ``p``, and whether it says it is left whole when
    closed (:data:`~ctxmem.runtime.log.WHOLE_WHEN_CLOSED`), after SQLite's integrity check."""
    where = str(p)
    with reading(p) as conn:
        try:
            problems = [str(r[0]) for r in conn.execute("PRAGMA integrity_check")]
            if problems != ["ok"]:
                raise corrupt(where, f"{problems[0]}; {len(problems)} problems")
            if version < SCHEMA_VERSION:
                raise StoreError(
                    f"{p} has schema version {version}; opening it with "
                    f"GroceryReminder.open() brings it to {SCHEMA_VERSION}."
                )
            stored = read_params(conn, where)
            events = list(read_events(conn, where))
            key = WHOLE_WHEN_CLOSED[0]
            whole = conn.execute("SELECT 1 FROM meta WHERE key = ?", (key,)).fetchone()
        except sqlite3.Error as e:
            raise failure(where, "it cannot be read", e) from e
    return stored, events, whole is not None


def check_database(path: str | os.PathLike[str]) -> DatabaseCheck:
    """Check a ctxmem database without writing to it.

    Refuses a foreign or newer file, runs ``PRAGMA integrity_check``, and
    replays the whole log through this ctxmem, checking every recorded report.
    A file whose header says write-ahead-log mode while its ``-wal`` is not beside it
    lacks the events committed since SQLite's last checkpoint: it is refused when the
    file says ctxmem leaves it whole when closed, and a warning otherwise (a database
    last closed by a ctxmem that did not fold it looks the same).

    Raises
    ------
    StoreError
        The first problem found, in one line (:class:`~ctxmem.exceptions.DiskFullError`
        when the disk is too full to read it).
    """
    where = path_text(path)
    if where == MEMORY:
        raise ValidationError(must("path", "check_database", "a database file", path))
    p = Path(where)
    if not p.exists():
        raise StoreError(f"{p} does not exist.")
    refuse_foreign(p)
    lost_wal = unattended_wal(p, header(p))  # before any connection makes a -wal
    version = probe(p)
    stored, events, whole = _read(p, version)
    warnings: tuple[str, ...] = ()
    if lost_wal:
        text = _without_wal(where, wal_path(p), len(events), sure=whole)
        if whole:
            raise StoreError(text)
        warnings = (text,)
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
        where, version, stored, counts, len(events), max(days) if days else None, reports, warnings
    )
