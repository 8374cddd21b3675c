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

from ctxmem.sim.scenario import Event, Layout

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


class World(Layout):
    """The state of a scenario's household, day by day.

    Each week starts again from the initial layout (:meth:`~Layout.start_week`);
    :meth:`start_day` applies the events of that day in file order.

    Parameters
    ----------
    scenario : Scenario
    """

    def start_day(self, week: int, day: int) -> tuple[Event, ...]:
        """Apply the events of ``day`` of ``week``; returns them."""
        events = self.scenario.events_on(week, day)
        for e in events:
            self.apply(e)
        return events

    def truth(self) -> Truth:
        """The truth now (see :func:`truth_of`)."""
        return truth_of(
            self.scenario.items, self.state, self.scenario.patrolled, self.scenario.storage_contexts
        )
