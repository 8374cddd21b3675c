"""The SQLite file of a durable reminder: its event log, its snapshots and its settings.

A ctxmem database holds the *log of what happened*: one row per call that changed the
reminder (teaching, learning, a patrol view, the end of a day with its storage check and
report, a reset, a user's list), in order, with its arguments and its result. This module
owns the file and nothing of the reminder: creating it atomically, refusing a file that is
not one of ours (or is corrupt, or newer), migrating old schemas, reading and appending
events inside ``BEGIN IMMEDIATE`` transactions, signed snapshots, the settings a database
keeps for good. :mod:`ctxmem.runtime.journal` keeps a reminder in step with the log.

Guarantees
----------
* A write is committed in WAL mode with ``synchronous=FULL`` before the call returns.
* A file that no program has open is whole, in rollback-journal mode
  (:mod:`ctxmem.runtime.dbfile`): the last connection to close folds the write-ahead log
  back into it. Readers leave no ``-wal`` or ``-shm`` file behind.
* A full disk is reported as :class:`~ctxmem.exceptions.DiskFullError`, and a damaged
  file as corrupt, with what to do.
* A file that is not a ctxmem database, a corrupt one, or one written by a newer schema is
  refused with :class:`~ctxmem.exceptions.StoreError` and is never modified.
* A snapshot is trusted only when this user's key signed it for this code
  (:func:`code_version`): a snapshot from elsewhere is never unpickled.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import platform
import sqlite3
import stat
import tempfile
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, cast

import numpy as np

from ctxmem import __version__
from ctxmem._validation import describe, must
from ctxmem.encoding import Box, Detection
from ctxmem.exceptions import StoreError, ValidationError
from ctxmem.runtime.dbfile import (
    close,
    corrupt,
    cut_short,
    failure,
    file_uri,
    fsync_dir,
    header,
    os_failure,
    reader,
    reading,
)

__all__ = [
    "APPLICATION_ID",
    "KINDS",
    "MEMORY",
    "SCHEMA_VERSION",
    "SNAPSHOT_EVERY",
    "SNAPSHOT_KEY_ENV",
    "Event",
    "EventLog",
    "code_version",
    "snapshot_key_path",
]

#: ``PRAGMA application_id`` of every ctxmem database ("cxmm"): how a foreign file is told apart.
APPLICATION_ID = 0x63786D6D
#: The schema this code writes (``PRAGMA user_version``); older ones are migrated on open.
SCHEMA_VERSION = 2
#: A snapshot of the reminder is saved every this many events, so reopening replays at most
#: that many (see :func:`code_version`).
SNAPSHOT_EVERY = 256
#: The kinds of recorded events, one per state-changing method of the reminder.
KINDS: tuple[str, ...] = (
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
#: The path of an in-memory database, and how messages name it.
MEMORY = ":memory:"

_SQLITE_MAGIC = b"SQLite format 3\x00"
#: The meta entry saying that the programs writing this file leave it whole, in
#: rollback-journal mode, when the last one closes it (:mod:`ctxmem.runtime.dbfile`); so a
#: header in write-ahead-log mode without its ``-wal`` means a copy that lacks it.
WHOLE_WHEN_CLOSED = ("journal", '"rollback when closed"')
#: The owner named in messages about the path and the file.
_OWNER = "GroceryReminder.open"


# -- events ---------------------------------------------------------------------------------


# -- events ---------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class Event:
    """One recorded call.

    Attributes
    ----------
    seq : int
        Its place in the log, from 1, without gaps.
    kind : str
        One of :data:`KINDS`.
    day : int or None
        The logical day of ``observe`` and ``end_day`` events.
    time : datetime
        When it was committed (UTC, timezone-aware).
    payload : dict
        Its arguments and result, as JSON values: ``teach`` and ``observe``
        hold ``context`` and ``detections`` (``label``, ``confidence``,
        ``box``); ``end_day`` holds ``looks`` (what each storage visit
        detected, or ``None`` without a ``look``) and ``report``
        (:meth:`MissingReport.to_dict` or ``None``); ``user_list`` holds
        ``user_list`` and ``result``; ``learn`` and ``reset`` hold nothing.
    """

    seq: int
    kind: str
    day: int | None
    time: datetime
    payload: dict[str, Any] = field(default_factory=dict)


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, Mapping):
        return dict(value)
    if isinstance(value, (set, frozenset)):
        return sorted(value)
    raise TypeError(f"{describe(value)} is not a JSON value")


def dumps(value: Any) -> str:
    return json.dumps(value, default=_json_default, sort_keys=True, separators=(",", ":"))


def detections_to_json(detections: Sequence[Detection]) -> list[dict[str, Any]]:
    return [
        {
            "label": d.label,
            "confidence": d.confidence,
            "box": None if d.box is None else list(d.box),
        }
        for d in detections
    ]


def detections_from_json(items: Sequence[Mapping[str, Any]]) -> list[Detection]:
    out = []
    for item in items:
        box = item.get("box")
        out.append(
            Detection(
                item["label"], item["confidence"], None if box is None else cast(Box, tuple(box))
            )
        )
    return out


def day_of(day: Any) -> int | None:
    """The day column of a call's row (the call itself refuses a day that is no integer)."""
    if isinstance(day, bool) or not isinstance(day, (int, np.integer)):
        return None
    return int(day)


def materialized(detections: Any) -> Any:
    """``detections`` as a list when it is an iterable one, so it can be recorded after use.

    Anything else is passed on unchanged, so the reminder refuses it with its own message.
    """
    if isinstance(detections, (str, bytes, Mapping)) or not isinstance(detections, Iterable):
        return detections
    return list(detections)


# -- the database file ---------------------------------------------------------------------


# -- the database file ---------------------------------------------------------------------


def path_text(path: Any) -> str:
    """``path`` as the text messages show, or :class:`ValidationError` (``":memory:"`` kept)."""
    if isinstance(path, str) and path == MEMORY:
        return MEMORY
    if not isinstance(path, (str, os.PathLike)) or not os.fspath(path):
        raise ValidationError(
            must("path", _OWNER, 'a file path (str or os.PathLike) or ":memory:"', path)
        )
    text = os.fspath(path)
    if not isinstance(text, str):
        raise ValidationError(must("path", _OWNER, "a text path, not bytes", path))
    return text


def refuse_foreign(path: Path) -> None:
    """Raise :class:`StoreError` unless ``path`` starts like a ctxmem database (reads only)."""
    head = header(path)
    if len(head) < 100 or not head.startswith(_SQLITE_MAGIC):
        raise StoreError(
            f"{path} is not a ctxmem database: it is not an SQLite file "
            f"(it starts with {head[:16]!r}). Nothing was written; choose another path."
        )
    app = int.from_bytes(head[68:72], "big")
    if app != APPLICATION_ID:
        raise StoreError(
            f"{path} is not a ctxmem database: it is an SQLite database of another program "
            f"(its application_id is {app:#x}, a ctxmem database's is {APPLICATION_ID:#x}). "
            "Nothing was written; choose another path."
        )


def probe(path: Path) -> int:
    """The schema version of a ctxmem file, read through a connection that cannot write.

    Raises :class:`StoreError` when the file is newer than this code, cut short or
    corrupt (:class:`~ctxmem.exceptions.DiskFullError` when the disk is too full to read it).
    """
    short = cut_short(path, header(path))
    if short is not None:
        raise corrupt(str(path), short)
    with reading(path) as conn:
        try:
            version = int(conn.execute("PRAGMA user_version").fetchone()[0])
            if version > SCHEMA_VERSION:
                raise StoreError(
                    f"{path} was written by a newer ctxmem (schema version {version}; this "
                    f"ctxmem {__version__} reads versions up to {SCHEMA_VERSION}). Nothing was "
                    "written; upgrade ctxmem to open it."
                )
            problems = [row[0] for row in conn.execute("PRAGMA quick_check")]
        except sqlite3.Error as e:
            raise failure(str(path), "it cannot be read", e) from e
    if problems != ["ok"]:
        raise corrupt(str(path), problems[0])
    return version


def _create_v1(conn: sqlite3.Connection) -> None:
    """Schema version 1: the meta table and the event log."""
    conn.execute("CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL)")
    conn.execute(
        "CREATE TABLE events (seq INTEGER PRIMARY KEY, kind TEXT NOT NULL, day INTEGER, "
        "time TEXT NOT NULL, payload TEXT NOT NULL)"
    )
    conn.execute("CREATE INDEX events_day ON events (day)")


def _add_snapshots(conn: sqlite3.Connection) -> None:
    """Schema version 2: snapshots of the replayed reminder, by code version."""
    conn.execute(
        "CREATE TABLE snapshots (seq INTEGER NOT NULL, code TEXT NOT NULL, "
        "state BLOB NOT NULL, PRIMARY KEY (code, seq))"
    )


#: ``_MIGRATIONS[v]`` brings a database from schema version ``v`` to ``v + 1``.
#: Version 0 is an empty database, so creating one is the first migration.
_MIGRATIONS: dict[int, Callable[[sqlite3.Connection], None]] = {
    0: _create_v1,
    1: _add_snapshots,
}


_CODE_VERSION: str | None = None


#: The folders of the package whose modules a replay runs: the model (the package's own
#: modules), the reasoners and the runtime.
_REPLAYED_CODE = (".", "reasoning", "runtime")


def code_version() -> str:
    """A fingerprint of the code that replays the log: ctxmem's model, reasoning and
    runtime modules, numpy, Python.

    A snapshot is used only by the code that saved it; any change to these modules makes
    reopening replay the whole log again (and check every recorded report on the way).
    """
    global _CODE_VERSION
    if _CODE_VERSION is None:
        digest = hashlib.sha256()
        digest.update(f"{__version__} {np.__version__} {platform.python_version()}".encode())
        package = Path(__file__).resolve().parent.parent
        for folder in _REPLAYED_CODE:
            for source in sorted((package / folder).glob("*.py")):
                digest.update(f"{folder}/{source.name}".encode())
                digest.update(source.read_bytes())
        _CODE_VERSION = digest.hexdigest()[:32]
    return _CODE_VERSION


#: The environment variable naming the file of the key that signs snapshots.
SNAPSHOT_KEY_ENV = "CTXMEM_SNAPSHOT_KEY"
_SNAPSHOT_MAGIC = b"ctxmem-snapshot-1\x00"
_MAC_SIZE = 32


def snapshot_key_path() -> Path:
    """The file of the secret key that signs this user's snapshots.

    ``$CTXMEM_SNAPSHOT_KEY`` when set, else ``$XDG_STATE_HOME/ctxmem/snapshot.key``
    (``~/.local/state/ctxmem/snapshot.key``). It is made on first use: 32 random
    bytes, readable by its owner only.
    """
    given = os.environ.get(SNAPSHOT_KEY_ENV)
    if given:
        return Path(given)
    state = os.environ.get("XDG_STATE_HOME") or str(Path.home() / ".local" / "state")
    return Path(state) / "ctxmem" / "snapshot.key"


def _snapshot_key() -> bytes | None:
    """This user's snapshot key, made if absent; ``None`` when it cannot be had (then no
    snapshot is saved or trusted, and reopening replays the whole log)."""
    path = snapshot_key_path()
    try:
        key = path.read_bytes()
    except FileNotFoundError:
        try:
            path.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
            fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        except FileExistsError:  # another process made it meanwhile
            return _snapshot_key()
        except OSError:
            return None
        key = os.urandom(32)
        try:
            os.write(fd, key)
            os.fsync(fd)
        finally:
            os.close(fd)
    except OSError:
        return None
    return key if len(key) >= 16 else None


def _snapshot_mac(key: bytes, seq: int, code: str, state: bytes) -> bytes:
    import hmac

    message = b"%d\x00%s\x00" % (seq, code.encode()) + state
    return hmac.digest(key, message, "sha256")


def _signed_state(blob: bytes, seq: int, code: str) -> bytes | None:
    """The pickle inside a snapshot, if this user's key signed it for ``seq`` and ``code``."""
    import hmac

    key = _snapshot_key()
    head = len(_SNAPSHOT_MAGIC)
    if key is None or not blob.startswith(_SNAPSHOT_MAGIC) or len(blob) < head + _MAC_SIZE:
        return None
    mac, state = blob[head : head + _MAC_SIZE], blob[head + _MAC_SIZE :]
    if not hmac.compare_digest(mac, _snapshot_mac(key, seq, code, state)):
        return None
    return state


def _version(conn: sqlite3.Connection) -> int:
    return int(conn.execute("PRAGMA user_version").fetchone()[0])


def _migrate(conn: sqlite3.Connection, where: str, params_json: Mapping[str, Any]) -> None:
    """Bring the database to :data:`SCHEMA_VERSION` in one transaction; store the
    parameters if it has none yet."""
    conn.execute("BEGIN IMMEDIATE")
    try:
        version = _version(conn)
        if version > SCHEMA_VERSION:
            raise StoreError(
                f"{where} was written by a newer ctxmem (schema version {version}); this "
                f"ctxmem reads versions up to {SCHEMA_VERSION}. Upgrade ctxmem to open it."
            )
        while version < SCHEMA_VERSION:
            _MIGRATIONS[version](conn)
            version += 1
        conn.execute(f"PRAGMA user_version = {version}")
        if conn.execute("SELECT 1 FROM meta WHERE key = 'params'").fetchone() is None:
            now = datetime.now(UTC).isoformat()
            conn.executemany(
                "INSERT INTO meta (key, value) VALUES (?, ?)",
                [
                    ("params", dumps(dict(params_json))),
                    ("created", dumps(now)),
                    ("created_by", dumps(f"ctxmem {__version__}")),
                    WHOLE_WHEN_CLOSED,
                ],
            )
        conn.execute("COMMIT")
    except BaseException:
        with contextlib.suppress(sqlite3.Error):
            conn.execute("ROLLBACK")
        raise


def _create(path: Path, params_json: Mapping[str, Any], *, over_empty: bool) -> None:
    """Create a ctxmem database at ``path`` atomically: built whole in a temporary file
    of the same folder, then linked into place, so ``path`` never holds half a database.

    With ``over_empty``, ``path`` is an empty file, which it replaces (under a lock, so
    two processes opening it at once agree on one database). A file that appeared
    meanwhile is kept: it is then opened like any existing one.
    """
    folder = path.parent
    if not folder.is_dir():
        raise StoreError(f"{path} cannot be created: the folder {folder} does not exist.")
    try:
        fd, tmp_name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".new", dir=folder)
    except OSError as e:
        raise os_failure(str(path), "it cannot be created", e) from e
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        conn = sqlite3.connect(tmp, isolation_level=None)
        try:
            conn.execute(f"PRAGMA application_id = {APPLICATION_ID}")
            _migrate(conn, str(path), params_json)  # whole, in rollback-journal mode
        finally:
            conn.close()
        os.chmod(tmp, 0o644)  # what SQLite gives a file it creates (the umask aside)
        with open(tmp, "rb") as f:
            os.fsync(f.fileno())
        if over_empty:
            _replace_empty(tmp, path)
        else:
            with contextlib.suppress(FileExistsError):  # another process created it first
                os.link(tmp, path)
        fsync_dir(folder)
    except sqlite3.Error as e:
        raise failure(str(path), "it cannot be created", e) from e
    except OSError as e:
        raise os_failure(str(path), "it cannot be created", e) from e
    finally:
        for leftover in (tmp, Path(f"{tmp}-wal"), Path(f"{tmp}-shm")):
            with contextlib.suppress(FileNotFoundError):
                leftover.unlink()


def _replace_empty(tmp: Path, path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        try:
            import fcntl  # POSIX only

            fcntl.flock(fd, fcntl.LOCK_EX)
        except ImportError:  # pragma: no cover - Windows: no lock, the race is left open
            pass
        held, now = os.fstat(fd), os.stat(path)
        if (held.st_ino, held.st_dev) == (now.st_ino, now.st_dev) and now.st_size == 0:
            os.chmod(tmp, stat.S_IMODE(held.st_mode))
            os.replace(tmp, path)
    finally:
        os.close(fd)


def _connect(where: str, busy_timeout: float) -> sqlite3.Connection:
    """A read-write connection to an existing ctxmem database (or a new in-memory one).

    It leaves the file's journal mode as it is until a write was committed
    (:meth:`EventLog.commit`), so that opening a database and closing it without
    recording anything changes no byte of it.
    """
    target = MEMORY if where == MEMORY else file_uri(Path(where), "rw")
    try:
        conn = sqlite3.connect(
            target,
            uri=where != MEMORY,
            isolation_level=None,
            timeout=busy_timeout,
            check_same_thread=False,  # a lock in DurableReminder serialises every use
        )
    except sqlite3.Error as e:
        raise failure(where, "it cannot be opened for writing", e) from e
    try:
        conn.execute("PRAGMA synchronous = FULL")
    except sqlite3.Error as e:
        conn.close()
        raise failure(where, "it cannot be opened for writing", e) from e
    except BaseException:
        conn.close()
        raise
    return conn


def _enter_wal(conn: sqlite3.Connection) -> bool:
    """Put the database in write-ahead-log mode for the writes that follow; returns
    whether it is (not while another process keeps it busy, nor on a file system that
    does not allow it: the writes are then as durable, in rollback-journal mode)."""
    try:
        mode = conn.execute("PRAGMA journal_mode = WAL").fetchone()[0]
    except sqlite3.Error:
        return False
    return str(mode).lower() == "wal"


def _note_whole_when_closed(conn: sqlite3.Connection, busy_timeout: float) -> None:
    """Record :data:`WHOLE_WHEN_CLOSED` in a database that lacks it (one made by a ctxmem
    that did not fold its files yet), and checkpoint it into the file at once.

    Only if the file can be written now: while another process writes, or on a full
    disk, the note waits for the next opening (until then, a copy without its ``-wal``
    is only a warning of ``ctxmem check``).
    """
    key, value = WHOLE_WHEN_CLOSED
    if conn.execute("SELECT 1 FROM meta WHERE key = ?", (key,)).fetchone() is not None:
        return
    conn.execute("PRAGMA busy_timeout = 0")
    try:
        conn.execute("BEGIN IMMEDIATE")
        conn.execute("INSERT OR IGNORE INTO meta (key, value) VALUES (?, ?)", (key, value))
        conn.execute("COMMIT")
        conn.execute("PRAGMA wal_checkpoint(PASSIVE)")
    except sqlite3.Error:
        with contextlib.suppress(sqlite3.Error):
            conn.execute("ROLLBACK")
    finally:
        conn.execute(f"PRAGMA busy_timeout = {int(busy_timeout * 1000)}")


def _open_database(
    where: str, params_json: Mapping[str, Any], busy_timeout: float
) -> sqlite3.Connection:
    """A read-write connection to the ctxmem database ``where``, created if absent.

    Foreign, corrupt and newer files are refused before any write reaches them.
    """
    if where == MEMORY:
        conn = _connect(MEMORY, busy_timeout)
        conn.execute(f"PRAGMA application_id = {APPLICATION_ID}")
        _migrate(conn, where, params_json)
        return conn
    path = Path(where)
    try:
        size = path.stat().st_size if path.is_file() else None
    except OSError as e:
        raise StoreError(f"{path} cannot be read: {e.strerror}.") from e
    if not path.exists():
        _create(path, params_json, over_empty=False)
    elif size == 0:
        _create(path, params_json, over_empty=True)
    refuse_foreign(path)
    version = probe(path)
    conn = _connect(where, busy_timeout)
    try:
        try:
            if version < SCHEMA_VERSION or _version(conn) < SCHEMA_VERSION:
                _migrate(conn, where, params_json)
        except sqlite3.Error as e:
            raise failure(where, f"it cannot be brought to schema {SCHEMA_VERSION}", e) from e
        _note_whole_when_closed(conn, busy_timeout)
    except BaseException:
        close(conn, fold=True)
        raise
    return conn


def _open_read_only(where: str, busy_timeout: float) -> tuple[sqlite3.Connection, bool]:
    """A connection that reads an existing ctxmem database, and whether closing it may
    fold (:func:`~ctxmem.runtime.dbfile.reader`): nothing is created or migrated."""
    if where == MEMORY:
        raise ValidationError(
            must("path", "DurableReminder", "a database file when read_only=True", where)
        )
    path = Path(where)
    if not path.exists():
        raise StoreError(f"{path} does not exist. Nothing was created.")
    refuse_foreign(path)
    probe(path)
    return reader(path, busy_timeout)


def read_params(conn: sqlite3.Connection, where: str) -> dict[str, Any]:
    row = conn.execute("SELECT value FROM meta WHERE key = 'params'").fetchone()
    if row is None:
        raise StoreError(
            f"{where} holds no creation parameters: it is not a whole ctxmem database."
        )
    params = json.loads(row[0])
    if not isinstance(params, dict):
        raise StoreError(f"{where}: its creation parameters are not a JSON object.")
    return params


def _event_from_row(row: tuple[Any, ...], where: str) -> Event:
    seq, kind, day, time, payload = row
    try:
        return Event(int(seq), str(kind), day, datetime.fromisoformat(time), json.loads(payload))
    except (ValueError, TypeError) as e:
        raise StoreError(f"{where}: event {seq} cannot be read ({e}).") from e


def read_events(
    conn: sqlite3.Connection,
    where: str,
    after: int = 0,
    kinds: Sequence[str] | None = None,
    day: int | None = None,
) -> Iterator[Event]:
    sql = "SELECT seq, kind, day, time, payload FROM events WHERE seq > ?"
    args: list[Any] = [after]
    if kinds is not None:
        sql += f" AND kind IN ({', '.join('?' * len(kinds))})"
        args.extend(kinds)
    if day is not None:
        sql += " AND day = ?"
        args.append(day)
    try:
        rows = conn.execute(sql + " ORDER BY seq", args).fetchall()
    except sqlite3.Error as e:
        raise failure(where, "the event log cannot be read", e) from e
    for row in rows:
        yield _event_from_row(row, where)


_SETTING_CHARS = frozenset("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_.")


def _setting_key(key: Any, owner: str) -> str:
    """The meta-table key of the setting ``key`` (kept apart from the store's own keys)."""
    if not isinstance(key, str) or not key or len(key) > 100 or not set(key) <= _SETTING_CHARS:
        raise ValidationError(
            must("key", owner, "a name of letters, digits, '_' and '.' (at most 100)", key)
        )
    return f"setting.{key}"


# -- an open database -----------------------------------------------------------------------


class EventLog:
    """An open ctxmem database: its creation parameters, its events, snapshots and settings.

    The log knows nothing of the reminder: it stores events, hands them back in order,
    and keeps the signed snapshots and the settings a reminder asks it to keep. Its
    writes run between :meth:`begin` and :meth:`commit` (or :meth:`rollback`), one
    ``BEGIN IMMEDIATE`` transaction each, so that two processes never interleave.

    Parameters
    ----------
    where : str
        The database file, or ``":memory:"`` (from :func:`path_text`).
    params_json : mapping
        The creation parameters, stored when the database is created.
    busy_timeout : float
        Seconds a write waits for another process's.
    read_only : bool
        Open an existing database through a read-only connection.

    Raises
    ------
    StoreError
        The file is not a ctxmem database, is corrupt, or is from a newer ctxmem.
    """

    def __init__(
        self,
        where: str,
        params_json: Mapping[str, Any],
        *,
        busy_timeout: float,
        read_only: bool,
    ) -> None:
        self.where = where
        self.read_only = bool(read_only)
        if read_only:
            conn, self._fold = _open_read_only(where, busy_timeout)
        else:
            conn, self._fold = _open_database(where, params_json, busy_timeout), True
        try:
            try:
                self.params_json = read_params(conn, where)
            except sqlite3.DatabaseError as e:
                raise StoreError(f"{where} is not a whole ctxmem database ({e}).") from e
        except BaseException:
            close(conn, fold=self._fold)
            raise
        self._conn = conn
        self._wal = where == MEMORY  # a file enters write-ahead-log mode after its first write
        self.closed = False

    # -- events ---------------------------------------------------------------------------
    def events(
        self, after: int = 0, kinds: Sequence[str] | None = None, day: int | None = None
    ) -> Iterator[Event]:
        """The events after ``after``, in order, optionally only of ``kinds`` or of ``day``."""
        return read_events(self._conn, self.where, after, kinds, day)

    def begin(self) -> None:
        """Start a write (``BEGIN IMMEDIATE``): other processes wait until it ends."""
        self._conn.execute("BEGIN IMMEDIATE")

    def commit(self) -> None:
        """End the write, keeping what it did.

        A file in rollback-journal mode (nobody had it open) is then put in
        write-ahead-log mode, where it stays until the last connection to it closes: a
        write that is rolled back leaves the file byte for byte as it was.
        """
        self._conn.execute("COMMIT")
        if not self._wal:
            self._wal = _enter_wal(self._conn)

    def rollback(self) -> None:
        """End the write, undoing what it did (quietly if there is none)."""
        with contextlib.suppress(sqlite3.Error):
            self._conn.execute("ROLLBACK")

    def append(self, seq: int, kind: str, day: int | None, payload: str) -> None:
        """Inside a write: add event ``seq`` with its JSON ``payload``, stamped now (UTC)."""
        self._conn.execute(
            "INSERT INTO events (seq, kind, day, time, payload) VALUES (?, ?, ?, ?, ?)",
            (seq, kind, day, datetime.now(UTC).isoformat(), payload),
        )

    # -- snapshots --------------------------------------------------------------------------
    def latest_snapshot(self) -> tuple[int, bytes] | None:
        """The newest snapshot this code saved and this user's key signed: (seq, state).

        ``None`` when there is none, or none that can be trusted.
        """
        code = code_version()
        try:
            row = self._conn.execute(
                "SELECT seq, state FROM snapshots WHERE code = ? ORDER BY seq DESC LIMIT 1",
                (code,),
            ).fetchone()
        except sqlite3.Error:
            return None  # no snapshot table: replay it all
        if row is None:
            return None
        state = _signed_state(bytes(row[1]), int(row[0]), code)
        return None if state is None else (int(row[0]), state)

    def save_snapshot(self, seq: int, state: Callable[[], bytes | None]) -> bool:
        """Inside a write: keep ``state()`` as the snapshot at ``seq``, dropping older ones.

        ``state`` is called only when a key can sign it; it returns ``None`` when the
        state cannot be saved. Returns whether a snapshot was saved.
        """
        key = _snapshot_key()
        if key is None:
            return False  # no key: snapshots could not be trusted, so none is saved
        blob = state()
        if blob is None:
            return False
        code = code_version()
        signed = _SNAPSHOT_MAGIC + _snapshot_mac(key, seq, code, blob) + blob
        self._conn.execute("DELETE FROM snapshots")
        self._conn.execute(
            "INSERT INTO snapshots (seq, code, state) VALUES (?, ?, ?)", (seq, code, signed)
        )
        return True

    # -- settings ---------------------------------------------------------------------------
    def setting(self, key: str, owner: str) -> Any:
        """The value recorded under ``key`` by :meth:`record_setting`, or ``None``."""
        name = _setting_key(key, owner)
        try:
            row = self._conn.execute("SELECT value FROM meta WHERE key = ?", (name,)).fetchone()
        except sqlite3.Error as e:
            raise failure(self.where, "its settings cannot be read", e) from e
        return None if row is None else json.loads(row[0])

    def record_setting(self, key: str, value: Any, owner: str) -> Any:
        """Record ``value`` under ``key`` for good, or refuse another value; returns it."""
        name = _setting_key(key, owner)
        try:
            text = dumps(value)
        except (TypeError, ValueError):
            raise ValidationError(
                must("value", owner, "a JSON-serialisable value", value)
            ) from None
        if self.read_only:
            raise StoreError(
                f"{self.where} was opened read-only: the setting {key!r} was not recorded."
            )
        conn = self._conn
        try:
            self.begin()
            try:
                row = conn.execute("SELECT value FROM meta WHERE key = ?", (name,)).fetchone()
                if row is None:
                    conn.execute("INSERT INTO meta (key, value) VALUES (?, ?)", (name, text))
                conn.execute("COMMIT")
            except BaseException:
                self.rollback()  # SQLite may have rolled back already: the error is the cause
                raise
        except sqlite3.Error as e:
            raise failure(self.where, f"the setting {key!r} was not saved", e) from e
        if row is not None and json.loads(row[0]) != json.loads(text):
            raise StoreError(
                f"{self.where} keeps {key}={json.loads(row[0])!r}; it cannot become "
                f"{json.loads(text)!r}. Leave it out to use the stored value, or use another "
                "database."
            )
        return json.loads(text)

    def copy_into(self, target: sqlite3.Connection) -> int:
        """Copy the whole database into ``target`` with SQLite's online backup, as one read
        transaction sees it (other processes go on writing); returns the events copied."""
        conn = self._conn
        conn.execute("BEGIN")  # one snapshot for the count and the copy
        try:
            events = int(conn.execute("SELECT count(*) FROM events").fetchone()[0])
            conn.backup(target)
        finally:
            with contextlib.suppress(sqlite3.Error):
                conn.execute("COMMIT")
        return events

    def integrity_check(self) -> tuple[str, ...]:
        """SQLite's ``PRAGMA integrity_check``: the problems found, ``()`` when sound."""
        try:
            rows = [str(r[0]) for r in self._conn.execute("PRAGMA integrity_check")]
        except sqlite3.DatabaseError as e:
            return (str(e),)
        return () if rows == ["ok"] else tuple(rows)

    def close(self) -> None:
        """Close the connection (again: nothing), leaving the file whole if it was the last
        (:func:`~ctxmem.runtime.dbfile.close`)."""
        if not self.closed:
            self.closed = True
            close(self._conn, fold=self._fold)
