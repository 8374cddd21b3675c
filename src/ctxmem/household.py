"""The runtime: one object that does what the paper's Fig. 1 draws.

:class:`GroceryReminder` is what a robot integrator holds. Teach it each
context from a few views, let it learn, then feed it what the robot sees on
patrol; at the end of every day it processes its short-term memory when due,
checks the storage contexts for spares and updates the grocery list.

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
>>> r.observe([D("book")], "office", day=2)
>>> r.end_day(2).missing
('milk',)
>>> r.compare(["bread"])
('milk',)
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence

from ctxmem._validation import check_int, must
from ctxmem.encoding import Detection, Encoder, EncodingMode, Vocabulary
from ctxmem.exceptions import NotFittedError, UnknownContextError, ValidationError
from ctxmem.grocery import GroceryList
from ctxmem.ltcm import DEFAULT_STORAGE, LongTermMemory
from ctxmem.predict import MissingReport, Reasoner, make_reasoner
from ctxmem.stcm import Observation, ShortTermMemory, WindowKind
from ctxmem.sustain import SustainParams

__all__ = ["GroceryReminder", "Look"]

#: Called with a storage context's name; returns what the robot detects there.
Look = Callable[[str], Sequence[Detection]]


class GroceryReminder:
    """The contextual memory of one household, from teaching to the grocery list.

    Parameters
    ----------
    stcm_days : int, default 2
        Days the short-term memory holds; with a tumbling window it is
        processed every ``stcm_days`` days (the paper: 2).
    window : {"tumbling", "sliding"}, default "tumbling"
    reasoner : str or Reasoner, default "product"
        The missing-item reasoner, by name (see :data:`ctxmem.predict.REASONERS`)
        or an object following :class:`~ctxmem.predict.Reasoner`.
    storage : iterable of str, default ("storage_space",)
        Contexts that are not patrolled and are checked for spares.
    encoding : {"presence", "count", "confidence"}, default "presence"
    sustain_params : SustainParams, optional
    epochs : int, default 10
        SUSTAIN epochs over the taught views.
    seed : int, default 0
        Seeds SUSTAIN's presentation order.
    min_confidence : float, default 0.0
        Detections below it are ignored.
    """

    def __init__(
        self,
        *,
        stcm_days: int = 2,
        window: WindowKind = "tumbling",
        reasoner: str | Reasoner = "product",
        storage: Iterable[str] = DEFAULT_STORAGE,
        encoding: EncodingMode = "presence",
        sustain_params: SustainParams | None = None,
        epochs: int = 10,
        seed: int = 0,
        min_confidence: float = 0.0,
    ) -> None:
        self.vocabulary = Vocabulary()
        self.encoder = Encoder(self.vocabulary, encoding, min_confidence)
        self.stcm = ShortTermMemory(stcm_days, window)
        self.ltcm = LongTermMemory(self.vocabulary, sustain_params, epochs, seed, storage)
        self.reasoner: Reasoner = make_reasoner(reasoner)
        self.grocery_list = GroceryList()
        self._last_day: int | None = None  # the last day closed by end_day
        self._observers: list[Callable[[Observation], None]] = []
        #: Counts learnings and resets: beliefs derived elsewhere are stale when it changes.
        self.generation_ = 0

    # -- teaching ------------------------------------------------------------------------
    def teach(self, context: str, detections: Sequence[Detection]) -> None:
        """Teach one view of ``context``; new object categories join the vocabulary."""
        if not isinstance(context, str) or not context:
            raise ValidationError(
                must("context", "GroceryReminder.teach", "a non-empty string", context)
            )
        # encode() checks every detection before growing the vocabulary, and ltcm.teach
        # accepts any LV no wider than the vocabulary: nothing can fail half-way.
        self.ltcm.teach(context, self.encoder.encode(detections, grow=True))

    def learn_contexts(self) -> None:
        """Learn the taught contexts (SUSTAIN) and hand the result to the reasoner."""
        self.ltcm.learn()
        self.reasoner.bind(self.ltcm)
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

        Labels the household was never taught are ignored.

        Raises
        ------
        NotFittedError
            Before :meth:`learn_contexts`.
        UnknownContextError
            ``context`` was never taught.
        ValidationError
            ``day`` is not after the last day closed by :meth:`end_day`, or
            earlier than the last observation.
        """
        if not self.ltcm.is_learned():
            raise NotFittedError(
                "GroceryReminder.observe: learn_contexts() must run before patrol views."
            )
        self._check_context(context, "GroceryReminder.observe")
        check_int(day, "day", "GroceryReminder.observe", low=0)
        if self._last_day is not None and day <= self._last_day:
            raise ValidationError(
                must(
                    "day",
                    "GroceryReminder.observe",
                    f"after day {self._last_day}, which end_day() closed",
                    day,
                )
            )
        lv = self.encoder.encode(detections, ignore_unknown=True)
        obs = Observation(lv, context, day)
        self.stcm.add(obs)  # raises on days going backwards, before the reasoner sees it
        self.reasoner.observe(obs)
        for callback in self._observers:
            callback(obs)

    def add_observer(self, callback: Callable[[Observation], None]) -> None:
        """Call ``callback(observation)`` after every stored patrol view (e.g. a GUI, a policy)."""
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
        """
        if not self.ltcm.is_learned():
            raise NotFittedError("GroceryReminder.end_day: learn_contexts() must run first.")
        check_int(day, "day", "GroceryReminder.end_day", low=0)
        if self._last_day is not None and day <= self._last_day:
            raise ValidationError(
                must("day", "GroceryReminder.end_day", f"after day {self._last_day}", day)
            )
        if self.stcm.observations and day < self.stcm.observations[-1].day:
            raise ValidationError(
                must(
                    "day",
                    "GroceryReminder.end_day",
                    f"at least the last observed day {self.stcm.observations[-1].day}",
                    day,
                )
            )
        if look is not None and not callable(look):
            raise ValidationError(must("look", "GroceryReminder.end_day", "callable", look))
        self.reasoner.end_day(day)  # idempotent for one day: a failed call can be retried
        if not self.stcm.due(day):
            self._last_day = day
            return None
        report = self.reasoner.report(self.stcm, day)
        if look is not None and report.items:
            report = self._check_storage(report, look)  # the robot may fail here
        # Only now is the day closed: if look() raised, end_day(day) may be called again.
        self._last_day = day
        self.grocery_list.update(report)
        self.stcm.flush(day)
        return report

    def _check_storage(self, report: MissingReport, look: Look) -> MissingReport:
        views = {
            context: self.encoder.pad(self.encoder.encode(look(context), ignore_unknown=True))
            for context in self.storage_contexts
        }
        found = self.reasoner.spares(views, [i.name for i in report.items])
        return report.with_storage(found)

    # -- the list --------------------------------------------------------------------------
    @property
    def report(self) -> MissingReport | None:
        """The latest report since the last reset."""
        return self.grocery_list.report

    def compare(self, user_list: Iterable[str]) -> tuple[str, ...]:
        """What the robot believes is to buy that ``user_list`` lacks."""
        return self.grocery_list.compare(user_list)

    def reset(self) -> None:
        """After shopping: empty the list, the short-term memory and the reasoner's beliefs."""
        self.grocery_list.reset()
        self.stcm.clear()
        self.reasoner.reset()
        self.generation_ += 1

    def _check_context(self, context: str, caller: str) -> None:
        if context not in self.ltcm.contexts:
            raise UnknownContextError(
                must("context", caller, f"a taught context ({', '.join(self.contexts)})", context)
            )
