"""Keeping a reminder and its database in step: record, catch up, rebuild.

A durable reminder is a :class:`~ctxmem.runtime.reminder.GroceryReminder` that holds a
:class:`Journal`: composed in, not subclassed. The reminder owns what its events mean (it
applies them through its own methods, :class:`Replica`); the journal owns when they are
written and read back:

* each call that changes the reminder runs inside one write of the
  :class:`~ctxmem.runtime.log.EventLog`: the events other processes wrote since are
  applied first, then the call, then its event is appended and committed. A call that
  raised commits nothing, and the reminder is rebuilt from the log, so it changed nothing;
* reopening rebuilds the reminder from its parameters, the latest snapshot this code
  saved, and the events after it. Replaying goes through the reminder's own code
  (SUSTAIN is seeded, so replay is exact), and a replayed report that differs from the
  recorded one is refused: a change of code that would change the results is detected,
  not silently adopted.

One code path therefore serves live use, reopening after a reboot or a crash, and several
processes sharing one database.
"""

from __future__ import annotations

import math
import pickle
import sqlite3
import threading
from collections.abc import Callable, Iterable, Mapping
from contextlib import AbstractContextManager
from typing import Any, Protocol, TypeVar

import numpy as np

from ctxmem._validation import must
from ctxmem.exceptions import StoreError, ValidationError
from ctxmem.reasoning.registry import REASONERS
from ctxmem.runtime.dbfile import failure
from ctxmem.runtime.log import SNAPSHOT_EVERY, Event, EventLog, dumps
from ctxmem.sustain import SustainParams

__all__ = [
    "Journal",
    "Replica",
    "diverged",
    "param_from_json",
    "param_to_json",
    "resolve_params",
]

_T = TypeVar("_T")

#: The owner named in messages about the parameters of a database.
_OWNER = "GroceryReminder.open"


# -- the two sides -------------------------------------------------------------------------


class Replica(Protocol):
    """What a :class:`Journal` needs of the reminder it keeps in step with the log."""

    def _replay(self, event: Event, where: str) -> None:
        """Apply one recorded event through the reminder's own code, checking its result."""

    def _rebuilding(self) -> AbstractContextManager[None]:
        """Become the reminder its creation parameters make, before any event, for the
        time of a rebuild (its observers hear nothing of it)."""

    def _memory(self) -> dict[str, Any]:
        """The state a snapshot keeps (what ``_reinit`` resets)."""

    def _load_memory(self, state: dict[str, Any]) -> None:
        """Take the state of a snapshot made by ``_memory``."""


# -- parameters ----------------------------------------------------------------------------


def param_to_json(name: str, value: Any) -> Any:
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
        return [param_to_json(name, v) for v in value]
    raise ValidationError(must(name, _OWNER, "a value that can be stored (JSON)", value))


def param_from_json(name: str, value: Any) -> Any:
    """A stored parameter as the constructor takes it."""
    if name == "sustain_params" and isinstance(value, dict):
        return SustainParams(**value)
    if isinstance(value, list):
        return tuple(value)
    return value


def resolve_params(given: Mapping[str, Any], known: Mapping[str, Any]) -> dict[str, Any]:
    """Every constructor parameter, given or default (``known``), with iterables made tuples."""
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


def diverged(where: str, event: Event, what: str) -> StoreError:
    """The error of a replay that does not reproduce event ``event``."""
    return StoreError(
        f"{where}: replaying event {event.seq} ({event.kind}"
        + ("" if event.day is None else f", day {event.day}")
        + f") {what}. The database was written by code that behaves differently from this "
        "ctxmem; open it with the version that wrote it, or start a new database."
    )


# -- the journal ---------------------------------------------------------------------------


class Journal:
    """Keeps ``replica`` in step with the event log ``log``.

    Made by :meth:`GroceryReminder.open
    <ctxmem.runtime.reminder.GroceryReminder.open>`, which checks the parameters and
    builds the reminder first. Every use is serialised by one lock, so that threads of
    one process (a GUI and a patrol loop) may share a reminder.

    Parameters
    ----------
    replica : Replica
        The reminder.
    log : EventLog
        Its open database.
    params : dict
        The creation parameters the reminder runs with.
    """

    def __init__(self, replica: Replica, log: EventLog, params: dict[str, Any]) -> None:
        self.replica = replica
        self.log = log
        self.params = params
        self.lock = threading.RLock()
        self.seq = 0  # the seq of the last event applied to the replica
        self.snap_seq = 0  # the seq of the snapshot last saved or restored
        self.inside = 0  # > 0 while a call or a replay runs: inner calls are not logged
        self.broken: StoreError | None = None

    @property
    def where(self) -> str:
        """The database, as messages name it."""
        return self.log.where

    def usable(self) -> EventLog:
        """The log, or :class:`StoreError` when it was closed or a replay failed."""
        if self.log.closed:
            raise StoreError(
                f"{self.where}: this reminder was closed; open the database again "
                "with GroceryReminder.open()."
            )
        if self.broken is not None:
            raise self.broken
        return self.log

    # -- reading the log back ---------------------------------------------------------------
    def _apply_new(self, log: EventLog) -> int:
        """Apply the events other processes wrote since ours; returns how many."""
        n = 0
        self.inside += 1
        try:
            for event in log.events(self.seq):
                if event.seq != self.seq + 1:
                    raise StoreError(
                        f"{self.where}: the event log jumps from {self.seq} to "
                        f"{event.seq}; events are missing."
                    )
                self.replica._replay(event, self.where)
                self.seq = event.seq
                n += 1
        except StoreError as e:
            self.broken = e
            raise
        finally:
            self.inside -= 1
        return n

    def catch_up(self) -> int:
        """Apply what other processes wrote since this one's last call; returns how many."""
        with self.lock:
            return self._apply_new(self.usable())

    def catch_up_quietly(self) -> None:
        """:meth:`catch_up`, unless a call or a replay is running or the log is closed."""
        with self.lock:
            if not (self.inside or self.log.closed):
                self._apply_new(self.usable())

    def rebuild(self) -> None:
        """Make the reminder again from its parameters, the latest snapshot this code
        saved, and the events after it."""
        self.inside += 1
        try:
            with self.replica._rebuilding():
                self.seq = 0
                self.snap_seq = 0
                self.broken = None
                self._restore_snapshot()
                self._apply_new(self.log)
        except ValidationError as e:  # a replay raises StoreError only: this is the rebuild
            raise StoreError(
                f"{self.where}: this ctxmem refuses the parameters the database "
                f"was created with ({e})."
            ) from e
        finally:
            self.inside -= 1

    # -- snapshots --------------------------------------------------------------------------
    def _restore_snapshot(self) -> None:
        found = self.log.latest_snapshot()
        if found is None:
            return
        seq, blob = found
        fresh = self.replica._memory()
        try:
            state = pickle.loads(blob)  # written by this user's ctxmem (it signed it)
            if not isinstance(state, dict) or set(state) != set(fresh):
                return
        except Exception:  # a damaged snapshot only costs the full replay
            return
        self.replica._load_memory(state)
        self.seq = self.snap_seq = seq

    def _pickled(self) -> bytes | None:
        try:
            return pickle.dumps(self.replica._memory(), protocol=pickle.HIGHEST_PROTOCOL)
        except Exception:  # something in the state cannot be pickled: replay instead
            return None

    def _save_snapshot(self) -> None:
        """Inside the current write: save the state at ``seq`` and drop older ones."""
        if self.log.save_snapshot(self.seq, self._pickled):
            self.snap_seq = self.seq

    def snapshot_if_due(self) -> None:
        """Save a snapshot now if the last one is :data:`SNAPSHOT_EVERY` events old."""
        if self.log.read_only or self.seq - self.snap_seq < SNAPSHOT_EVERY:
            return
        log = self.log
        try:
            log.begin()
            try:
                if self._apply_new(log) == 0:  # the state is still that of the last event
                    self._save_snapshot()
                log.commit()
            except BaseException:
                log.rollback()
                raise
        except sqlite3.Error:
            pass  # busy or read-only: the snapshot waits for the next write

    # -- writing ----------------------------------------------------------------------------
    def record(
        self,
        kind: str,
        day: int | None,
        call: Callable[[], _T],
        payload: Callable[[_T], dict[str, Any]],
    ) -> _T:
        """Run ``call`` on the reminder and commit it as one event, or change nothing."""
        with self.lock:
            if self.inside:  # called by the reminder's own code, or by a replay
                return call()
            log = self.usable()
            if log.read_only:
                raise StoreError(f"{self.where} was opened read-only: the {kind} was not recorded.")
            try:
                log.begin()
            except sqlite3.Error as e:
                raise failure(self.where, "cannot start a write", e) from e
            try:
                self._apply_new(log)
                self.inside += 1
                try:
                    result = call()
                finally:
                    self.inside -= 1
                seq = self.seq + 1
                try:
                    text = dumps(payload(result))
                except (TypeError, ValueError) as e:
                    raise StoreError(f"{self.where}: the {kind} cannot be recorded ({e}).") from e
                log.append(seq, kind, day, text)
                self.seq = seq
                if seq - self.snap_seq >= SNAPSHOT_EVERY:
                    self._save_snapshot()
                log.commit()
            except BaseException as e:
                log.rollback()
                if self.broken is None:
                    self.rebuild()  # undo whatever the failed call changed
                if isinstance(e, sqlite3.Error):
                    raise failure(self.where, f"the {kind} was not saved", e) from e
                raise
            return result

    def close(self) -> None:
        """Close the database; the reminder can still be read, but no longer changed."""
        with self.lock:
            self.log.close()
