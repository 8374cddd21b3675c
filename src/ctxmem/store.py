"""Durable memory: a :class:`~ctxmem.household.GroceryReminder` that survives restarts.

The SQLite database holds the *log of what happened*: one row per call that
changed the reminder (teaching, learning, a patrol view, the end of a day with
its storage check and report, a reset, a user's list), in order, with its
arguments and its result. The reminder in memory is rebuilt by replaying that
log through the same :class:`~ctxmem.household.GroceryReminder` code (SUSTAIN
is seeded, so replay is exact), and every replayed report is compared with the
stored one: a change of code that would change the results is detected, not
silently adopted.

One code path therefore serves live use, reopening after a reboot or a crash,
several processes sharing one database (each applies the rows the others wrote
before it writes its own, under ``BEGIN IMMEDIATE``), and the history a GUI or
an explanation needs (:meth:`DurableReminder.history`).

Guarantees
----------
* Every call that changes state is committed (WAL mode, ``synchronous=FULL``)
  before it returns; a call that raised commits nothing and leaves the
  reminder as it was (it is rebuilt from the log).
* A file that is not a ctxmem database, a corrupt one, or one written by a
  newer schema is refused with :class:`~ctxmem.exceptions.StoreError` and is
  never modified.

Examples
--------
>>> from ctxmem.encoding import Detection as D
>>> r = DurableReminder(":memory:", storage=())
>>> for _ in range(3):
...     r.teach("kitchen", [D("milk"), D("apple")])
>>> r.learn_contexts()
>>> r.observe([D("apple")], "kitchen", day=1)
>>> r.end_day(1) is None, r.end_day(2).missing
(True, ('milk',))
>>> [e.kind for e in r.history()][-3:]
['observe', 'end_day', 'end_day']
>>> r.close()
"""

from __future__ import annotations

import contextlib
import hashlib
import inspect
import json
import math
import os
import pickle
import platform
import sqlite3
import stat
import tempfile
import threading
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from types import TracebackType
from typing import Any, TypeVar, cast

import numpy as np

from ctxmem import __version__
from ctxmem._validation import check_number, describe, must
from ctxmem.encoding import Box, Detection
from ctxmem.exceptions import StoreError, ValidationError
from ctxmem.household import GroceryReminder, Look
from ctxmem.predict import REASONERS, MissingReport
from ctxmem.stcm import Observation
from ctxmem.sustain import SustainParams

__all__ = [
    "APPLICATION_ID",
    "KINDS",
    "SCHEMA_VERSION",
    "SNAPSHOT_EVERY",
    "SNAPSHOT_KEY_ENV",
    "DatabaseCheck",
    "DurableReminder",
    "Event",
    "check_database",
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
KINDS: tuple[str, ...] = ("teach", "learn", "observe", "end_day", "reset", "user_list")
#: The ``time`` of the in-memory database's path in messages.
MEMORY = ":memory:"

_SQLITE_MAGIC = b"SQLite format 3\x00"
_T = TypeVar("_T")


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


def _dumps(value: Any) -> str:
    return json.dumps(value, default=_json_default, sort_keys=True, separators=(",", ":"))


def _detections_to_json(detections: Sequence[Detection]) -> list[dict[str, Any]]:
    return [
        {
            "label": d.label,
            "confidence": d.confidence,
            "box": None if d.box is None else list(d.box),
        }
        for d in detections
    ]


def _detections_from_json(items: Sequence[Mapping[str, Any]]) -> list[Detection]:
    out = []
    for item in items:
        box = item.get("box")
        out.append(
            Detection(
                item["label"], item["confidence"], None if box is None else cast(Box, tuple(box))
            )
        )
    return out


def _day_of(day: Any) -> int | None:
    """The day column of a call's row (the call itself refuses a day that is no integer)."""
    if isinstance(day, bool) or not isinstance(day, (int, np.integer)):
        return None
    return int(day)


def _materialized(detections: Any) -> Any:
    """``detections`` as a list when it is an iterable one, so it can be recorded after use.

    Anything else is passed on unchanged, so the reminder refuses it with its own message.
    """
    if isinstance(detections, (str, bytes, Mapping)) or not isinstance(detections, Iterable):
        return detections
    return list(detections)


# -- parameters ----------------------------------------------------------------------------

_OWNER = "GroceryReminder.open"


def _reminder_parameters() -> dict[str, Any]:
    """The keyword parameters of :class:`GroceryReminder` and their defaults."""
    sig = inspect.signature(GroceryReminder.__init__)
    return {
        name: p.default
        for name, p in sig.parameters.items()
        if name != "self"
        and p.kind in (p.KEYWORD_ONLY, p.POSITIONAL_OR_KEYWORD)
        and p.default is not p.empty
    }


def _param_to_json(name: str, value: Any) -> Any:
    """A constructor parameter as it is stored (JSON), or :class:`ValidationError`."""
    if name == "reasoner" and not isinstance(value, str):
        raise ValidationError(
            must(
                "reasoner",
                _OWNER,
                f"a registered reasoner name ({', '.join(sorted(REASONERS))}); a reasoner "
                "object cannot be stored in a database",
                value,
            )
        )
    if isinstance(value, SustainParams):
        return value.as_dict()
    if isinstance(value, np.generic):
        return value.item()
    if value is None or isinstance(value, (bool, int, float, str)):
        if isinstance(value, float) and not math.isfinite(value):
            raise ValidationError(must(name, _OWNER, "a finite number", value))
        return value
    if isinstance(value, (tuple, list)):
        return [_param_to_json(name, v) for v in value]
    raise ValidationError(must(name, _OWNER, "a value that can be stored (JSON)", value))


def _param_from_json(name: str, value: Any) -> Any:
    if name == "sustain_params" and isinstance(value, dict):
        return SustainParams(**value)
    if isinstance(value, list):
        return tuple(value)
    return value


def _resolve_params(given: Mapping[str, Any]) -> dict[str, Any]:
    """Every constructor parameter, given or default, with iterables made tuples."""
    known = _reminder_parameters()
    for name in given:
        if name not in known:
            raise ValidationError(
                must(
                    "params",
                    _OWNER,
                    f"parameters of GroceryReminder ({', '.join(known)})",
                    name,
                )
            )
    out = {**known, **given}
    if isinstance(out.get("storage"), str):  # one storage context, as GroceryReminder reads it
        out["storage"] = (out["storage"],)
    for name, value in out.items():
        if isinstance(value, Iterable) and not isinstance(value, (str, bytes, Mapping)):
            out[name] = tuple(value)
    return out


# -- the database file ---------------------------------------------------------------------


def _path_text(path: Any) -> str:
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


def _refuse_foreign(path: Path) -> None:
    """Raise :class:`StoreError` unless ``path`` starts like a ctxmem database (reads only)."""
    try:
        with open(path, "rb") as f:
            head = f.read(100)
    except IsADirectoryError:
        raise StoreError(f"{path} is a folder, not a ctxmem database file.") from None
    except OSError as e:
        raise StoreError(f"{path} cannot be read: {e.strerror}.") from e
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


def _uri(path: Path, mode: str) -> str:
    return f"{path.resolve().as_uri()}?mode={mode}"


def _probe(path: Path) -> int:
    """The schema version of a ctxmem file, read through a read-only connection.

    Raises :class:`StoreError` when the file is newer than this code or corrupt.
    """
    try:
        conn = sqlite3.connect(_uri(path, "ro"), uri=True, isolation_level=None)
    except sqlite3.Error as e:
        raise StoreError(f"{path} cannot be opened: {e}. Nothing was written.") from e
    try:
        version = int(conn.execute("PRAGMA user_version").fetchone()[0])
        if version > SCHEMA_VERSION:
            raise StoreError(
                f"{path} was written by a newer ctxmem (schema version {version}; this "
                f"ctxmem {__version__} reads versions up to {SCHEMA_VERSION}). Nothing was "
                "written; upgrade ctxmem to open it."
            )
        problems = [row[0] for row in conn.execute("PRAGMA quick_check")]
    except sqlite3.DatabaseError as e:
        raise StoreError(
            f"{path} is corrupt or unreadable ({e}). Nothing was written; "
            f"run 'ctxmem check --db {path}'."
        ) from e
    finally:
        conn.close()
    if problems != ["ok"]:
        raise StoreError(
            f"{path} is corrupt ({problems[0]}). Nothing was written; "
            f"run 'ctxmem check --db {path}'."
        )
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


def code_version() -> str:
    """A fingerprint of the code that replays the log: ctxmem's core modules, numpy, Python.

    A snapshot is used only by the code that saved it; any change to these modules makes
    reopening replay the whole log again (and check every recorded report on the way).
    """
    global _CODE_VERSION
    if _CODE_VERSION is None:
        digest = hashlib.sha256()
        digest.update(f"{__version__} {np.__version__} {platform.python_version()}".encode())
        package = Path(__file__).resolve().parent
        for source in sorted(package.glob("*.py")):
            digest.update(source.name.encode())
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
                    ("params", _dumps(dict(params_json))),
                    ("created", _dumps(now)),
                    ("created_by", _dumps(f"ctxmem {__version__}")),
                ],
            )
        conn.execute("COMMIT")
    except BaseException:
        with contextlib.suppress(sqlite3.Error):
            conn.execute("ROLLBACK")
        raise


def _fsync_dir(folder: Path) -> None:
    with contextlib.suppress(OSError):  # not every platform can open a folder
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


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
        raise StoreError(f"{path} cannot be created: {e.strerror}.") from e
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        conn = sqlite3.connect(tmp, isolation_level=None)
        try:
            conn.execute(f"PRAGMA application_id = {APPLICATION_ID}")
            _migrate(conn, str(path), params_json)
            conn.execute("PRAGMA journal_mode = WAL")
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
        _fsync_dir(folder)
    except sqlite3.Error as e:
        raise StoreError(f"{path} cannot be created: {e}.") from e
    except OSError as e:
        raise StoreError(f"{path} cannot be created: {e.strerror or e}.") from e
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
    """A read-write connection to an existing ctxmem database (or a new in-memory one)."""
    target = MEMORY if where == MEMORY else _uri(Path(where), "rw")
    try:
        conn = sqlite3.connect(
            target,
            uri=where != MEMORY,
            isolation_level=None,
            timeout=busy_timeout,
            check_same_thread=False,  # a lock in DurableReminder serialises every use
        )
    except sqlite3.Error as e:
        raise StoreError(f"{where} cannot be opened for writing: {e}.") from e
    try:
        if where != MEMORY:
            mode = conn.execute("PRAGMA journal_mode = WAL").fetchone()[0]
            if str(mode).lower() != "wal":
                raise StoreError(
                    f"{where}: its file system does not allow write-ahead logging "
                    f"(journal mode {mode!r}); put the database on a local disk."
                )
        conn.execute("PRAGMA synchronous = FULL")
    except BaseException:
        conn.close()
        raise
    return conn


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
    _refuse_foreign(path)
    version = _probe(path)
    conn = _connect(where, busy_timeout)
    try:
        if version < SCHEMA_VERSION or _version(conn) < SCHEMA_VERSION:
            _migrate(conn, where, params_json)
    except sqlite3.Error as e:
        conn.close()
        raise StoreError(f"{where} cannot be brought to schema {SCHEMA_VERSION}: {e}.") from e
    except BaseException:
        conn.close()
        raise
    return conn


def _open_read_only(where: str, busy_timeout: float) -> sqlite3.Connection:
    """A read-only connection to an existing ctxmem database: nothing is created or migrated."""
    if where == MEMORY:
        raise ValidationError(
            must("path", "DurableReminder", "a database file when read_only=True", where)
        )
    path = Path(where)
    if not path.exists():
        raise StoreError(f"{path} does not exist. Nothing was created.")
    _refuse_foreign(path)
    _probe(path)
    try:
        return sqlite3.connect(
            _uri(path, "ro"),
            uri=True,
            isolation_level=None,
            timeout=busy_timeout,
            check_same_thread=False,  # a lock in DurableReminder serialises every use
        )
    except sqlite3.Error as e:
        raise StoreError(f"{where} cannot be opened: {e}. Nothing was written.") from e


def _read_params(conn: sqlite3.Connection, where: str) -> dict[str, Any]:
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


def _read_events(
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
        raise StoreError(f"{where}: the event log cannot be read ({e}).") from e
    for row in rows:
        yield _event_from_row(row, where)


# -- replay --------------------------------------------------------------------------------


def _diverged(where: str, event: Event, what: str) -> StoreError:
    return StoreError(
        f"{where}: replaying event {event.seq} ({event.kind}"
        + ("" if event.day is None else f", day {event.day}")
        + f") {what}. The database was written by code that behaves differently from this "
        "ctxmem; open it with the version that wrote it, or start a new database."
    )


def _replay_look(looks: Mapping[str, Any], event: Event, where: str) -> Look:
    def look(context: str) -> Sequence[Detection]:
        if context not in looks:
            raise _diverged(where, event, f"looked into {context!r}, which was not looked into")
        return _detections_from_json(looks[context])

    return look


def _event_day(event: Event, where: str) -> int:
    if event.day is None:
        raise _diverged(where, event, "has no day")
    return event.day


def _apply(reminder: GroceryReminder, event: Event, where: str) -> None:
    """Apply one recorded call to ``reminder`` through :class:`GroceryReminder`'s own
    methods, and check its result against the recorded one."""
    p = event.payload
    try:
        if event.kind == "teach":
            GroceryReminder.teach(reminder, p["context"], _detections_from_json(p["detections"]))
        elif event.kind == "learn":
            GroceryReminder.learn_contexts(reminder)
        elif event.kind == "observe":
            GroceryReminder.observe(
                reminder,
                _detections_from_json(p["detections"]),
                p["context"],
                _event_day(event, where),
            )
        elif event.kind == "end_day":
            looks = p["looks"]
            look = None if looks is None else _replay_look(looks, event, where)
            report = GroceryReminder.end_day(reminder, _event_day(event, where), look)
            got = None if report is None else report.to_dict()
            if _dumps(got) != _dumps(p["report"]):
                raise _diverged(where, event, "gave another report than the recorded one")
        elif event.kind == "reset":
            GroceryReminder.reset(reminder)
        elif event.kind == "user_list":
            result = GroceryReminder.compare(reminder, p["user_list"])
            if list(result) != list(p["result"]):
                raise _diverged(where, event, "compared the user's list differently")
        else:
            raise _diverged(where, event, f"has the unknown kind {event.kind!r}")
    except StoreError:
        raise
    except Exception as e:
        raise _diverged(where, event, f"raised {type(e).__name__}: {e}") from e


# -- the durable reminder ------------------------------------------------------------------


_SETTING_CHARS = frozenset("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_.")


def _setting_key(key: Any, owner: str) -> str:
    """The meta-table key of the setting ``key`` (kept apart from the store's own keys)."""
    if not isinstance(key, str) or not key or len(key) > 100 or not set(key) <= _SETTING_CHARS:
        raise ValidationError(
            must("key", owner, "a name of letters, digits, '_' and '.' (at most 100)", key)
        )
    return f"setting.{key}"


class DurableReminder(GroceryReminder):
    """A :class:`GroceryReminder` bound to a SQLite database that records every change.

    Usually made by :meth:`GroceryReminder.open`. It is a ``GroceryReminder``
    in every respect; in addition each call that changes state (``teach``,
    ``learn_contexts``, ``observe``, ``end_day``, ``reset``, ``compare``) is
    committed to the database before it returns, and a call that raised
    commits nothing and changes nothing.

    Parameters
    ----------
    path : str or os.PathLike
        The database file, created if absent (an empty file counts as absent);
        ``":memory:"`` keeps it in memory.
    busy_timeout : float, default 30.0
        Seconds a call waits for another process's write to finish.
    read_only : bool, default False
        Open an existing database through a read-only connection: nothing is
        created, migrated or snapshotted, and a recorded call raises
        :class:`~ctxmem.exceptions.StoreError` (what ``ctxmem status`` uses).
    **params
        :class:`GroceryReminder`'s parameters. A new database stores them;
        reopening one with no parameters uses the stored ones, and with a
        parameter that differs from the stored value is an error. The
        reasoner must be given by its registered name.

    Raises
    ------
    StoreError
        The file is not a ctxmem database, is corrupt or from a newer ctxmem;
        a parameter differs from the stored one; replaying the log does not
        reproduce a recorded result.
    ValidationError
        A parameter is malformed or cannot be stored (a reasoner object).

    Attributes
    ----------
    path : str
        The database, as given (or ``":memory:"``).
    params : dict
        The creation parameters the reminder runs with.

    Notes
    -----
    Only the reminder's methods are recorded: changing its parts directly
    (``r.grocery_list.reset()``) is not, and is lost at the next reopening.
    Attributes read directly (``r.grocery_list``, ``r.stcm``) show the state
    as of this process's last call; :meth:`refresh` applies what other
    processes wrote since (``report`` and :meth:`history` do so themselves).
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        busy_timeout: float = 30.0,
        read_only: bool = False,
        **params: Any,
    ) -> None:
        where = _path_text(path)
        timeout = check_number(busy_timeout, "busy_timeout", _OWNER, low=0.0)
        given = _resolve_params(params)
        self._store_lock = threading.RLock()
        self._store_where = where
        self._store_seq = 0
        self._store_snap_seq = 0  # the seq of the snapshot last saved or restored
        self._store_inside = 1  # > 0 while a call or a replay runs: inner calls are not logged
        self._store_broken: StoreError | None = None
        self._store_observers: list[Callable[[Observation], None]] = []
        self._store_closed = True
        self._store_read_only = bool(read_only)
        # Build (and so validate) the reminder before a file is touched.
        GroceryReminder.__init__(self, **given)
        self._store_inside = 0
        given_json = {name: _param_to_json(name, value) for name, value in given.items()}
        if read_only:
            conn = _open_read_only(where, timeout)
        else:
            conn = _open_database(where, given_json, timeout)
        try:
            try:
                stored = _read_params(conn, where)
            except sqlite3.DatabaseError as e:
                raise StoreError(f"{where} is not a whole ctxmem database ({e}).") from e
            defaults = _reminder_parameters()
            for name in params:
                want = stored.get(name, _param_to_json(name, defaults[name]))
                if given_json[name] != want:
                    raise StoreError(
                        f"{where} was created with {name}={want!r}; it was opened with "
                        f"{name}={given_json[name]!r}. Open it without {name!r} to use the "
                        "stored value, or choose another file."
                    )
            self.params = {
                name: _param_from_json(name, stored[name]) if name in stored else value
                for name, value in given.items()
            }
            self.path = where
            self._store_conn = conn
            self._store_closed = False
            self._store_rebuild()
            if not read_only and self._store_seq - self._store_snap_seq >= SNAPSHOT_EVERY:
                self._store_snapshot_now()
        except BaseException:
            conn.close()
            raise

    # -- the log ---------------------------------------------------------------------------
    @property
    def last_seq(self) -> int:
        """The ``seq`` of the last event applied to this reminder (0 before any)."""
        return self._store_seq

    def _store_usable(self) -> sqlite3.Connection:
        if self._store_closed:
            raise StoreError(
                f"{self._store_where}: this reminder was closed; open the database again "
                "with GroceryReminder.open()."
            )
        if self._store_broken is not None:
            raise self._store_broken
        return self._store_conn

    def _store_catch_up(self, conn: sqlite3.Connection) -> int:
        """Apply the events other processes wrote since ours; returns how many."""
        n = 0
        self._store_inside += 1
        try:
            for event in _read_events(conn, self._store_where, self._store_seq):
                if event.seq != self._store_seq + 1:
                    raise StoreError(
                        f"{self._store_where}: the event log jumps from {self._store_seq} to "
                        f"{event.seq}; events are missing."
                    )
                _apply(self, event, self._store_where)
                self._store_seq = event.seq
                n += 1
        except StoreError as e:
            self._store_broken = e
            raise
        finally:
            self._store_inside -= 1
        return n

    def _store_rebuild(self) -> None:
        """Make the reminder again from its parameters, the latest snapshot this code
        saved, and the events after it."""
        observers = list(self._store_observers)
        self._store_inside += 1
        try:
            try:
                GroceryReminder.__init__(self, **self.params)
            except ValidationError as e:
                raise StoreError(
                    f"{self._store_where}: this ctxmem refuses the parameters the database "
                    f"was created with ({e})."
                ) from e
            self._store_seq = 0
            self._store_snap_seq = 0
            self._store_broken = None
            self._store_restore_snapshot()
            self._store_catch_up(self._store_conn)
        finally:
            self._store_inside -= 1
        for callback in observers:
            GroceryReminder.add_observer(self, callback)

    def _store_state(self) -> dict[str, Any]:
        """The reminder's own attributes (the store's and the observers' left out)."""
        return {
            k: v
            for k, v in vars(self).items()
            if not k.startswith("_store_") and k not in ("params", "path")
        }

    def _store_restore_snapshot(self) -> None:
        try:
            row = self._store_conn.execute(
                "SELECT seq, state FROM snapshots WHERE code = ? ORDER BY seq DESC LIMIT 1",
                (code_version(),),
            ).fetchone()
        except sqlite3.Error:
            return  # no snapshot table: replay it all
        if row is None:
            return
        fresh = self._store_state()
        signed = _signed_state(bytes(row[1]), int(row[0]), code_version())
        if signed is None:  # made elsewhere, or altered: never unpickled
            return
        try:
            state = pickle.loads(signed)  # written by this user's ctxmem (it signed it)
            if not isinstance(state, dict) or set(state) != set(fresh):
                return
        except Exception:  # a damaged snapshot only costs the full replay
            return
        vars(self).update(state)
        self._store_seq = self._store_snap_seq = int(row[0])

    def _store_save_snapshot(self, conn: sqlite3.Connection) -> None:
        """Inside the current write: save the state at ``_store_seq`` and drop older ones."""
        observers = list(self._store_observers)
        for callback in observers:
            GroceryReminder.remove_observer(self, callback)  # a user's callback is no state
        key = _snapshot_key()
        if key is None:
            return  # no key: snapshots could not be trusted, so none is saved
        try:
            state = pickle.dumps(self._store_state(), protocol=pickle.HIGHEST_PROTOCOL)
        except Exception:  # something in the state cannot be pickled: replay instead
            return
        finally:
            for callback in observers:
                GroceryReminder.add_observer(self, callback)
        code = code_version()
        blob = _SNAPSHOT_MAGIC + _snapshot_mac(key, self._store_seq, code, state) + state
        conn.execute("DELETE FROM snapshots")
        conn.execute(
            "INSERT INTO snapshots (seq, code, state) VALUES (?, ?, ?)",
            (self._store_seq, code, blob),
        )
        self._store_snap_seq = self._store_seq

    def _store_record(
        self,
        kind: str,
        day: int | None,
        call: Callable[[], _T],
        payload: Callable[[_T], dict[str, Any]],
    ) -> _T:
        """Run ``call`` on the reminder and commit it as one event, or change nothing."""
        with self._store_lock:
            if self._store_inside:  # called by the reminder's own code, or by a replay
                return call()
            conn = self._store_usable()
            if self._store_read_only:
                raise StoreError(
                    f"{self._store_where} was opened read-only: the {kind} was not recorded."
                )
            try:
                conn.execute("BEGIN IMMEDIATE")
            except sqlite3.Error as e:
                raise StoreError(f"{self._store_where}: cannot start a write ({e}).") from e
            try:
                self._store_catch_up(conn)
                self._store_inside += 1
                try:
                    result = call()
                finally:
                    self._store_inside -= 1
                seq = self._store_seq + 1
                try:
                    text = _dumps(payload(result))
                except (TypeError, ValueError) as e:
                    raise StoreError(
                        f"{self._store_where}: the {kind} cannot be recorded ({e})."
                    ) from e
                row = (seq, kind, day, datetime.now(UTC).isoformat(), text)
                conn.execute(
                    "INSERT INTO events (seq, kind, day, time, payload) VALUES (?, ?, ?, ?, ?)",
                    row,
                )
                self._store_seq = seq
                if seq - self._store_snap_seq >= SNAPSHOT_EVERY:
                    self._store_save_snapshot(conn)
                conn.execute("COMMIT")
            except BaseException as e:
                with contextlib.suppress(sqlite3.Error):
                    conn.execute("ROLLBACK")
                if self._store_broken is None:
                    self._store_rebuild()  # undo whatever the failed call changed
                if isinstance(e, sqlite3.Error):
                    raise StoreError(f"{self._store_where}: the {kind} was not saved ({e}).") from e
                raise
            return result

    def _store_snapshot_now(self) -> None:
        conn = self._store_conn
        try:
            conn.execute("BEGIN IMMEDIATE")
            try:
                if self._store_catch_up(conn) == 0:  # the state is still that of the last event
                    self._store_save_snapshot(conn)
                conn.execute("COMMIT")
            except BaseException:
                conn.execute("ROLLBACK")
                raise
        except sqlite3.Error:
            pass  # busy or read-only: the snapshot waits for the next write

    def refresh(self) -> int:
        """Apply the events other processes wrote since this one's last call.

        Returns
        -------
        int
            How many events were applied.
        """
        with self._store_lock:
            return self._store_catch_up(self._store_usable())

    def history(
        self, kind: str | Iterable[str] | None = None, day: int | None = None
    ) -> tuple[Event, ...]:
        """The recorded events in order, optionally only those of ``kind`` or of ``day``.

        Parameters
        ----------
        kind : str or iterable of str, optional
            One or several of :data:`KINDS`.
        day : int, optional
            Only the events of this logical day (``observe``, ``end_day``).
        """
        kinds: tuple[str, ...] | None = None
        if kind is not None:
            kinds = (kind,) if isinstance(kind, str) else tuple(kind)
            for k in kinds:
                if k not in KINDS:
                    raise ValidationError(
                        must("kind", "DurableReminder.history", f"one of {KINDS}", k)
                    )
        if day is not None and (isinstance(day, bool) or not isinstance(day, int)):
            raise ValidationError(must("day", "DurableReminder.history", "an integer", day))
        with self._store_lock:
            conn = self._store_usable()
            self._store_catch_up(conn)
            return tuple(_read_events(conn, self._store_where, 0, kinds, day))

    def setting(self, key: str) -> Any:
        """The value recorded under ``key`` by :meth:`record_setting`, or ``None``."""
        key = _setting_key(key, "DurableReminder.setting")
        with self._store_lock:
            conn = self._store_usable()
            try:
                row = conn.execute("SELECT value FROM meta WHERE key = ?", (key,)).fetchone()
            except sqlite3.Error as e:
                raise StoreError(f"{self._store_where}: its settings cannot be read ({e}).") from e
        return None if row is None else json.loads(row[0])

    def record_setting(self, key: str, value: Any) -> Any:
        """Record a setting the database keeps for good (the robot's clock, say); returns it.

        A setting is written once: recording the value already stored does
        nothing, and recording another one is refused, so every program that
        opens the database uses the same one.

        Parameters
        ----------
        key : str
            A name of letters, digits, ``_`` and ``.``.
        value : JSON-serialisable

        Raises
        ------
        StoreError
            Another value is stored under ``key``, or the database is read-only.
        ValidationError
            ``key`` is malformed or ``value`` cannot be written as JSON.
        """
        owner = "DurableReminder.record_setting"
        name = _setting_key(key, owner)
        try:
            text = _dumps(value)
        except (TypeError, ValueError):
            raise ValidationError(
                must("value", owner, "a JSON-serialisable value", value)
            ) from None
        with self._store_lock:
            conn = self._store_usable()
            if self._store_read_only:
                raise StoreError(
                    f"{self._store_where} was opened read-only: the setting {key!r} was not "
                    "recorded."
                )
            try:
                conn.execute("BEGIN IMMEDIATE")
                try:
                    row = conn.execute("SELECT value FROM meta WHERE key = ?", (name,)).fetchone()
                    if row is None:
                        conn.execute("INSERT INTO meta (key, value) VALUES (?, ?)", (name, text))
                    conn.execute("COMMIT")
                except BaseException:
                    conn.execute("ROLLBACK")
                    raise
            except sqlite3.Error as e:
                raise StoreError(
                    f"{self._store_where}: the setting {key!r} was not saved ({e})."
                ) from e
        if row is not None and json.loads(row[0]) != json.loads(text):
            raise StoreError(
                f"{self._store_where} keeps {key}={json.loads(row[0])!r}; it cannot become "
                f"{json.loads(text)!r}. Leave it out to use the stored value, or use another "
                "database."
            )
        return json.loads(text)

    def integrity_check(self) -> tuple[str, ...]:
        """Run SQLite's ``PRAGMA integrity_check``: the problems found, ``()`` when sound."""
        with self._store_lock:
            conn = self._store_usable()
            try:
                rows = [str(r[0]) for r in conn.execute("PRAGMA integrity_check")]
            except sqlite3.DatabaseError as e:
                return (str(e),)
        return () if rows == ["ok"] else tuple(rows)

    def close(self) -> None:
        """Close the database; the reminder can still be read, but no longer changed."""
        with self._store_lock:
            if not self._store_closed:
                self._store_closed = True
                self._store_conn.close()

    def __enter__(self) -> DurableReminder:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def __repr__(self) -> str:
        state = "closed" if self._store_closed else f"{self._store_seq} events"
        return f"DurableReminder({self._store_where!r}, {state})"

    # -- the recorded calls ------------------------------------------------------------------
    def teach(self, context: str, detections: Sequence[Detection]) -> None:
        """Teach one view of ``context`` (see :meth:`GroceryReminder.teach`); recorded."""
        dets = _materialized(detections)
        self._store_record(
            "teach",
            None,
            lambda: super(DurableReminder, self).teach(context, dets),
            lambda _: {"context": context, "detections": _detections_to_json(dets)},
        )

    def learn_contexts(self) -> None:
        """Learn the taught contexts (see :meth:`GroceryReminder.learn_contexts`); recorded."""
        self._store_record("learn", None, super().learn_contexts, lambda _: {})

    def observe(self, detections: Sequence[Detection], context: str, day: int) -> None:
        """Store one patrol view (see :meth:`GroceryReminder.observe`); recorded."""
        dets = _materialized(detections)
        self._store_record(
            "observe",
            _day_of(day),
            lambda: super(DurableReminder, self).observe(dets, context, day),
            lambda _: {"context": context, "detections": _detections_to_json(dets)},
        )

    def end_day(self, day: int, look: Look | None = None) -> MissingReport | None:
        """Close ``day`` (see :meth:`GroceryReminder.end_day`); recorded with what each
        storage visit detected, so that replaying never calls the robot."""
        looks: dict[str, list[dict[str, Any]]] | None = None if look is None else {}
        recording: Look | None = look
        if look is not None and callable(look):

            def recording(context: str) -> Sequence[Detection]:
                seen = _materialized(look(context))
                if looks is not None and isinstance(seen, list):
                    looks[context] = _detections_to_json(
                        [d for d in seen if isinstance(d, Detection)]
                    )
                return seen  # type: ignore[no-any-return]

        return self._store_record(
            "end_day",
            _day_of(day),
            lambda: super(DurableReminder, self).end_day(day, recording),
            lambda report: {
                "looks": looks,
                "report": None if report is None else report.to_dict(),
            },
        )

    def reset(self) -> None:
        """Empty the list after shopping (see :meth:`GroceryReminder.reset`); recorded."""
        self._store_record("reset", None, super().reset, lambda _: {})

    def compare(self, user_list: Iterable[str]) -> tuple[str, ...]:
        """What the robot believes to buy that ``user_list`` lacks (see
        :meth:`GroceryReminder.compare`); the user's list is recorded."""
        names = _materialized(user_list)
        return self._store_record(
            "user_list",
            None,
            lambda: super(DurableReminder, self).compare(names),
            lambda result: {"user_list": list(names), "result": list(result)},
        )

    @property
    def report(self) -> MissingReport | None:
        """The latest report since the last reset.

        Events other processes wrote are applied first (unless the reminder was closed).
        """
        with self._store_lock:
            if not (self._store_inside or self._store_closed):
                self._store_catch_up(self._store_usable())
            return super().report

    def add_observer(self, callback: Callable[[Observation], None]) -> None:
        """Call ``callback(observation)`` after every stored patrol view (not recorded)."""
        super().add_observer(callback)
        self._store_observers.append(callback)

    def remove_observer(self, callback: Callable[[Observation], None]) -> None:
        """Stop calling ``callback``; unknown callbacks are ignored."""
        super().remove_observer(callback)
        if callback in self._store_observers:
            self._store_observers.remove(callback)


# -- checking a file -----------------------------------------------------------------------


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
    where = _path_text(path)
    if where == MEMORY:
        raise ValidationError(must("path", "check_database", "a database file", path))
    p = Path(where)
    if not p.exists():
        raise StoreError(f"{p} does not exist.")
    _refuse_foreign(p)
    version = _probe(p)
    try:
        conn = sqlite3.connect(_uri(p, "ro"), uri=True, isolation_level=None)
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
        stored = _read_params(conn, where)
        events = list(_read_events(conn, where))
    except sqlite3.DatabaseError as e:
        raise StoreError(f"{p} is corrupt or unreadable ({e}).") from e
    finally:
        conn.close()
    defaults = _reminder_parameters()
    params = {
        name: _param_from_json(name, stored[name]) if name in stored else value
        for name, value in defaults.items()
    }
    reminder = GroceryReminder(**params)
    counts = dict.fromkeys(KINDS, 0)
    for i, event in enumerate(events, start=1):
        if event.seq != i:
            raise StoreError(f"{p}: the event log jumps from {i - 1} to {event.seq}.")
        _apply(reminder, event, where)
        counts[event.kind] = counts.get(event.kind, 0) + 1
    days = [e.day for e in events if e.day is not None]
    reports = sum(1 for e in events if e.kind == "end_day" and e.payload.get("report"))
    return DatabaseCheck(
        where, version, stored, counts, len(events), max(days) if days else None, reports
    )
