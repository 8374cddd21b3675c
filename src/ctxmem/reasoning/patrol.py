"""Patrol policies: which context the robot visits next.

A policy spends the day's budget of visits. It sees only what the robot
knows — the robot's own reminder (:class:`PatrolledMemory`: its
taught contexts, its memories, its reasoner's beliefs), the day, and how many
visits are left today — never the household itself. The paper's policy is
:class:`RandomPatrol`: every visit goes to a patrolled context drawn
uniformly at random.

A policy is anything with a ``name`` and a ``next_context`` method
(:class:`PatrolPolicy`); register a factory with :func:`register_patrol` to
make it available by name to scenario files and the ``ctxmem simulate``
command.

Examples
--------
>>> import numpy as np
>>> class Robot:  # the part of a GroceryReminder a policy may read
...     patrolled_contexts = ("kitchen", "home_office")
>>> p = make_patrol("cyclic")
>>> rng = np.random.default_rng(0)
>>> [p.next_context(Robot(), day=1, visits_left=v, rng=rng) for v in (3, 2, 1)]
['kitchen', 'home_office', 'kitchen']
>>> sorted(PATROL_POLICIES)
['active', 'cyclic', 'random']
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np

from ctxmem._validation import check_int, check_probability, describe, must
from ctxmem.exceptions import UnknownContextError, ValidationError
from ctxmem.reasoning.probabilistic import ProbabilisticReasoner

if TYPE_CHECKING:
    from ctxmem.ltcm import LongTermMemory
    from ctxmem.predict import Reasoner
    from ctxmem.stcm import Observation

__all__ = [
    "PATROL_POLICIES",
    "ActivePatrol",
    "CyclicPatrol",
    "PatrolPolicy",
    "PatrolledMemory",
    "RandomPatrol",
    "ScheduledPatrol",
    "make_patrol",
    "register_patrol",
]


class PatrolledMemory(Protocol):
    """What a policy may read of the robot's reminder (a
    :class:`~ctxmem.runtime.GroceryReminder` is one): what it was taught, its reasoner,
    and when its beliefs were last reset."""

    @property
    def patrolled_contexts(self) -> tuple[str, ...]: ...

    @property
    def reasoner(self) -> Reasoner: ...

    @property
    def ltcm(self) -> LongTermMemory: ...

    @property
    def generation_(self) -> int: ...

    def add_observer(self, callback: Callable[[Observation], None]) -> None: ...


@runtime_checkable
class PatrolPolicy(Protocol):
    """Chooses the next context to visit.

    Attributes
    ----------
    name : str
        The name the policy is registered under.
    """

    name: str

    def next_context(
        self, reminder: PatrolledMemory, day: int, visits_left: int, rng: np.random.Generator
    ) -> str:
        """The next context to visit.

        Parameters
        ----------
        reminder : PatrolledMemory
            The robot's own knowledge (never the world's state).
        day : int
            The logical day the robot is patrolling (as given to
            :meth:`~ctxmem.runtime.GroceryReminder.observe`).
        visits_left : int
            Visits left today, this one included (>= 1).
        rng : numpy.random.Generator
            The only source of randomness a policy may use.

        Returns
        -------
        str
            One of ``reminder.patrolled_contexts``.
        """
        ...


class RandomPatrol:
    """The paper's policy: each visit a patrolled context drawn uniformly at random."""

    name = "random"

    def next_context(
        self, reminder: PatrolledMemory, day: int, visits_left: int, rng: np.random.Generator
    ) -> str:
        contexts = reminder.patrolled_contexts
        return contexts[int(rng.integers(len(contexts)))]


class CyclicPatrol:
    """Visit the patrolled contexts in turn (a baseline with no luck in it).

    The tour starts at the first patrolled context and carries over from one
    day to the next, so with ``visits_per_day`` visits a day every context is
    seen about equally often.
    """

    name = "cyclic"

    def __init__(self) -> None:
        self._next = 0

    def next_context(
        self, reminder: PatrolledMemory, day: int, visits_left: int, rng: np.random.Generator
    ) -> str:
        contexts = reminder.patrolled_contexts
        c = contexts[self._next % len(contexts)]
        self._next += 1
        return c


class ActivePatrol:
    """Spend each visit where it is expected to tell the most about the items.

    The value of a visit is computed by a
    :class:`~ctxmem.reasoning.probabilistic.ProbabilisticReasoner`:
    the robot's own when it uses one, otherwise a shadow one that this policy keeps
    up to date from the robot's short-term memory (so it sees only what the robot
    saw). The value of a visit is the expected reduction of the risk of the
    report's decisions (:meth:`ProbabilisticReasoner.visit_values
    <ctxmem.reasoning.probabilistic.ProbabilisticReasoner.visit_values>`
    with ``decision=True``): only views that can move an item across the threshold
    count, so the visits go to the items closest to it. Each visit is valued as if
    the day's remaining visits all went to that context (a single view rarely flips
    a decision; several may), and the choice is made again before each visit.

    Two guards keep every context in view: a context not visited for
    ``max_gap_days`` days is visited next, and with probability ``explore`` a visit
    goes to a context drawn at random.

    Parameters
    ----------
    explore : float, default 0.05
        Probability that a visit goes to a random patrolled context.
    max_gap_days : int, default 4
        A context not visited for this many days is visited next.
    """

    name = "active"

    def __init__(self, explore: float = 0.05, max_gap_days: int = 4) -> None:
        self.explore = check_probability(explore, "explore", "ActivePatrol")
        self.max_gap_days = check_int(max_gap_days, "max_gap_days", "ActivePatrol", low=1)
        self._shadow: ProbabilisticReasoner | None = None
        self._generation: int | None = None
        self._shadow_generation: int | None = None
        self._last_visit: dict[str, int] = {}

    def _beliefs(self, reminder: PatrolledMemory) -> ProbabilisticReasoner:
        if isinstance(reminder.reasoner, ProbabilisticReasoner):
            return reminder.reasoner
        if self._shadow is None:
            self._shadow = ProbabilisticReasoner()
            reminder.add_observer(self._shadow.observe)  # sees each view as it is stored
        if self._shadow_generation != reminder.generation_:
            self._shadow.bind(reminder.ltcm)  # after learning or shopping: back to the prior
            self._shadow_generation = reminder.generation_
        return self._shadow

    def next_context(
        self, reminder: PatrolledMemory, day: int, visits_left: int, rng: np.random.Generator
    ) -> str:
        contexts = reminder.patrolled_contexts
        for c in contexts:
            self._last_visit.setdefault(c, day)
        if self._generation is not None and self._generation != reminder.generation_:
            self._last_visit = dict.fromkeys(contexts, day)
        starved = [c for c in contexts if day - self._last_visit[c] >= self.max_gap_days]
        if starved:
            choice = min(starved, key=lambda c: (self._last_visit[c], contexts.index(c)))
        elif rng.random() < self.explore:
            choice = contexts[int(rng.integers(len(contexts)))]
        else:
            beliefs = self._beliefs(reminder)
            if tuple(contexts) == beliefs.contexts_:
                choice = beliefs.best_visit(day, decision=True, visits=visits_left)
            else:  # the beliefs are of other contexts: an unknown one is worth nothing
                values = beliefs.visit_values(day, decision=True, visits=visits_left)
                choice = max(contexts, key=lambda c: (values.get(c, 0.0), -contexts.index(c)))
        self._generation = reminder.generation_
        self._last_visit[choice] = day
        return choice


class ScheduledPatrol:
    """The user's schedule: each day the same tour of contexts, in order.

    The day's first visit goes to ``schedule[0]``, the next to ``schedule[1]``
    and so on, starting again from the first when the day has more visits
    than the schedule has entries.

    Parameters
    ----------
    schedule : sequence of str
        Patrolled contexts, in visiting order (a context may appear several times).

    Raises
    ------
    ValidationError
        ``schedule`` is empty or holds something other than non-blank strings.
    UnknownContextError
        (from ``next_context``) a scheduled context is not a patrolled one.
    """

    name = "scheduled"

    def __init__(self, schedule: Sequence[str]) -> None:
        if isinstance(schedule, str) or not isinstance(schedule, Sequence) or not schedule:
            raise ValidationError(
                must("schedule", "ScheduledPatrol", "a non-empty list of context names", schedule)
            )
        for c in schedule:
            if not isinstance(c, str) or not c.strip():
                raise ValidationError(
                    must("schedule", "ScheduledPatrol", "a list of non-blank context names", c)
                )
        self.schedule = tuple(schedule)
        self._day: int | None = None
        self._index = 0

    def next_context(
        self, reminder: PatrolledMemory, day: int, visits_left: int, rng: np.random.Generator
    ) -> str:
        contexts = reminder.patrolled_contexts
        unknown = [c for c in self.schedule if c not in contexts]
        if unknown:
            shown = ", ".join(repr(c) for c in contexts)
            raise UnknownContextError(
                must(
                    "schedule",
                    "ScheduledPatrol",
                    f"made of patrolled contexts {{{shown}}}",
                    unknown[0],
                )
            )
        if day != self._day:
            self._day, self._index = day, 0
        choice = self.schedule[self._index % len(self.schedule)]
        self._index += 1
        return choice


#: Policy name -> a factory making a fresh policy (policies may hold state).
PATROL_POLICIES: dict[str, Callable[[], PatrolPolicy]] = {
    "random": RandomPatrol,
    "cyclic": CyclicPatrol,
    "active": ActivePatrol,
}


def register_patrol(name: str, factory: Callable[[], PatrolPolicy]) -> None:
    """Make a policy available by ``name`` (replacing any of that name)."""
    if not isinstance(name, str) or not name:
        raise ValidationError(
            f"The 'name' parameter of register_patrol must be a non-empty string. "
            f"Got {describe(name)} instead."
        )
    if not callable(factory):
        raise ValidationError(
            f"The 'factory' parameter of register_patrol must be callable. "
            f"Got {describe(factory)} instead."
        )
    PATROL_POLICIES[name] = factory


def make_patrol(name: str) -> PatrolPolicy:
    """A fresh policy of the registered ``name``.

    Raises
    ------
    ValidationError
        When no policy of that name is registered; the message lists those that are.
    """
    try:
        factory = PATROL_POLICIES[name]
    except (KeyError, TypeError):
        shown = ", ".join(repr(k) for k in sorted(PATROL_POLICIES))
        raise ValidationError(
            f"The 'patrol' parameter of make_patrol must be one of {{{shown}}}. "
            f"Got {describe(name)} instead."
        ) from None
    return factory()
