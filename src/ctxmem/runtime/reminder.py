"""The runtime: one object that does what the paper's Fig. 1 draws.

:class:`GroceryReminder` is what a robot integrator holds. Teach it each
context from a few views, let it learn, then feed it what the robot sees on
patrol; at the end of every day it processes its short-term memory when due,
checks the storage contexts for spares and updates the grocery list.

Made with :meth:`GroceryReminder.open`, it keeps its memory in a SQLite
database: a :class:`~ctxmem.runtime.journal.Journal` composed into it commits
every call that changes it before the call returns, and rebuilds it from the
log after a restart or a crash.

Days and shopping
-----------------
A day number is the robot's logical clock within one shopping period. The
first day used after construction or after :meth:`GroceryReminder.reset`
starts the period (the first tumbling window ends ``stcm_days - 1`` days
later); from then on days never go back. ``reset()`` after shopping starts a
new period, so the next week may count from day 1 again, as the paper's weeks
do, or simply go on with the robot's ever-increasing day count: both give the
same windows.

Examples
--------
>>> from ctxmem.encoding import Detection as D
>>> r = GroceryReminder(storage=())
>>> for _ in range(3):
...     r.teach("kitchen", [D("milk"), D("apple")])
...     r.teach("office", [D("book")])
>>> r.learn_contexts()
>>> r.observe([D("apple")], "kitchen", day=1)
>>> r.end_day(1) is None
True
>>> r.observe([D("apple")], "kitchen", day=2)  # milk missed twice: gone; the office unseen
>>> r.end_day(2).missing
('milk',)
>>> r.compare(["bread"])
('milk',)
>>> r.reset()  # after shopping: the next week starts at day 1 again
>>> r.observe([D("apple"), D("milk")], "kitchen", day=1)
"""

from __future__ import annotations

import contextlib
import inspect
import os
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from typing import Any, Self

import numpy as np

from ctxmem._render import html_table, text
from ctxmem._validation import (
    check_bool,
    check_in,
    check_int,
    check_number,
    describe,
    must,
)
from ctxmem.encoding import (
    ENCODING_MODES,
    Detection,
    Encoder,
    EncodingMode,
    Vocabulary,
)
from ctxmem.exceptions import (
    EmptyMemoryError,
    NotFittedError,
    StoreError,
    ValidationError,
)
from ctxmem.ltcm import DEFAULT_STORAGE, LongTermMemory
from ctxmem.predict import MissingReport, Reasoner, unchecked_text
from ctxmem.reasoning.registry import REASONERS, make_reasoner
from ctxmem.runtime.database import DatabaseAccess
from ctxmem.runtime.grocery import GroceryList, ListComparison
from ctxmem.runtime.journal import (
    Journal,
    diverged,
    param_from_json,
    param_to_json,
    resolve_params,
)
from ctxmem.runtime.log import (
    Event,
    EventLog,
    day_of,
    detections_from_json,
    detections_to_json,
    dumps,
    materialized,
    path_text,
)
from ctxmem.runtime.places import PlaceEditing, warn_if_indistinguishable
from ctxmem.stcm import WINDOW_KINDS, Observation, ShortTermMemory, WindowKind
from ctxmem.sustain import SustainParams

__all__ = ["MAX_EPOCHS", "GroceryReminder", "Look"]

#: Called with a storage context's name; returns what the robot detects there.
Look = Callable[[str], Sequence[Detection]]

#: The most SUSTAIN epochs a reminder accepts (each is one pass over the taught views).
MAX_EPOCHS = 10_000


class _Returned:
    """How an error message shows what ``look(context)`` returned."""

    def __init__(self, value: object, context: str) -> None:
        self.value, self.context = value, context

    def __repr__(self) -> str:
        return f"{describe(self.value)} from look({self.context!r})"


class GroceryReminder(PlaceEditing, DatabaseAccess):
    """The contextual memory of one household, from teaching to the grocery list.

    Parameters
    ----------
    stcm_days : int, default 2
        Days the short-term memory holds; with a tumbling window it is
        processed once ``stcm_days`` days have passed since the last
        processing (the paper: every 2 days).
    window : {"tumbling", "sliding"}, default "tumbling"
    reasoner : str or Reasoner, default "probabilistic"
        The missing-item reasoner, by name (see :data:`ctxmem.reasoning.REASONERS`)
        or an object following :class:`~ctxmem.predict.Reasoner`. The default
        keeps a belief per item over the days, so a place the robot could not
        see is no evidence of absence; ``"product"`` is the paper's rule.
    storage : iterable of str, default ("storage_space",)
        Contexts that are not patrolled and are checked for spares; ``()`` for
        a household without storage, a single string for one context.
    encoding : {"presence", "count", "confidence"}, default "presence"
    sustain_params : SustainParams, optional
    epochs : int, default 10
        SUSTAIN epochs over the taught views (1 to :data:`MAX_EPOCHS`).
    seed : int, default 0
        Seeds SUSTAIN's presentation order.
    min_confidence : float, default 0.0
        Detections below it are ignored.
    check_within : int or None, default None
        How recently (in days, the report's day included) the robot must have
        checked an item for a report to call it missing: seen it, or looked at
        a place the long-term memory expects it in. An item the reasoner would
        report that was not checked so recently is ``unchecked`` instead, unless
        its last check found it gone (see :attr:`MissingReport.unchecked`).
        ``None``: the short-term memory's window (``stcm_days``); ``0``: never
        unchecked (every reported item is to buy or to fetch, as the paper's
        system has it).

    Raises
    ------
    ValidationError
        An argument is of the wrong type or out of range.

    Notes
    -----
    Teaching after :meth:`learn_contexts` is never ignored: the next
    :meth:`observe` or :meth:`end_day` learns again first (same seed, so the
    same model as if everything had been taught before the first learning).
    Like any learning, it binds the reasoner afresh.

    A call that raises changes nothing: arguments are checked before any
    state changes, and :meth:`end_day` undoes its work if ``look`` fails.

    A reminder made by :meth:`open` is *durable*: each call that changes its
    state (``teach``, ``learn_contexts``, ``observe``, ``end_day``, ``reset``,
    ``compare``) is committed to its database before it returns, and a call
    that raised commits nothing and changes nothing. Only these methods are
    recorded: changing its parts directly (``r.grocery_list.reset()``) is not,
    and is lost at the next reopening. Attributes read directly (``r.stcm``)
    show the state as of this process's last call; :meth:`refresh` applies
    what other processes wrote since (``report`` and :meth:`history` do so
    themselves).
    """

    def __init__(
        self,
        *,
        stcm_days: int = 2,
        window: WindowKind = "tumbling",
        reasoner: str | Reasoner = "probabilistic",
        storage: Iterable[str] = DEFAULT_STORAGE,
        encoding: EncodingMode = "presence",
        sustain_params: SustainParams | None = None,
        epochs: int = 10,
        seed: int = 0,
        min_confidence: float = 0.0,
        check_within: int | None = None,
    ) -> None:
        owner = "GroceryReminder"
        check_int(stcm_days, "stcm_days", owner, low=1)
        check_in(window, "window", owner, WINDOW_KINDS)
        if isinstance(reasoner, str):
            check_in(reasoner, "reasoner", owner, sorted(REASONERS))
        elif not isinstance(reasoner, Reasoner):
            raise ValidationError(
                must("reasoner", owner, f"one of {sorted(REASONERS)} or a Reasoner", reasoner)
            )
        storage_names = self._checked_storage(storage)
        check_in(encoding, "encoding", owner, ENCODING_MODES)
        if sustain_params is not None and not isinstance(sustain_params, SustainParams):
            raise ValidationError(
                must("sustain_params", owner, "a SustainParams or None", sustain_params)
            )
        check_int(epochs, "epochs", owner, low=1, high=MAX_EPOCHS)
        check_int(seed, "seed", owner, low=0)
        check_number(min_confidence, "min_confidence", owner, low=0.0, high=1.0)
        if check_within is not None:
            check_int(check_within, "check_within", owner, low=0)

        self.vocabulary = Vocabulary()
        self.encoder = Encoder(self.vocabulary, encoding, min_confidence)
        self.stcm = ShortTermMemory(stcm_days, window)
        self.ltcm = LongTermMemory(self.vocabulary, sustain_params, epochs, seed, storage_names)
        self.reasoner: Reasoner = make_reasoner(reasoner)
        self.grocery_list = GroceryList()
        self._last_day: int | None = None  # the last day closed by end_day in this period
        self._period_open = False  # a day was used since construction or the last reset
        self._stale = False  # taught since the last learning: learn again before use
        self._observers: list[Callable[[Observation], None]] = []
        #: Counts learnings and resets: beliefs derived elsewhere are stale when it changes.
        self.generation_ = 0
        # This shopping period's checks: the last day each item was seen, and the last day
        # it was seen or a place expecting it was viewed (see check_within).
        self._seen: dict[str, int] = {}
        self._checked: dict[str, int] = {}
        self._expected: tuple[int, dict[str, tuple[str, ...]]] | None = None
        self._params: dict[str, Any] = {
            "stcm_days": stcm_days,
            "window": window,
            "reasoner": reasoner,
            "storage": storage_names,
            "encoding": encoding,
            "sustain_params": sustain_params,
            "epochs": epochs,
            "seed": seed,
            "min_confidence": min_confidence,
            "check_within": check_within,
        }
        self._journal: Journal | None = None  # set by open(): the database that keeps it

    @staticmethod
    def _checked_storage(storage: Any) -> tuple[str, ...]:
        owner = "GroceryReminder"
        wanted = "an iterable of context names (pass () for a household without storage)"
        if isinstance(storage, str):
            storage = (storage,)
        if not isinstance(storage, Iterable) or isinstance(storage, bytes):
            raise ValidationError(must("storage", owner, wanted, storage))
        names = tuple(storage)
        for name in names:
            if not isinstance(name, str) or not name.strip():
                raise ValidationError(
                    must("storage", owner, "made of non-empty context names", name)
                )
        return names

    @classmethod
    def open(
        cls,
        path: str | os.PathLike[str],
        *,
        busy_timeout: float = 30.0,
        read_only: bool = False,
        **params: Any,
    ) -> Self:
        """A durable reminder, bound to the SQLite database ``path``, which records every change.

        The database is created if absent (an empty file counts as absent;
        ``":memory:"`` keeps it in memory); reopening it rebuilds the reminder
        from what it recorded. Close it with :meth:`close` or use it as a
        context manager. See ``docs/store.md``.

        Parameters
        ----------
        path : str or os.PathLike
            The database file, or ``":memory:"``.
        busy_timeout : float, default 30.0
            Seconds a call waits for another process's write to finish.
        read_only : bool, default False
            Open an existing database through a read-only connection: nothing
            is created, migrated or snapshotted, and a recorded call raises
            :class:`~ctxmem.exceptions.StoreError` (what ``ctxmem status`` uses).
        **params
            This class's parameters. A new database stores them; reopening
            one with no parameters uses the stored ones, and with a parameter
            that differs from the stored value is an error. The reasoner must
            be given by its registered name.

        Raises
        ------
        StoreError
            The file is not a ctxmem database, is corrupt or from a newer
            ctxmem; a parameter differs from the stored one; replaying the log
            does not reproduce a recorded result.
        ValidationError
            A parameter is malformed or cannot be stored (a reasoner object).

        Examples
        --------
        >>> from ctxmem.encoding import Detection as D
        >>> r = GroceryReminder.open(":memory:", storage=())
        >>> for _ in range(3):
        ...     r.teach("kitchen", [D("milk"), D("apple")])
        >>> r.learn_contexts()
        >>> r.observe([D("apple")], "kitchen", day=1)
        >>> r.end_day(1) is None
        True
        >>> r.observe([D("apple")], "kitchen", day=2)
        >>> r.end_day(2).missing
        ('milk',)
        >>> [e.kind for e in r.history()][-3:]
        ['end_day', 'observe', 'end_day']
        >>> r.close()
        """
        where = path_text(path)
        timeout = check_number(busy_timeout, "busy_timeout", _OPEN, low=0.0)
        known = _parameters()
        given = resolve_params(params, known)
        reminder = cls(**given)  # builds (and so validates) the reminder before a file is touched
        given_json = {name: param_to_json(name, value) for name, value in given.items()}
        log = EventLog(where, given_json, busy_timeout=timeout, read_only=read_only)
        try:
            stored = log.params_json
            for name in params:
                want = stored.get(name, param_to_json(name, _ADDED.get(name, known[name])))
                if given_json[name] != want:
                    raise StoreError(
                        f"{where} was created with {name}={want!r}; it was opened with "
                        f"{name}={given_json[name]!r}. Open it without {name!r} to use the "
                        "stored value, or choose another file."
                    )
            reminder._params = {
                name: param_from_json(name, stored[name])
                if name in stored
                else (value if name in params else _ADDED.get(name, value))
                for name, value in given.items()
            }
            journal = Journal(reminder, log, reminder._params)
            reminder._journal = journal
            journal.rebuild()
            journal.snapshot_if_due()
        except BaseException:
            log.close()
            raise
        return reminder

    # -- teaching ------------------------------------------------------------------------
    def teach(
        self,
        context: str,
        detections: Sequence[Detection],
        *,
        allow_empty: bool = False,
        new_context: bool = False,
    ) -> None:
        """Teach one view of ``context``; new object categories join the vocabulary.

        Place names are matched as item names are (see
        :func:`~ctxmem.encoding.normalize_name`): ``"Kitchen "`` teaches the
        taught ``"kitchen"``, and a new place keeps the spelling it is first
        taught with, trimmed. After :meth:`learn_contexts`, the next
        :meth:`observe` or :meth:`end_day` learns again, so what is taught now is
        used from then on.

        Parameters
        ----------
        context : str
            The place the view shows.
        detections : sequence of Detection
            What perception saw there.
        allow_empty : bool, default False
            Teach a view with no object (none at ``min_confidence`` or above).
            Refused by default: a camera pointed at a wall would teach the place
            as one where nothing is.
        new_context : bool, default False
            Teach a new place even if its name is a near duplicate of a known one
            (see :func:`~ctxmem.encoding.near_duplicates`); by default that is
            refused with the name it is probably a slip for.

        Raises
        ------
        ValidationError
            ``context`` is blank or a near duplicate of a known place; the view
            holds no object and ``allow_empty`` is false; a detection is malformed.
        """
        owner = "GroceryReminder.teach"
        check_bool(allow_empty, "allow_empty", owner)
        check_bool(new_context, "new_context", owner)
        if self._journal is None:
            self._teach(context, detections, allow_empty, new_context)
            return
        dets = materialized(detections)
        self._journal.record(
            "teach",
            None,
            lambda: self._teach(context, dets, allow_empty, new_context),
            lambda name: {"context": name, "detections": detections_to_json(dets)},
        )

    def _teach(
        self,
        context: str,
        detections: Sequence[Detection],
        allow_empty: bool,
        new_context: bool,
        *,
        exact: bool = False,
    ) -> str:
        """Teach; returns the name the view was taught under. A replay (``exact``) uses
        the recorded name and view as they are, as they were accepted when recorded."""
        owner = "GroceryReminder.teach"
        if not isinstance(context, str) or not context.strip():
            raise ValidationError(must("context", owner, "a non-empty string", context))
        name = context if exact else self._place_name(context, new_context, owner)
        kept = self.encoder._checked(detections, True, "detections", owner)
        if not kept and not allow_empty:
            least = f" at min_confidence={self.encoder.min_confidence:g} or above" * bool(
                self.encoder.min_confidence
            )
            raise ValidationError(
                must(
                    "detections",
                    owner,
                    f"at least one detection{least} (a view with no object would teach "
                    f"{name!r} as a place where nothing is: take the view again, or pass "
                    "allow_empty=True to teach an empty view on purpose)",
                    detections,
                )
            )
        # _encode() checks every detection before growing the vocabulary, and ltcm.teach
        # accepts any LV no wider than the vocabulary: nothing can fail half-way.
        self.ltcm.teach(name, self.encoder._encode(detections, True, False, "detections", owner))
        if self.ltcm.is_learned():
            self._stale = True
        return name

    def learn_contexts(self) -> None:
        """Learn the taught contexts (SUSTAIN) and hand the result to the reasoner.

        Raises
        ------
        EmptyMemoryError
            Nothing was taught, no taught view holds an object, or every taught
            context is a storage context (there is nothing to patrol). Nothing
            is learned then: a previous learning stays as it was.

        Warns
        -----
        IndistinguishablePlacesWarning
            Two places were taught with identical views (a storage shelf taught
            exactly like the kitchen): SUSTAIN cannot tell them apart, and at each
            such view of each epoch it recruits one more cluster, 30 instead of 1
            for three views of each at the default 10 epochs. The list is made as
            usual; learning and each report take longer.
        """
        if self._journal is None:
            self._learn()
        else:
            self._journal.record("learn", None, self._learn, lambda _: {})
        warn_if_indistinguishable(self.ltcm, stacklevel=2)

    def _learn(self) -> None:
        owner = "GroceryReminder.learn_contexts"
        if not self.ltcm.contexts:
            raise EmptyMemoryError(f"{owner}: no context was taught; call teach() first.")
        if not self.ltcm.patrolled_contexts:
            raise EmptyMemoryError(
                f"{owner}: every taught context ({', '.join(self.ltcm.contexts)}) is a storage "
                "context, which the robot does not patrol; teach at least one patrolled context."
            )
        if len(self.vocabulary) == 0:
            raise EmptyMemoryError(
                f"{owner}: no taught view holds an object; teach views with detections first."
            )
        learned = self.ltcm.learned_state()
        reasoner = self._reasoner_state()
        try:
            self.ltcm.learn()
            self.reasoner.bind(self.ltcm)
        except BaseException:
            self.ltcm.restore_learned(learned)
            self._restore_reasoner(reasoner)
            raise
        self._stale = False
        self.generation_ += 1

    @property
    def contexts(self) -> tuple[str, ...]:
        """Every taught context."""
        return self.ltcm.contexts

    @property
    def patrolled_contexts(self) -> tuple[str, ...]:
        """The taught contexts the robot patrols."""
        return self.ltcm.patrolled_contexts

    @property
    def storage_contexts(self) -> tuple[str, ...]:
        """The taught storage contexts, checked only at report time."""
        return self.ltcm.storage_contexts

    # -- patrol ----------------------------------------------------------------------------
    def observe(self, detections: Sequence[Detection], context: str, day: int) -> None:
        """Store one patrol view of ``context`` on logical ``day``.

        Labels the household was never taught are ignored. Item names are
        matched case- and space-insensitively (see
        :func:`~ctxmem.encoding.normalize_name`).

        Raises
        ------
        NotFittedError
            Before :meth:`learn_contexts`.
        UnknownContextError
            ``context`` was never taught.
        ValidationError
            ``context`` is a storage context (storage is looked at through
            :meth:`end_day`'s ``look``); ``day`` is not after the last day closed
            by :meth:`end_day`, or earlier than the last observation; a detection
            is malformed.
        """
        if self._journal is None:
            return self._observe(detections, context, day)
        dets = materialized(detections)
        return self._journal.record(
            "observe",
            day_of(day),
            lambda: self._observe(dets, context, day),
            lambda _: {"context": context, "detections": detections_to_json(dets)},
        )

    def _observe(self, detections: Sequence[Detection], context: str, day: int) -> None:
        owner = "GroceryReminder.observe"
        self._require_learned(owner)
        context = self._context_of(context, owner)
        if context in self.storage_contexts:
            raise ValidationError(
                must(
                    "context",
                    owner,
                    f"a patrolled context ({', '.join(self.patrolled_contexts)}); storage "
                    "contexts are checked through end_day(day, look=...)",
                    context,
                )
            )
        day = check_int(day, "day", owner, low=0)
        self._check_day(day, owner)
        obs = Observation(
            self.encoder._encode(detections, False, True, "detections", owner), context, day
        )
        # Everything is checked: from here on the view is stored.
        self._learn_if_stale()
        self.reasoner.observe(obs)
        self._open_period(day)
        self.stcm.add(obs)
        self._count_check(obs)
        for callback in self._observers:
            callback(obs)

    def add_observer(self, callback: Callable[[Observation], None]) -> None:
        """Call ``callback(observation)`` after every stored patrol view (e.g. a GUI, a policy).

        Callbacks run once the view is stored: an error a callback raises reaches
        the caller of :meth:`observe`, but the view stays stored.
        """
        if not callable(callback):
            raise ValidationError(
                must("callback", "GroceryReminder.add_observer", "callable", callback)
            )
        self._observers.append(callback)

    def remove_observer(self, callback: Callable[[Observation], None]) -> None:
        """Stop calling ``callback``; unknown callbacks are ignored."""
        if callback in self._observers:
            self._observers.remove(callback)

    def end_day(self, day: int, look: Look | None = None) -> MissingReport | None:
        """Close ``day``; process the short-term memory if it is due.

        Parameters
        ----------
        day : int
        look : callable, optional
            ``look(context) -> detections`` visits a storage context; it is
            called for each storage context when a report has items, and the
            reported items it sees are marked "in storage".

        Returns
        -------
        MissingReport or None
            The report when the memory was processed, else ``None``.

        Raises
        ------
        ValidationError
            ``day`` is not after the last closed day or is before the last
            observation; ``look`` is not callable or returned something other
            than a sequence of detections. The day stays open then, so
            ``end_day(day, look)`` may be called again, as after any error
            ``look`` itself raises.

            A durable reminder records what each storage visit detected, so that
            replaying its log never calls the robot.
        """
        if self._journal is None:
            return self._end_day(day, look)
        looks: dict[str, list[dict[str, Any]]] | None = None if look is None else {}
        recording: Look | None = look
        if look is not None and callable(look):

            def recording(context: str) -> Sequence[Detection]:
                seen = materialized(look(context))
                if looks is not None and isinstance(seen, list):
                    looks[context] = detections_to_json(
                        [d for d in seen if isinstance(d, Detection)]
                    )
                return seen  # type: ignore[no-any-return]

        return self._journal.record(
            "end_day",
            day_of(day),
            lambda: self._end_day(day, recording),
            lambda report: {
                "looks": looks,
                "report": None if report is None else report.to_dict(),
            },
        )

    def _end_day(self, day: int, look: Look | None) -> MissingReport | None:
        owner = "GroceryReminder.end_day"
        self._require_learned(owner)
        day = check_int(day, "day", owner, low=0)
        if self._last_day is not None and day <= self._last_day:
            raise ValidationError(must("day", owner, f"after day {self._last_day}", day))
        last_seen = self.stcm.observations[-1].day if self.stcm.observations else None
        if last_seen is not None and day < last_seen:
            raise ValidationError(
                must("day", owner, f"at least the last observed day {last_seen}", day)
            )
        if look is not None and not callable(look):
            raise ValidationError(must("look", owner, "callable or None", look))
        if look is None or not self.storage_contexts or not self._due(day):
            return self._close(day, None)  # nothing left that can fail on the user's input
        saved = self._state()
        try:
            return self._close(day, look)
        except BaseException:
            self._restore(saved)  # a failed look (or anything else) closes nothing
            raise

    def _close(self, day: int, look: Look | None) -> MissingReport | None:
        self._learn_if_stale()
        self._open_period(day)
        self.reasoner.end_day(day)
        if not self.stcm.due(day):
            self._last_day = day
            return None
        report = self._with_unchecked(self.reasoner.report(self.stcm, day), day)
        if look is not None and any(not i.unchecked for i in report.items):
            report = self._check_storage(report, look)
        self._last_day = day
        self.grocery_list.update(report)
        self.stcm.flush(day)
        return report

    def _check_storage(self, report: MissingReport, look: Look) -> MissingReport:
        owner = "GroceryReminder.end_day"
        views = {}
        for context in self.storage_contexts:
            seen = look(context)
            try:
                lv = self.encoder._encode(seen, False, True, "look", owner)
            except ValidationError as e:
                raise ValidationError(
                    must(
                        "look",
                        owner,
                        "a callable returning a sequence of Detection objects (non-blank "
                        "labels, confidences in [0, 1]) for each storage context",
                        _Returned(seen, context),
                    )
                ) from e
            views[context] = self.encoder.pad(lv)
        found = self.reasoner.spares(views, [i.name for i in report.items if not i.unchecked])
        return report.with_storage(found)

    @property
    def last_closed_day(self) -> int | None:
        """The last day :meth:`end_day` closed in this shopping period.

        ``None`` before any, and after :meth:`reset`; the next day closed or
        observed must come after it.
        """
        return self._last_day

    # -- the list --------------------------------------------------------------------------
    @property
    def report(self) -> MissingReport | None:
        """The latest report since the last reset.

        A durable reminder applies the events other processes wrote first (unless closed).
        """
        if self._journal is not None:
            self._journal.catch_up_quietly()
        return self.grocery_list.report

    def compare(self, user_list: Iterable[str]) -> ListComparison:
        """What the robot believes is to buy that ``user_list`` lacks.

        Names match case- and space-insensitively; the answer keeps the taught spelling.
        It is a tuple of those names that prints (and shows in a notebook) as a table of
        both lists (:class:`~ctxmem.runtime.grocery.ListComparison`).
        A durable reminder records the user's list.
        """
        if self._journal is None:
            return self._compare(user_list)
        names = materialized(user_list)
        return self._journal.record(
            "user_list",
            None,
            lambda: self._compare(names),
            lambda result: {"user_list": list(names), "result": list(result)},
        )

    def _compare(self, user_list: Iterable[str]) -> ListComparison:
        return self.grocery_list.compare(user_list)

    def reset(self) -> None:
        """After shopping: empty the list, the short-term memory and the reasoner's beliefs.

        It also starts a new shopping period: the next day may be any day number
        (day 1 again, or the next day of the robot's own count), and the first
        tumbling window ends ``stcm_days - 1`` days after it. The list's history
        is kept.
        """
        if self._journal is None:
            return self._reset()
        return self._journal.record("reset", None, self._reset, lambda _: {})

    def _reset(self) -> None:
        self.reasoner.reset()
        self.grocery_list.reset()
        self.stcm.clear()
        self._seen, self._checked = {}, {}
        self._last_day = None
        self._period_open = False
        self.generation_ += 1

    # -- helpers -----------------------------------------------------------------------------
    def _require_learned(self, caller: str) -> None:
        if not self.ltcm.is_learned():
            raise NotFittedError(f"{caller}: learn_contexts() must run first.")

    def _count_check(self, obs: Observation) -> None:
        """What ``obs`` checked: the items it saw, and those its place is expected to hold."""
        if self._expected is None or self._expected[0] != self.generation_:
            expected = {c: self.ltcm.items_of(c) for c in self.ltcm.patrolled_contexts}
            self._expected = (self.generation_, expected)
        labels = self.vocabulary.labels
        seen = [labels[j] for j in np.flatnonzero(obs.lv[: len(labels)] > 0)]
        for item in (*self._expected[1].get(obs.context, ()), *seen):
            self._checked[item] = obs.day
        for item in seen:
            self._seen[item] = obs.day

    def _with_unchecked(self, report: MissingReport, day: int) -> MissingReport:
        """``report`` with the items not checked within ``check_within`` days marked unchecked,
        unless their last check found them gone."""
        within = self._params["check_within"]
        if within is None:
            within = self.stcm.days
        if not within or not report.items:
            return report
        stale: dict[str, int | None] = {}
        for item in report.items:
            checked = self._checked.get(item.name)
            found_gone = checked is not None and self._seen.get(item.name, -1) < checked
            if (checked is None or checked <= day - within) and not found_gone:
                stale[item.name] = checked
        return report.with_unchecked(stale) if stale else report

    def _learn_if_stale(self) -> None:
        if self._stale:
            # Not recorded on its own: the observe or end_day that needs it is, and its
            # replay learns again the same way.
            self._learn()

    def _due(self, day: int) -> bool:
        """Whether the memory will be processed at the end of ``day`` (no state change)."""
        if self._period_open or self.stcm.window == "sliding":
            return self.stcm.due(day)
        return self.stcm.days <= 1  # the period would open on ``day`` itself

    def _open_period(self, day: int) -> None:
        """The first day used since construction or reset starts the windows' count."""
        if not self._period_open:
            self.stcm.clear(start_day=day)
            self._period_open = True

    def _check_day(self, day: int, caller: str) -> None:
        if self._last_day is not None and day <= self._last_day:
            raise ValidationError(
                must("day", caller, f"after day {self._last_day}, which end_day() closed", day)
            )
        if self.stcm.observations and day < self.stcm.observations[-1].day:
            last = self.stcm.observations[-1].day
            raise ValidationError(must("day", caller, f"day {last} or later (the last view)", day))

    def _state(self) -> tuple[Any, ...]:
        """What :meth:`end_day` may change before its last step that can fail (``look``).

        The list, the memory's views and the closed day change only after it; the
        memory's start day changes only when the period opens, with no view held.
        """
        return (
            self._reasoner_state(),
            self.ltcm.learned_state(),
            self.stcm.start_day,
            self._period_open,
            self._stale,
            self.generation_,
        )

    def _restore(self, state: tuple[Any, ...]) -> None:
        reasoner, learned, start, self._period_open, self._stale, self.generation_ = state
        self._restore_reasoner(reasoner)
        self.ltcm.restore_learned(learned)
        self.stcm.start_day = start

    def __repr__(self) -> str:
        """Where it is kept, its reasoner, its places and its list, on a few lines."""
        if self._journal is None:
            head = f"{type(self).__name__}()"
        else:
            state = "closed" if self._journal.log.closed else f"{self._journal.seq} events"
            head = f"{type(self).__name__}.open({self._journal.where!r}): {state}"
        rows = self._summary()
        width = max(len(k) for k, _ in rows)
        return "\n".join([head, *(f"  {k.ljust(width)}  {v}" for k, v in rows)])

    def _repr_html_(self) -> str:
        """The same summary as an HTML table, for Jupyter (every name escaped)."""
        where = "in memory" if self._journal is None else self._journal.where
        return html_table(["", ""], self._summary(), caption=f"{type(self).__name__} · {where}")

    def _summary(self) -> list[tuple[str, str]]:
        """What :meth:`__repr__` shows: (what, value) pairs."""
        report = self.grocery_list.report
        learned = "learned" if self.ltcm.is_learned() else "not learned yet"
        rows = [
            ("reasoner", f"{self.reasoner.name} ({learned})"),
            ("patrolled", text(self.patrolled_contexts)),
            ("storage", text(self.storage_contexts or self.ltcm.storage)),
            ("items", f"{len(self.vocabulary)} taught"),
            ("last closed day", text(self._last_day)),
        ]
        if report is None:
            return [*rows, ("list", "no report since the last shopping")]
        rows += [
            (f"to buy (day {report.day})", text(report.missing)),
            ("in storage", text(report.in_storage)),
        ]
        if report.unchecked:
            since = {i.name: i.last_checked for i in report.items if i.unchecked}
            shown = [f"{name} ({unchecked_text(day)})" for name, day in since.items()]
            rows.append(("not checked recently", text(shown)))
        return rows

    # -- what the journal calls (see ctxmem.runtime.journal.Replica) ---------------------------
    @contextlib.contextmanager
    def _rebuilding(self) -> Iterator[None]:
        """Become the reminder the creation parameters make, keeping the database; the
        observers (a user's callbacks are no state) hear nothing until the rebuild ends."""
        journal, observers, params = self._journal, self._observers, self._params
        GroceryReminder.__init__(self, **params)
        self._journal, self._params = journal, params
        try:
            yield
        finally:
            self._observers = observers

    def _memory(self) -> dict[str, Any]:
        return {k: v for k, v in vars(self).items() if k not in _NOT_MEMORY}

    def _load_memory(self, state: dict[str, Any]) -> None:
        vars(self).update(state)

    def _replay(self, event: Event, where: str) -> None:
        """Apply one recorded call through this class's own code, and check its result
        against the recorded one."""
        p = event.payload
        try:
            if event.kind == "teach":
                dets = detections_from_json(p["detections"])
                self._teach(p["context"], dets, True, True, exact=True)
            elif event.kind == "forget_context":
                self._forget_context(p["context"])
            elif event.kind == "rename_context":
                self._rename_context(p["old"], p["new"])
            elif event.kind == "drop_view":
                self._drop_view(p["context"], p["index"])
            elif event.kind == "learn":
                self._learn()
            elif event.kind == "observe":
                self._observe(
                    detections_from_json(p["detections"]), p["context"], _event_day(event, where)
                )
            elif event.kind == "end_day":
                looks = p["looks"]
                look = None if looks is None else _replay_look(looks, event, where)
                report = self._end_day(_event_day(event, where), look)
                got = None if report is None else report.to_dict()
                if dumps(got) != dumps(p["report"]):
                    raise diverged(where, event, "gave another report than the recorded one")
            elif event.kind == "reset":
                self._reset()
            elif event.kind == "user_list":
                result = self._compare(p["user_list"])
                if list(result) != list(p["result"]):
                    raise diverged(where, event, "compared the user's list differently")
            else:
                raise diverged(where, event, f"has the unknown kind {event.kind!r}")
        except StoreError:
            raise
        except Exception as e:
            raise diverged(where, event, f"raised {type(e).__name__}: {e}") from e


#: Parameters added after databases were first written, with the value that keeps what an
#: older database recorded: one that does not store the parameter runs with this value.
_ADDED: dict[str, Any] = {"check_within": 0}

#: Who an error of :meth:`GroceryReminder.open` names.
_OPEN = "GroceryReminder.open"

#: Attributes that are not the reminder's memory: a snapshot leaves them out.
_NOT_MEMORY = frozenset({"_journal", "_observers", "_params"})


def _parameters() -> dict[str, Any]:
    """The keyword parameters of :class:`GroceryReminder` and their defaults."""
    sig = inspect.signature(GroceryReminder.__init__)
    return {
        name: p.default
        for name, p in sig.parameters.items()
        if name != "self"
        and p.kind in (p.KEYWORD_ONLY, p.POSITIONAL_OR_KEYWORD)
        and p.default is not p.empty
    }


def _replay_look(looks: Mapping[str, Any], event: Event, where: str) -> Look:
    def look(context: str) -> Sequence[Detection]:
        if context not in looks:
            raise diverged(where, event, f"looked into {context!r}, which was not looked into")
        return detections_from_json(looks[context])

    return look


def _event_day(event: Event, where: str) -> int:
    if event.day is None:
        raise diverged(where, event, "has no day")
    return event.day
