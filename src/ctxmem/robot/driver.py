"""One driver per robot database: the lock that ``ctxmem run``, ``patrol`` and ``replay`` hold.

Two programs that drive the same robot from one database (``ctxmem run`` left running,
then a ``ctxmem patrol`` by hand) would send it two patrols at once: on a Fetch, two
``move_base`` clients. So a program that drives a database's robot first takes its
*driver lock*, :class:`DriverLock`, and a second one is refused at once with a
:class:`~ctxmem.exceptions.DriverBusyError` naming the holder (its command, process id,
machine, and since when). Reading a database never takes the lock: ``ctxmem status``,
``history``, ``check``, ``backup`` and the GUI's page stay free, and so do ``teach`` and
``learn``, which do not move the robot.

The lock is an advisory lock of the operating system (``flock``) on a file beside the
database, ``FILE.driver``, which also holds the holder's details as JSON. The system
releases it when the process ends, however it ends: a driver killed with ``kill -9``
or lost in a power cut leaves no stale lock behind (at most the file, whose details
the next driver replaces). A driver that ends normally removes the file.

It needs POSIX advisory locks (Linux, macOS, every robot ROS 1 runs on). Where Python
has no ``fcntl`` (Windows) the lock cannot be taken: :class:`DriverLock` then refuses
nothing, and says so in the log.

Examples
--------
>>> import tempfile, pathlib
>>> folder = tempfile.TemporaryDirectory()
>>> db = pathlib.Path(folder.name, "robot.db")
>>> with DriverLock(db, command="my patrol"):
...     try:
...         DriverLock(db, command="a second patrol").acquire()
...     except DriverBusyError as e:
...         print(e.pid == os.getpid(), "my patrol" in str(e))
True True
>>> sorted(p.name for p in pathlib.Path(folder.name).iterdir())  # released: no file left
[]
>>> folder.cleanup()
"""

from __future__ import annotations

import contextlib
import errno
import json
import logging
import os
import socket
import sys
from datetime import UTC, datetime
from pathlib import Path
from types import TracebackType
from typing import Any, Self

from ctxmem._validation import must
from ctxmem.exceptions import DiskFullError, DriverBusyError, StoreError, ValidationError

__all__ = ["DRIVER_SUFFIX", "DriverLock", "driver_lock_path"]

logger = logging.getLogger("ctxmem.robot")

#: The lock file of the database ``FILE`` is ``FILE`` followed by this.
DRIVER_SUFFIX = ".driver"


def driver_lock_path(database: str | os.PathLike[str]) -> Path:
    """The lock file of ``database``: ``FILE.driver`` beside the file its path resolves to
    (so two spellings of one database, or a link to it, share one lock)."""
    path = Path(database).resolve()
    return path.with_name(path.name + DRIVER_SUFFIX)


def _try_lock(fd: int) -> bool:
    """Take the exclusive lock of ``fd`` if nobody holds it; returns whether it was taken."""
    if sys.platform == "win32":  # pragma: no cover - no advisory locks (see the module)
        logger.warning("no advisory locks on this platform: a second driver is not refused")
        return True
    import fcntl

    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    return True


def _holder(fd: int) -> dict[str, Any]:
    """The details the holder wrote in the lock file (``{}`` while it is still writing them)."""
    try:
        data = json.loads(os.pread(fd, 4096, 0) or b"{}")
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}


def _same_file(fd: int, path: Path) -> bool:
    """Whether ``path`` still names the file open as ``fd`` (a releasing driver removes it)."""
    try:
        now = os.stat(path)
    except FileNotFoundError:
        return False
    held = os.fstat(fd)
    return (held.st_ino, held.st_dev) == (now.st_ino, now.st_dev)


class DriverLock:
    """The driver lock of a robot database: one process at a time drives its robot.

    Use it as a context manager around everything that drives the robot, or call
    :meth:`acquire` and :meth:`release`.

    Parameters
    ----------
    database : str or os.PathLike
        The database file (it need not exist yet; its folder must).
    command : str, default "ctxmem"
        What the holder is, as a refused driver's message names it (``"ctxmem run"``).

    Raises
    ------
    DriverBusyError
        From :meth:`acquire`: another process holds the lock.
    DiskFullError
        From :meth:`acquire`: the holder's details cannot be written (the lock is not kept).
    """

    def __init__(self, database: str | os.PathLike[str], *, command: str = "ctxmem") -> None:
        owner = "DriverLock"
        if not isinstance(database, (str, os.PathLike)) or not os.fspath(database):
            raise ValidationError(must("database", owner, "a file path", database))
        if not isinstance(command, str) or not command.strip():
            raise ValidationError(must("command", owner, "a non-blank string", command))
        self.database = os.fspath(database)
        self.path = driver_lock_path(database)
        self.command = command
        self._fd: int | None = None

    @property
    def held(self) -> bool:
        """Whether this object holds the lock now."""
        return self._fd is not None

    def acquire(self) -> Self:
        """Take the lock, or raise :class:`~ctxmem.exceptions.DriverBusyError` at once."""
        if self._fd is not None:
            return self
        while True:
            try:
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            except OSError as e:
                raise StoreError(
                    f"{self.database}: its driver lock {self.path} cannot be opened "
                    f"({e.strerror or e})."
                ) from e
            if not _try_lock(fd):
                holder = _holder(fd)
                os.close(fd)
                raise self._busy(holder)
            if _same_file(fd, self.path):
                break
            os.close(fd)  # taken from a driver that was removing its file: take the new one
        self._fd = fd
        try:
            self._write_holder(fd)
        except BaseException:
            self.release()
            raise
        return self

    def _write_holder(self, fd: int) -> None:
        details = {
            "pid": os.getpid(),
            "host": socket.gethostname(),
            "since": datetime.now(UTC).isoformat(timespec="seconds"),
            "command": self.command,
        }
        try:
            os.ftruncate(fd, 0)
            os.pwrite(fd, json.dumps(details).encode(), 0)
        except OSError as e:
            if e.errno in (errno.ENOSPC, errno.EDQUOT):
                raise DiskFullError(
                    f"{self.database}: its driver lock {self.path} cannot be written: the "
                    f"disk is full ({e.strerror}). Nothing was written; free some space and "
                    "start again."
                ) from e
            raise StoreError(
                f"{self.database}: its driver lock {self.path} cannot be written "
                f"({e.strerror or e})."
            ) from e

    def _busy(self, holder: dict[str, Any]) -> DriverBusyError:
        pid, host, since = holder.get("pid"), holder.get("host"), holder.get("since")
        who = str(holder.get("command") or "another process")
        if pid is None:
            details, stop = "", "Stop it first"
        else:
            place = "" if host is None else f" on {host}"
            details = f" (pid {pid}{place}, since {since})"
            stop = f"Stop it first (kill {pid}: it ends cleanly on SIGTERM)"
        return DriverBusyError(
            f"{self.database} is already driven by {who}{details}: one program drives a "
            f"robot's database at a time. {stop}, or wait until it ends; reading the "
            "database (ctxmem status, history, check, backup) needs no lock.",
            pid=pid if isinstance(pid, int) else None,
            host=host if isinstance(host, str) else None,
            since=since if isinstance(since, str) else None,
        )

    def release(self) -> None:
        """Give the lock back and remove its file (again: nothing)."""
        fd, self._fd = self._fd, None
        if fd is None:
            return
        with contextlib.suppress(OSError):  # removed while held, so no one takes a stale one
            if _same_file(fd, self.path):
                self.path.unlink()
        os.close(fd)

    def __enter__(self) -> Self:
        return self.acquire()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.release()

    def __repr__(self) -> str:
        state = "held" if self.held else "not held"
        return f"DriverLock({self.database!r}, command={self.command!r}): {state}"
