"""The SQLite file under a ctxmem database: its header, its side files, and SQLite's errors.

:mod:`ctxmem.runtime.log` stores events in a file that SQLite keeps in write-ahead-log
(WAL) mode while a program has it open: committed transactions first go to ``FILE-wal``,
and SQLite's index of that log lives in ``FILE-shm``. This module holds what ctxmem does
so that a file nobody has open is *whole*, on its own:

* **Closing folds the log back.** A connection that closes tries to switch the file back
  to rollback-journal mode (:func:`close`). SQLite does that only for the last connection
  of every process: it checkpoints the write-ahead log into the file and removes
  ``FILE-wal`` and ``FILE-shm``. A database nobody has open is then one file that any
  copy takes whole, and its header says "rollback journal".
* **Readers leave nothing behind.** :func:`reader` opens a connection that cannot write
  (``PRAGMA query_only``), but through SQLite's read-write mode when the file may be
  written, so that SQLite removes the side files it made when that connection is the
  last to close. (A read-only connection cannot checkpoint, and leaves them.)
* **A header that says WAL with no ``-wal`` beside it** (:func:`unattended_wal`) is then a
  file that was copied or moved without its write-ahead log while a program had it open:
  :func:`ctxmem.runtime.check_database` reports it.
* **Errors say what happened.** :func:`failure` tells a full disk
  (:class:`~ctxmem.exceptions.DiskFullError`) and a damaged file apart from the rest, and
  :func:`cut_short` notices a file shorter than its header says (a copy, a download or a
  write that stopped half-way).
"""

from __future__ import annotations

import contextlib
import errno
import os
import shutil
import sqlite3
from collections.abc import Iterator
from pathlib import Path

from ctxmem.exceptions import DiskFullError, StoreError

__all__ = [
    "RESTORE_HINT",
    "close",
    "corrupt",
    "cut_short",
    "failure",
    "file_uri",
    "fsync_dir",
    "header",
    "in_wal_mode",
    "journal_path",
    "os_failure",
    "reader",
    "reading",
    "shm_path",
    "unattended_wal",
    "wal_path",
]

#: What a message about a damaged database tells the user to do.
RESTORE_HINT = (
    "restore it from a backup (made with 'ctxmem backup --db FILE COPY'), or start a new database"
)
#: SQLite's primary result codes (``sqlite3.Error.sqlite_errorcode & 0xff``).
_SQLITE_IOERR, _SQLITE_CORRUPT, _SQLITE_FULL, _SQLITE_NOTADB = 10, 11, 13, 26
#: An I/O error on a disk with less free space than this is reported as a full disk.
_ALMOST_FULL = 1 << 20
#: The size of an SQLite header, and where its fields are (https://sqlite.org/fileformat.html).
HEADER_SIZE = 100
_PAGE_SIZE, _WRITE_VERSION, _CHANGE_COUNTER, _PAGE_COUNT, _VALID_FOR = 16, 18, 24, 28, 92
#: The file format version of a file in write-ahead-log mode (header bytes 18 and 19).
_WAL_FORMAT = 2


# -- the file and its header ----------------------------------------------------------------


def file_uri(path: Path, mode: str) -> str:
    """The ``file:`` URI that opens ``path`` with SQLite's ``mode`` (``ro``, ``rw``)."""
    return f"{path.resolve().as_uri()}?mode={mode}"


def fsync_dir(folder: Path) -> None:
    """Make a file created, renamed or linked in ``folder`` durable (where the platform can)."""
    with contextlib.suppress(OSError):  # not every platform can open a folder
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def wal_path(path: Path) -> Path:
    """``FILE-wal``: the write-ahead log of the database ``path``."""
    return path.with_name(f"{path.name}-wal")


def journal_path(path: Path) -> Path:
    """``FILE-journal``: the rollback journal of a write under way in rollback-journal mode."""
    return path.with_name(f"{path.name}-journal")


def shm_path(path: Path) -> Path:
    """``FILE-shm``: the index of the write-ahead log of the database ``path``."""
    return path.with_name(f"{path.name}-shm")


def header(path: Path) -> bytes:
    """The first 100 bytes of ``path`` (fewer if it is shorter), or :class:`StoreError`."""
    try:
        with open(path, "rb") as f:
            return f.read(HEADER_SIZE)
    except IsADirectoryError:
        raise StoreError(f"{path} is a folder, not a ctxmem database file.") from None
    except OSError as e:
        raise StoreError(f"{path} cannot be read: {e.strerror}.") from e


def in_wal_mode(head: bytes) -> bool:
    """Whether the SQLite header ``head`` says the file is in write-ahead-log mode."""
    return len(head) > _WRITE_VERSION and head[_WRITE_VERSION] == _WAL_FORMAT


def unattended_wal(path: Path, head: bytes) -> bool:
    """Whether ``path``'s header says write-ahead-log mode while no ``FILE-wal`` is beside it.

    A ctxmem database that nobody has open is in rollback-journal mode (:func:`close`),
    so this is a file copied or moved without its write-ahead log while a program had
    it open (or whose ``-wal`` was deleted), or one last closed by a ctxmem that did not
    fold it yet (one without ``ctxmem backup``), which left the mode on.
    """
    return in_wal_mode(head) and not wal_path(path).exists()


def cut_short(path: Path, head: bytes) -> str | None:
    """What is wrong with ``path`` when it is shorter than its header says, else ``None``.

    The header's page count is trusted only where SQLite trusts it (its "version valid
    for" equals its change counter), and only when no write-ahead log could hold the
    pages and no rollback journal shows a write cut off half-way (which SQLite undoes).
    """
    if len(head) < HEADER_SIZE or wal_path(path).exists() or journal_path(path).exists():
        return None
    field = int.from_bytes(head[_PAGE_SIZE : _PAGE_SIZE + 2], "big")
    page_size = 65536 if field == 1 else field
    pages = int.from_bytes(head[_PAGE_COUNT : _PAGE_COUNT + 4], "big")
    counter = head[_CHANGE_COUNTER : _CHANGE_COUNTER + 4]
    if not pages or head[_VALID_FOR : _VALID_FOR + 4] != counter:
        return None
    size, expected = path.stat().st_size, pages * page_size
    if size >= expected:
        return None
    return (
        f"the file is cut short: it holds {size:,} of the {expected:,} bytes its header "
        "gives, as when a copy, a download or a write stopped half-way"
    )


# -- what an error means -------------------------------------------------------------------


def _free_bytes(where: str) -> int | None:
    """The bytes free (to this user) on the disk of the database ``where``, if known."""
    try:
        return shutil.disk_usage(Path(where).resolve().parent).free
    except OSError:
        return None


def _full(where: str, doing: str, cause: object) -> DiskFullError:
    free = _free_bytes(where)
    left = "" if free is None else f"; {free:,} bytes are free there"
    return DiskFullError(
        f"{where}: {doing}: the disk is full ({cause}{left}). Nothing was written; free some "
        "space and do it again."
    )


def corrupt(where: str, detail: str) -> StoreError:
    """The error of a database that is damaged, with what to do about it."""
    return StoreError(f"{where} is corrupt ({detail}). Nothing was written; {RESTORE_HINT}.")


def failure(where: str, doing: str, error: sqlite3.Error) -> StoreError:
    """The :class:`StoreError` of ``error``, which SQLite raised while ``doing``.

    A full disk (``SQLITE_FULL``, or an I/O error on a disk with under 1 MiB free) is a
    :class:`~ctxmem.exceptions.DiskFullError`, a damaged file is reported as corrupt
    with what to do, and anything else names SQLite's own words.
    """
    code = getattr(error, "sqlite_errorcode", None)
    primary = None if code is None else code & 0xFF
    if primary == _SQLITE_FULL:
        return _full(where, doing, error)
    if primary == _SQLITE_IOERR:
        free = _free_bytes(where)
        if free is not None and free < _ALMOST_FULL:
            return _full(where, doing, error)
    if primary in (_SQLITE_CORRUPT, _SQLITE_NOTADB):
        return corrupt(where, str(error))
    return StoreError(f"{where}: {doing} ({error}).")


def os_failure(where: str, doing: str, error: OSError) -> StoreError:
    """The :class:`StoreError` of ``error``, which the system raised while ``doing``."""
    if error.errno in (errno.ENOSPC, errno.EDQUOT):
        return _full(where, doing, error.strerror or error)
    return StoreError(f"{where}: {doing} ({error.strerror or error}).")


# -- connections ---------------------------------------------------------------------------


def reader(path: Path, busy_timeout: float = 5.0) -> tuple[sqlite3.Connection, bool]:
    """A connection to ``path`` that cannot write to it, and whether :func:`close` may fold.

    The connection is SQLite's read-write one with ``PRAGMA query_only`` when this user
    may write the file (so that SQLite removes the side files it makes when it is the
    last to close), else a read-only one. It does not fold a file it found in
    write-ahead-log mode without its ``-wal`` (:func:`unattended_wal`), so that
    :func:`~ctxmem.runtime.check_database` can still tell.
    """
    writable = os.access(path, os.W_OK)
    fold = writable and not unattended_wal(path, header(path))
    try:
        conn = sqlite3.connect(
            file_uri(path, "rw" if writable else "ro"),
            uri=True,
            isolation_level=None,
            timeout=busy_timeout,
            check_same_thread=False,  # a lock in the journal serialises every use
        )
    except sqlite3.Error as e:
        raise failure(str(path), "it cannot be opened", e) from e
    try:
        conn.execute("PRAGMA query_only = ON")
    except BaseException:
        conn.close()
        raise
    return conn, fold


def close(conn: sqlite3.Connection, *, fold: bool) -> None:
    """Close ``conn``; with ``fold``, leave the file whole if no other connection has it open.

    Folding asks SQLite to leave write-ahead-log mode, which it does only for the last
    connection: it then checkpoints the log into the file and removes ``-wal`` and
    ``-shm``. Any other connection keeps the mode on, and the attempt costs nothing.
    """
    if fold:
        with contextlib.suppress(sqlite3.Error):
            conn.execute("PRAGMA query_only = OFF")
            conn.execute("PRAGMA busy_timeout = 0")
            conn.execute("PRAGMA journal_mode = DELETE")
    conn.close()


@contextlib.contextmanager
def reading(path: Path, busy_timeout: float = 5.0) -> Iterator[sqlite3.Connection]:
    """A :func:`reader` connection for the time of a ``with`` block, closed by :func:`close`."""
    conn, fold = reader(path, busy_timeout)
    try:
        yield conn
    finally:
        close(conn, fold=fold)
