"""What a durable reminder adds: reading and keeping its database.

:class:`DatabaseAccess` is the part of :class:`~ctxmem.runtime.GroceryReminder` that
talks to the database a :class:`~ctxmem.runtime.journal.Journal` keeps: where it is, the
events recorded, the settings kept for good, its integrity check, a whole copy, closing it.
A reminder made without :meth:`~ctxmem.runtime.GroceryReminder.open` has no database: these
raise :class:`~ctxmem.exceptions.StoreError` (``durable`` is false, ``path`` ``None``).
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from types import TracebackType
from typing import Any, Self

from ctxmem._validation import must
from ctxmem.exceptions import StoreError, ValidationError
from ctxmem.runtime.backup import Backup, copy_log
from ctxmem.runtime.journal import Journal
from ctxmem.runtime.log import KINDS, Event

__all__ = ["DatabaseAccess"]


class DatabaseAccess:
    """The database of a durable reminder (a base of :class:`~ctxmem.runtime.GroceryReminder`)."""

    _journal: Journal | None
    _params: dict[str, Any]

    @property
    def durable(self) -> bool:
        """Whether a database keeps this reminder (it was made by :meth:`open`)."""
        return self._journal is not None

    @property
    def path(self) -> str | None:
        """The database, as given to :meth:`open` (or ``":memory:"``); ``None`` if not durable."""
        return None if self._journal is None else self._journal.where

    @property
    def params(self) -> dict[str, Any]:
        """The creation parameters the reminder runs with (a durable one's: as stored)."""
        return dict(self._params)

    @property
    def last_seq(self) -> int:
        """The ``seq`` of the last recorded event applied to this reminder (0 before any)."""
        return 0 if self._journal is None else self._journal.seq

    def refresh(self) -> int:
        """Apply the events other processes wrote since this one's last call.

        Returns
        -------
        int
            How many events were applied (always 0 for a reminder that is not durable).
        """
        return 0 if self._journal is None else self._journal.catch_up()

    def history(
        self, kind: str | Iterable[str] | None = None, day: int | None = None
    ) -> tuple[Event, ...]:
        """The recorded events in order, optionally only those of ``kind`` or of ``day``.

        Parameters
        ----------
        kind : str or iterable of str, optional
            One or several of :data:`~ctxmem.runtime.log.KINDS`.
        day : int, optional
            Only the events of this logical day (``observe``, ``end_day``).

        Raises
        ------
        StoreError
            The reminder is not durable, or its database was closed.
        """
        owner = "GroceryReminder.history"
        kinds: tuple[str, ...] | None = None
        if kind is not None:
            kinds = (kind,) if isinstance(kind, str) else tuple(kind)
            for k in kinds:
                if k not in KINDS:
                    raise ValidationError(must("kind", owner, f"one of {KINDS}", k))
        if day is not None and (isinstance(day, bool) or not isinstance(day, int)):
            raise ValidationError(must("day", owner, "an integer", day))
        journal = self._durable(owner)
        with journal.lock:
            log = journal.usable()
            journal.catch_up()
            return tuple(log.events(0, kinds, day))

    def setting(self, key: str) -> Any:
        """The value recorded under ``key`` by :meth:`record_setting`, or ``None``."""
        owner = "GroceryReminder.setting"
        journal = self._durable(owner)
        with journal.lock:
            return journal.usable().setting(key, owner)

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
            Another value is stored under ``key``, the database is read-only,
            or the reminder is not durable.
        ValidationError
            ``key`` is malformed or ``value`` cannot be written as JSON.
        """
        owner = "GroceryReminder.record_setting"
        journal = self._durable(owner)
        with journal.lock:
            return journal.usable().record_setting(key, value, owner)

    def integrity_check(self) -> tuple[str, ...]:
        """Run SQLite's ``PRAGMA integrity_check``: the problems found, ``()`` when sound."""
        journal = self._durable("GroceryReminder.integrity_check")
        with journal.lock:
            return journal.usable().integrity_check()

    def backup(self, path: str | os.PathLike[str], *, overwrite: bool = False) -> Backup:
        """Copy the database whole to ``path``, safe while other processes write to it
        (:func:`~ctxmem.runtime.backup.copy_log`; ``ctxmem backup`` on the command line)."""
        journal = self._durable("GroceryReminder.backup")
        with journal.lock:
            return copy_log(journal.usable(), path, overwrite=overwrite)

    def close(self) -> None:
        """Close the database; the reminder can still be read, but no longer changed.

        A reminder that is not durable has nothing to close.
        """
        if self._journal is not None:
            self._journal.close()

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def _durable(self, owner: str) -> Journal:
        if self._journal is None:
            raise StoreError(
                f"{owner}: this reminder keeps no database; make a durable one with "
                "GroceryReminder.open(path)."
            )
        return self._journal
