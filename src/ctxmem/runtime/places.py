"""The reminder's places: one name each, near duplicates caught, undone when mistaken.

A place (a context) is named as item names are compared (see
:func:`~ctxmem.encoding.normalize_name`): ``"Kitchen "``, ``"kitchen"`` and ``"KITCHEN"``
are one place, kept under the spelling it was first taught with, trimmed. A new name that is
a near duplicate of a known one (:func:`~ctxmem.encoding.near_duplicates`: ``"kitchn"``,
``"home-office"`` beside ``"home office"``) is refused as a probable slip, unless it is new
on purpose. :class:`PlaceEditing` is the part of the reminder that lists a place's views,
forgets a place, renames one or drops one view.

>>> place_name("Kitchen ", ["kitchen"], new_context=False, owner="teach")
'kitchen'
>>> place_name("  Home   Office", [], new_context=False, owner="teach")
'Home Office'
"""

from __future__ import annotations

import copy
import warnings
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from ctxmem._validation import check_bool, check_int, did_you_mean, must
from ctxmem.encoding import Vocabulary, display_name, near_duplicates, normalize_name
from ctxmem.exceptions import (
    EmptyMemoryError,
    IndistinguishablePlacesWarning,
    UnknownContextError,
    ValidationError,
)
from ctxmem.ltcm import LongTermMemory
from ctxmem.predict import Reasoner
from ctxmem.runtime.journal import Journal
from ctxmem.stcm import ShortTermMemory

__all__ = [
    "PlaceEditing",
    "known_place",
    "place_name",
    "taught_place",
    "warn_if_indistinguishable",
]


def known_place(context: str, known: Sequence[str]) -> str | None:
    """The name of ``known`` that ``context`` names: itself, else the first that item-name
    matching makes equal; ``None`` if none does."""
    if context in known:
        return context
    key = normalize_name(context)
    return next((c for c in known if normalize_name(c) == key), None)


def place_name(context: str, known: Sequence[str], *, new_context: bool, owner: str) -> str:
    """The name a view taught as ``context`` goes under: a known place's, or the new one's
    trimmed spelling.

    Raises
    ------
    ValidationError
        ``context`` is new, a near duplicate of a known place, and ``new_context`` is false.
    """
    name = known_place(context, known)
    if name is not None:
        return name
    close = () if new_context else near_duplicates(context, known)
    if close:
        raise ValidationError(
            must(
                "context",
                owner,
                f"a taught place or a new name that is not a near duplicate of one: did you "
                f"mean {close[0]!r}? (pass new_context=True to teach a new place of this name)",
                context,
            )
        )
    return " ".join(display_name(context).split())


def taught_place(context: object, taught: Sequence[str], caller: str) -> str:
    """The taught place ``context`` names, or :class:`UnknownContextError` naming the closest."""
    name = known_place(context, taught) if isinstance(context, str) else None
    if name is None:
        hint = did_you_mean(context, taught)
        raise UnknownContextError(
            must(
                "context",
                caller,
                f"a taught context ({', '.join(taught) or 'none yet'})"
                + (f" ({hint[2:]})" if hint else ""),
                context,
            )
        )
    return name


class PlaceEditing:
    """The taught places of a reminder, undone or renamed (a base of
    :class:`~ctxmem.runtime.GroceryReminder`): naming a place, listing its views,
    forgetting or renaming it, dropping one view, each recorded when the reminder is
    durable and all or nothing."""

    ltcm: LongTermMemory
    stcm: ShortTermMemory
    vocabulary: Vocabulary
    reasoner: Reasoner
    _journal: Journal | None
    _stale: bool
    _learn: Callable[[], None]

    def place_name(self, context: str, *, new_context: bool = False, taught: bool = False) -> str:
        """The name a view taught as ``context`` goes under (see :meth:`teach`).

        With ``taught``, the taught place ``context`` names (``"Kitchen "`` for the
        taught ``"kitchen"``), or :class:`~ctxmem.exceptions.UnknownContextError`.

        Raises
        ------
        ValidationError
            As :meth:`teach`: ``context`` is blank, or a near duplicate of a
            known place and ``new_context`` is false.
        UnknownContextError
            With ``taught``: no taught place has that name (the closest is named).
        """
        owner = "GroceryReminder.place_name"
        check_bool(new_context, "new_context", owner)
        check_bool(taught, "taught", owner)
        if not isinstance(context, str) or not context.strip():
            raise ValidationError(must("context", owner, "a non-empty string", context))
        if taught:
            return self._context_of(context, owner)
        return self._place_name(context, new_context, owner)

    def _known_place(self, context: str) -> str | None:
        return known_place(context, (*self.ltcm.contexts, *self.ltcm.storage))

    def _place_name(self, context: str, new_context: bool, owner: str) -> str:
        known = (*self.ltcm.contexts, *self.ltcm.storage)
        return place_name(context, known, new_context=new_context, owner=owner)

    def taught_views(self, context: str) -> tuple[tuple[str, ...], ...]:
        """The items of each taught view of ``context``, in teaching order (what
        :meth:`drop_view` numbers from 0)."""
        owner = "GroceryReminder.taught_views"
        name = self._context_of(context, owner)
        labels = self.vocabulary.labels
        return tuple(
            tuple(labels[j] for j in np.flatnonzero(lv > 0)) for lv in self.ltcm.examples(name)
        )

    # -- undoing what was taught -----------------------------------------------------------
    def forget_context(self, context: str) -> None:
        """Forget a place: its taught views, and the patrol views of it not yet reported.

        A learned memory learns again at once, keeping what the reasoner believes
        of every item that is still taught somewhere. A durable reminder records
        it, so a reopened database has forgotten it too.

        Raises
        ------
        UnknownContextError
            ``context`` was never taught.
        EmptyMemoryError
            It is the last patrolled place of a learned memory (nothing would be
            left to patrol): teach another place first.
        """
        self._record_change(
            "forget_context", lambda: self._forget_context(context), lambda name: {"context": name}
        )

    def _forget_context(self, context: str) -> str:
        owner = "GroceryReminder.forget_context"
        name = self._context_of(context, owner)
        self._changing_places(owner, lambda: self._forget(name))
        return name

    def _forget(self, name: str) -> None:
        self.ltcm.forget(name)
        self.stcm.relabel(name, None)

    def rename_context(self, old: str, new: str) -> None:
        """Call the place ``old`` ``new`` from now on: its views, patrol views and beliefs.

        A storage place stays storage. The robot's poses file names places too:
        rename the place there as well. A durable reminder records it.

        Raises
        ------
        UnknownContextError
            ``old`` was never taught.
        ValidationError
            ``new`` is blank or names another taught place (as item names match).
        """
        self._record_change(
            "rename_context",
            lambda: self._rename_context(old, new),
            lambda names: {"old": names[0], "new": names[1]},
        )

    def _rename_context(self, old: str, new: str) -> tuple[str, str]:
        owner = "GroceryReminder.rename_context"
        name = self._context_of(old, owner)
        if not isinstance(new, str) or not new.strip():
            raise ValidationError(must("new", owner, "a non-empty string", new))
        clash = self._known_place(new)
        if clash is not None and clash != name:
            raise ValidationError(must("new", owner, "a name no other place has", new))
        to = " ".join(display_name(new).split())

        def rename() -> None:
            self.ltcm.rename(name, to)
            self.stcm.relabel(name, to)
            rename_beliefs = getattr(self.reasoner, "rename_context", None)
            if callable(rename_beliefs):
                rename_beliefs(name, to)

        self._changing_places(owner, rename)
        return name, to

    def drop_view(self, context: str, index: int) -> None:
        """Drop one taught view of ``context``: number ``index`` of :meth:`taught_views`.

        Dropping a place's last view forgets the place. A learned memory learns
        again at once (see :meth:`forget_context`); a durable reminder records it.

        Raises
        ------
        UnknownContextError
            ``context`` was never taught.
        ValidationError
            ``index`` is not the number of one of its views.
        EmptyMemoryError
            As :meth:`forget_context`, for its last view.
        """
        self._record_change(
            "drop_view",
            lambda: self._drop_view(context, index),
            lambda done: {"context": done[0], "index": done[1]},
        )

    def _drop_view(self, context: str, index: int) -> tuple[str, int]:
        owner = "GroceryReminder.drop_view"
        name = self._context_of(context, owner)
        n = self.ltcm.n_examples()[name]
        index = check_int(index, "index", owner, low=0, high=n - 1)

        def drop() -> None:
            self.ltcm.drop_view(name, index)
            if name not in self.ltcm.contexts:
                self.stcm.relabel(name, None)

        self._changing_places(owner, drop)
        return name, index

    def _record_change(
        self, kind: str, change: Callable[[], Any], payload: Callable[[Any], dict[str, Any]]
    ) -> None:
        if self._journal is None:
            change()
        else:
            self._journal.record(kind, None, change, payload)

    def _changing_places(self, owner: str, change: Callable[[], None]) -> None:
        """Run ``change`` to the taught places, then learn again if the memory had learned;
        all or nothing."""
        ltcm, stcm = self.ltcm, self.stcm
        saved = (ltcm.taught_state(), stcm.observations, self._stale)
        learned = ltcm.is_learned()
        reasoner = self._reasoner_state()
        try:
            change()
            if learned and not ltcm.patrolled_contexts:
                raise EmptyMemoryError(
                    f"{owner}: no patrolled place would be left to a learned memory; teach "
                    "another place first (or start a new database)."
                )
            if learned:
                self._learn()
        except BaseException:
            taught, views, self._stale = saved
            ltcm.restore_taught(taught)
            stcm.replace_observations(views)
            self._restore_reasoner(reasoner)
            raise

    def _context_of(self, context: str, caller: str) -> str:
        """The taught context ``context`` names (as item names match), or raise."""
        return taught_place(context, self.ltcm.contexts, caller)

    def _reasoner_state(self) -> dict[str, Any] | None:
        """A deep copy of the reasoner's attributes (the memories it reads are shared)."""
        state = getattr(self.reasoner, "__dict__", None)
        if state is None:
            return None
        memo: dict[int, Any] = {id(x): x for x in (self.ltcm, self.stcm, self.vocabulary)}
        out: dict[str, Any] = copy.deepcopy(state, memo)
        return out

    def _restore_reasoner(self, state: dict[str, Any] | None) -> None:
        if state is not None:
            vars(self.reasoner).clear()
            vars(self.reasoner).update(state)


def warn_if_indistinguishable(ltcm: LongTermMemory, *, stacklevel: int = 1) -> None:
    """Warn (:class:`~ctxmem.exceptions.IndistinguishablePlacesWarning`) of two places of
    ``ltcm`` taught with an identical view, when SUSTAIN recruited more than two clusters per
    taught view of one of them (see :meth:`~ctxmem.runtime.GroceryReminder.learn_contexts`).
    ``stacklevel`` counts from the caller: 1 names the line that called this."""
    where: dict[bytes, str] = {}
    labels = ltcm.vocabulary.labels
    for context in ltcm.contexts:
        for lv in ltcm.examples(context):
            if not lv.any():  # empty views are taught on purpose (allow_empty)
                continue
            other = where.setdefault(lv.tobytes(), context)
            if other == context:
                continue
            clusters = ltcm.cluster_contexts_
            n = {c: clusters.count(c) for c in (other, context)}
            views = ltcm.n_examples()
            if all(n[c] <= 2 * views[c] for c in n):
                continue  # a view or two alike by chance: no run of recruitments
            items = ", ".join(labels[j] for j in np.flatnonzero(lv > 0))
            warnings.warn(
                f"The places {other!r} and {context!r} were taught with identical views "
                f"({items}): SUSTAIN cannot tell them apart by what they hold, so it "
                f"recruited a cluster at each such view ({n[other]} for {other!r}, "
                f"{n[context]} for {context!r}). The list is made as usual, more slowly; teach "
                "each place with what sets it apart, or leave it so if they really hold the "
                "same things.",
                IndistinguishablePlacesWarning,
                stacklevel=stacklevel + 1,
            )
            return
