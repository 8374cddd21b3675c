"""Whole copies of a ctxmem database, safe while a robot writes to it: ``ctxmem backup``.

A plain copy of a database that a program has open misses what its write-ahead log
(``FILE-wal``) holds: the events committed since SQLite's last checkpoint.
:func:`backup_database` (``ctxmem backup --db FILE COPY``) and
:meth:`GroceryReminder.backup <ctxmem.runtime.reminder.GroceryReminder.backup>` copy it
through SQLite's online backup instead, which reads the database as one transaction sees
it, write-ahead log included, while other processes go on writing:

* the copy is made in a temporary file beside ``COPY``, checked (SQLite's integrity
  check, ctxmem's application id, the events it holds, without a gap), left whole in
  rollback-journal mode, and only then moved into place: ``COPY`` never holds half a
  database;
* an existing ``COPY`` is kept unless ``overwrite`` (``--force``) says otherwise, and
  never replaced while a program has it open (its ``-wal`` or ``-journal`` is beside it);
* a full disk is a :class:`~ctxmem.exceptions.DiskFullError`, and nothing is left behind.

Restoring is the same call the other way round, once nothing uses the database: see
``docs/store.md``, "Backups".
"""

from __future__ import annotations

import contextlib
import os
import sqlite3
import stat
import tempfile
from dataclasses import dataclass
from pathlib import Path

from ctxmem._validation import must
from ctxmem.exceptions import StoreError, ValidationError
from ctxmem.runtime.dbfile import failure, fsync_dir, journal_path, os_failure, wal_path
from ctxmem.runtime.log import APPLICATION_ID, MEMORY, EventLog

__all__ = ["Backup", "backup_database", "copy_log"]


@dataclass(frozen=True, slots=True)
class Backup:
    """What :func:`backup_database` copied.

    Attributes
    ----------
    database : str
        The database copied, as given.
    copy : str
        The copy, as given.
    events : int
        The events the copy holds: every one committed when the copy began.
    last_day : int or None
        The latest logical day they record.
    size : int
        The copy's size in bytes.
    """

    database: str
    copy: str
    events: int
    last_day: int | None
    size: int


def _in_use(path: Path) -> Path | None:
    """The side file that shows a program has ``path`` open (or crashed in it), if any."""
    for side in (wal_path(path), journal_path(path)):
        if side.exists():
            return side
    return None


def _file_path(value: object, name: str, owner: str) -> str:
    """``value`` as the text of a file path, or :class:`ValidationError` naming ``name``."""
    text = os.fspath(value) if isinstance(value, (str, os.PathLike)) else None
    if not isinstance(text, str) or not text or text == MEMORY:
        raise ValidationError(must(name, owner, "a file path (str or os.PathLike)", value))
    return text


def _target(copy: object, database: str, overwrite: bool, owner: str) -> Path:
    """The path of the copy, checked before anything is written."""
    text = _file_path(copy, "copy", owner)
    target = Path(text)
    if target.is_dir():
        raise ValidationError(must("copy", owner, "a file path, not a folder", text))
    if not target.parent.is_dir():
        raise StoreError(f"{target} cannot be created: the folder {target.parent} does not exist.")
    if database != MEMORY and target.resolve() == Path(database).resolve():
        raise ValidationError(must("copy", owner, f"another file than {database}", text))
    if target.exists() and not overwrite:
        raise StoreError(
            f"{target} exists already; nothing was written. Choose another path, or replace "
            "it (overwrite=True, 'ctxmem backup --force')."
        )
    side = _in_use(target)
    if side is not None:
        raise StoreError(
            f"{target} is in use: {side.name} is beside it (a program has it open, or one "
            "crashed in it). Nothing was written; stop the programs that use it first."
        )
    return target


def _verify(conn: sqlite3.Connection, copy: str, events: int) -> int | None:
    """Check the copy just made; returns its last day, or :class:`StoreError`."""

    def refused(found: str) -> StoreError:
        return StoreError(f"{copy}: the copy does not check out ({found}); it was not kept.")

    problems = [str(r[0]) for r in conn.execute("PRAGMA integrity_check")]
    if problems != ["ok"]:
        raise refused(f"SQLite's integrity check says {problems[0]!r}")
    app = int(conn.execute("PRAGMA application_id").fetchone()[0])
    if app != APPLICATION_ID:
        raise refused(f"its application_id is {app:#x}")
    count, last, day = conn.execute("SELECT count(*), max(seq), max(day) FROM events").fetchone()
    if count != events or (count and last != count):
        raise refused(f"it holds {count} events, the last {last}, of the {events} copied")
    return None if day is None else int(day)


def _mode(database: str) -> int:
    """The permission bits of the copy: the database's (those SQLite gives a file, in memory)."""
    if database == MEMORY:
        return 0o644
    return stat.S_IMODE(os.stat(database).st_mode)


def copy_log(
    log: EventLog,
    copy: str | os.PathLike[str],
    *,
    overwrite: bool = False,
    owner: str = "GroceryReminder.backup",
) -> Backup:
    """Copy the open database ``log`` whole to ``copy``, safe while others write to it.

    Parameters
    ----------
    log : EventLog
        The open database (a durable reminder's, or one opened read-only).
    copy : str or os.PathLike
        The file to write; its folder must exist.
    overwrite : bool, default False
        Replace ``copy`` if it exists (never while a program has it open).
    owner : str
        The function that messages about the arguments name.

    Raises
    ------
    ValidationError
        ``copy`` is not a file path, or is the database itself.
    StoreError
        ``copy`` exists (without ``overwrite``) or is in use, its folder is missing, or
        the copy does not check out; :class:`~ctxmem.exceptions.DiskFullError` when the
        disk is full. Nothing is left behind.
    """
    target = _target(copy, log.where, bool(overwrite), owner)
    where = str(target)
    try:
        fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".new", dir=target.parent)
    except OSError as e:
        raise os_failure(where, "the copy was not made", e) from e
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        conn = sqlite3.connect(tmp, isolation_level=None)
        try:
            events = log.copy_into(conn)
            conn.execute("PRAGMA journal_mode = DELETE")  # whole, on its own
            last_day = _verify(conn, where, events)
        finally:
            conn.close()
        os.chmod(tmp, _mode(log.where))
        with open(tmp, "rb") as f:
            os.fsync(f.fileno())
        size = tmp.stat().st_size
        if overwrite:
            os.replace(tmp, target)
        else:
            os.link(tmp, target)  # fails if a file appeared meanwhile: it is kept
        fsync_dir(target.parent)
    except FileExistsError:
        raise StoreError(f"{target} appeared while the copy was made; it was kept.") from None
    except sqlite3.Error as e:
        raise failure(where, "the copy was not made", e) from e
    except OSError as e:
        raise os_failure(where, "the copy was not made", e) from e
    finally:
        for leftover in (tmp, wal_path(tmp), journal_path(tmp)):
            with contextlib.suppress(FileNotFoundError):
                leftover.unlink()
    return Backup(log.where, os.fspath(copy), events, last_day, size)


def backup_database(
    path: str | os.PathLike[str], copy: str | os.PathLike[str], *, overwrite: bool = False
) -> Backup:
    """Copy the ctxmem database ``path`` whole to ``copy``: ``ctxmem backup``.

    Safe while a robot or a GUI writes to it: the copy holds every event committed
    when it began. The database is opened read-only (nothing is replayed). See
    :func:`copy_log` for the parameters and the errors.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from ctxmem.encoding import Detection as D
    >>> from ctxmem.runtime import GroceryReminder
    >>> folder = tempfile.TemporaryDirectory()
    >>> db, copy = pathlib.Path(folder.name, "robot.db"), pathlib.Path(folder.name, "copy.db")
    >>> with GroceryReminder.open(db) as robot:
    ...     robot.teach("kitchen", [D("milk")])
    ...     robot.teach("kitchen", [D("milk"), D("apple")])
    ...     backup_database(db, copy).events  # while the robot has it open
    2
    >>> folder.cleanup()
    """
    where = _file_path(path, "path", "backup_database")
    if not Path(where).exists():
        raise StoreError(f"{where} does not exist. Nothing was written.")
    log = EventLog(where, {}, busy_timeout=30.0, read_only=True)
    try:
        return copy_log(log, copy, overwrite=overwrite, owner="backup_database")
    finally:
        log.close()
