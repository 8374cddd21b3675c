"""The simulated household: where every object is, day by day, and the truth.

The world is the simulator's ground truth. The robot never reads it: what the
robot learns about it comes only through the noise model's detections
(:mod:`ctxmem.sim.noise`). The runner reads :meth:`World.truth` after each
report, to score it.

Examples
--------
>>> from ctxmem.sim.scenario import builtin_scenario
>>> s = builtin_scenario(3)
>>> w = World(s)
>>> w.start_week()
>>> for day in range(1, 7):
...     _ = w.start_day(1, day)
>>> w.truth()
Truth(missing=('apple', 'milk'), in_storage=('cereal', 'stapler'))
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

from ctxmem.sim.scenario import Event, Scenario

__all__ = ["Truth", "World", "truth_of"]


@dataclass(frozen=True, slots=True)
class Truth:
    """What is really gone at a moment.

    Attributes
    ----------
    missing : tuple of str
        Items of the initial layout that no patrolled context holds and no
        storage context holds either: the items to buy (sorted).
    in_storage : tuple of str
        Items that no patrolled context holds but a storage context does:
        fetch the spare (sorted).
    """

    missing: tuple[str, ...]
    in_storage: tuple[str, ...]

    @property
    def gone(self) -> tuple[str, ...]:
        """Every item no patrolled context holds (``missing`` and ``in_storage``)."""
        return tuple(sorted(self.missing + self.in_storage))


def truth_of(
    items: tuple[str, ...] | list[str],
    state: dict[str, Counter[str]],
    patrolled: tuple[str, ...],
    storage: tuple[str, ...],
) -> Truth:
    """The truth of a household state as a set computation.

    An item of ``items`` is *gone* when no patrolled context holds a copy; it
    is *in storage* when it is gone and a storage context holds a copy, and
    *missing* (to buy) when it is gone and no storage holds one.
    """
    here = {o for c in patrolled for o, n in state[c].items() if n > 0}
    stored = {o for c in storage for o, n in state[c].items() if n > 0}
    gone = set(items) - here
    return Truth(missing=tuple(sorted(gone - stored)), in_storage=tuple(sorted(gone & stored)))


class World:
    """The state of a scenario's household.

    Each week starts again from the initial layout (:meth:`start_week`);
    :meth:`start_day` applies the events of that day in file order.

    Parameters
    ----------
    scenario : Scenario
    """

    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        self._initial: dict[str, Counter[str]] = {
            c: Counter(objs) for c, objs in scenario.contexts + scenario.storage
        }
        self._home: dict[str, str] = {}
        for c, objs in scenario.contexts:
            for o in objs:
                self._home.setdefault(o, c)
        self.state: dict[str, Counter[str]] = {}
        self.start_week()

    def start_week(self) -> None:
        """Back to the initial layout (the user has shopped and tidied up)."""
        self.state = {c: Counter(n) for c, n in self._initial.items()}

    def start_day(self, week: int, day: int) -> tuple[Event, ...]:
        """Apply the events of ``day`` of ``week``; returns them."""
        events = self.scenario.events_on(week, day)
        for e in events:
            self.apply(e)
        return events

    def apply(self, event: Event) -> None:
        """Apply one event (see :class:`~ctxmem.sim.scenario.Event`)."""
        patrolled = self.scenario.patrolled
        item = event.item
        if event.kind == "remove":
            for c in (event.source,) if event.source is not None else patrolled:
                self.state[c].pop(item, None)
        elif event.kind == "move":
            to = event.to if event.to is not None else self._home[item]
            n = sum(self.state[c].pop(item, 0) for c in patrolled)
            if n:
                self.state[to][item] += n
        else:  # restock
            to = event.to if event.to is not None else self._home[item]
            self.state[to][item] += 1

    def objects(self, context: str) -> list[str]:
        """The objects in ``context`` now, one entry per copy (sorted)."""
        return sorted(self.state[context].elements())

    def where(self, item: str, *, patrolled_only: bool = False) -> tuple[str, ...]:
        """The contexts holding ``item`` now."""
        ctxs = self.scenario.patrolled if patrolled_only else self.scenario.all_contexts
        return tuple(c for c in ctxs if self.state[c][item] > 0)

    def truth(self) -> Truth:
        """The truth now (see :func:`truth_of`)."""
        return truth_of(
            self.scenario.items, self.state, self.scenario.patrolled, self.scenario.storage_contexts
        )
