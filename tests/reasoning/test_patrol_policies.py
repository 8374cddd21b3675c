"""The patrol policies visit by visit: the active patrol's guards and its stand-in beliefs,
and the user's schedule.

A policy reads the robot only through :class:`~ctxmem.reasoning.patrol.PatrolledMemory`,
so most tests hand it a small memory of their own whose beliefs value the contexts as the
test says; the stand-in beliefs are checked against a real reminder.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import pytest

from ctxmem.encoding import Detection
from ctxmem.exceptions import UnknownContextError, ValidationError
from ctxmem.ltcm import LongTermMemory
from ctxmem.reasoning.patrol import (
    PATROL_POLICIES,
    ActivePatrol,
    CyclicPatrol,
    PatrolPolicy,
    RandomPatrol,
    ScheduledPatrol,
    make_patrol,
    register_patrol,
)
from ctxmem.reasoning.probabilistic import ProbabilisticReasoner
from ctxmem.runtime import GroceryReminder
from ctxmem.stcm import Observation


class ValuedBeliefs(ProbabilisticReasoner):
    """Beliefs whose visit values are set by the test, recording what they are asked."""

    def __init__(self, values: dict[str, float]) -> None:
        super().__init__()
        self.values = values
        self.contexts_ = tuple(values)
        self.asked: list[tuple[str, int, bool, int]] = []

    def visit_values(
        self, day: int, *, decision: bool = False, visits: int = 1
    ) -> dict[str, float]:
        self.asked.append(("visit_values", day, decision, visits))
        return dict(self.values)

    def best_visit(self, day: int, *, decision: bool = False, visits: int = 1) -> str:
        self.asked.append(("best_visit", day, decision, visits))
        order = list(self.values)
        return max(order, key=lambda c: (self.values[c], -order.index(c)))


class Memory:
    """What a policy may read of a robot (a PatrolledMemory), set by the test."""

    def __init__(self, contexts: Sequence[str], reasoner: Any) -> None:
        self.patrolled_contexts = tuple(contexts)
        self.reasoner = reasoner
        self.ltcm = LongTermMemory()
        self.generation_ = 1
        self.observers: list[Callable[[Observation], None]] = []

    def add_observer(self, callback: Callable[[Observation], None]) -> None:
        self.observers.append(callback)


class NeverExplores:
    """An rng whose uniform draw is 0.0, the lowest it can be: no visit is random
    unless ``explore`` > 0."""

    def random(self) -> float:
        return 0.0

    def integers(self, n: int) -> int:
        raise AssertionError("a random context was drawn")


def tour(
    policy: PatrolPolicy, memory: Any, days: Sequence[int], visits: int = 1, rng: Any = None
) -> list[str]:
    """The contexts ``policy`` visits, ``visits`` a day, on ``days``."""
    rng = np.random.default_rng(0) if rng is None else rng
    return [
        policy.next_context(memory, day, left, rng) for day in days for left in range(visits, 0, -1)
    ]


# --------------------------------------------------------------------------- active patrol


def test_every_visit_goes_where_the_beliefs_value_most_until_a_context_waits_too_long() -> None:
    memory = Memory(
        ["office", "kitchen", "dining"],
        ValuedBeliefs({"office": 0.1, "kitchen": 0.9, "dining": 0.0}),
    )
    policy = ActivePatrol(explore=0.0, max_gap_days=4)
    visits = tour(policy, memory, [1, 2, 3, 4], visits=3)
    assert visits == ["kitchen"] * 12  # office and dining last seen on day 1: 3 days ago
    # day 5: four days since office and dining were last visited, the longest-waiting first
    assert tour(policy, memory, [5], visits=3) == ["office", "dining", "kitchen"]


def test_the_longest_waiting_context_goes_first_and_order_breaks_ties() -> None:
    memory = Memory(["a", "b", "c"], ValuedBeliefs({"a": 1.0, "b": 0.0, "c": 0.0}))
    policy = ActivePatrol(explore=0.0, max_gap_days=2)
    # day 3: b and c waited two days (b first, in order); day 4: c waited 3 days, a only 2
    assert tour(policy, memory, [1, 2, 3, 4, 5]) == ["a", "a", "b", "c", "a"]


def test_the_beliefs_value_each_visit_as_the_days_remaining_visits_and_by_the_decision() -> None:
    beliefs = ValuedBeliefs({"office": 0.2, "kitchen": 0.1})
    memory = Memory(["office", "kitchen"], beliefs)
    tour(ActivePatrol(explore=0.0), memory, [7], visits=3)
    assert beliefs.asked == [("best_visit", 7, True, v) for v in (3, 2, 1)]


def test_a_context_the_beliefs_do_not_know_is_worth_nothing() -> None:
    # the robot was taught the garage after the beliefs were formed
    beliefs = ValuedBeliefs({"office": 0.2, "kitchen": 0.5})
    memory = Memory(["garage", "office", "kitchen"], beliefs)
    policy = ActivePatrol(explore=0.0)
    assert tour(policy, memory, [1], visits=2) == ["kitchen", "kitchen"]
    assert beliefs.asked == [("visit_values", 1, True, 2), ("visit_values", 1, True, 1)]
    beliefs.values = {"office": 0.0, "kitchen": 0.0}  # nothing worth anything: the first
    assert tour(policy, memory, [1]) == ["garage"]


def test_no_visit_is_random_without_exploration() -> None:
    memory = Memory(["office", "kitchen"], ValuedBeliefs({"office": 0.0, "kitchen": 1.0}))
    assert (
        tour(ActivePatrol(explore=0.0), memory, [1, 2], visits=2, rng=NeverExplores())
        == ["kitchen"] * 4
    )


def test_exploring_visits_go_to_random_contexts() -> None:
    contexts = ["office", "kitchen", "dining", "hall"]
    memory = Memory(contexts, ValuedBeliefs(dict.fromkeys(contexts[:-1], 0.0) | {"hall": 1.0}))
    visits = tour(ActivePatrol(explore=1.0), memory, [1, 2], visits=20)
    assert set(visits) == set(contexts)
    rng = np.random.default_rng(3)
    expected = []
    for _ in range(20):
        rng.random()
        expected.append(contexts[int(rng.integers(4))])
    assert tour(
        ActivePatrol(explore=1.0), memory, [1], visits=20, rng=np.random.default_rng(3)
    ) == (expected)


def test_learning_or_shopping_restarts_every_contexts_wait() -> None:
    memory = Memory(["office", "kitchen"], ValuedBeliefs({"office": 0.0, "kitchen": 1.0}))
    policy = ActivePatrol(explore=0.0, max_gap_days=3)
    assert tour(policy, memory, [1, 2, 3]) == ["kitchen"] * 3
    memory.generation_ += 1  # learnt again, or shopped: the office's wait starts on day 4
    assert tour(policy, memory, [4, 5, 6, 7]) == ["kitchen", "kitchen", "kitchen", "office"]
    # without a change of generation the wait goes on from the last visit
    assert tour(policy, memory, [8, 9, 10]) == ["kitchen", "kitchen", "office"]


def test_a_new_context_waits_from_the_day_it_is_first_patrolled() -> None:
    beliefs = ValuedBeliefs({"office": 0.0, "kitchen": 1.0})
    memory = Memory(["office", "kitchen"], beliefs)
    policy = ActivePatrol(explore=0.0, max_gap_days=2)
    assert tour(policy, memory, [1, 2]) == ["kitchen", "kitchen"]
    memory.patrolled_contexts = ("office", "kitchen", "garage")  # same generation
    # day 4: the kitchen waited two days, the garage (never visited) only one
    assert tour(policy, memory, [3, 4]) == ["office", "kitchen"]


HOUSE = {
    "home_office": ["book", "mouse", "keyboard"],
    "kitchen": ["milk", "apple", "cereal", "honey"],
    "dining_area": ["plate"],
}


def taught(reasoner: str) -> GroceryReminder:
    r = GroceryReminder(reasoner=reasoner, storage=())
    for v in range(4):
        for ctx, items in HOUSE.items():
            r.teach(ctx, [Detection(i) for k, i in enumerate(items) if k != v], allow_empty=True)
    r.learn_contexts()
    return r


def test_a_robot_without_beliefs_is_patrolled_as_one_with_them() -> None:
    """The product reasoner holds no beliefs: the active patrol keeps its own from the
    robot's views, and chooses as it would over a robot whose reasoner holds them, across
    a second learning too."""
    robots = {name: taught(name) for name in ("probabilistic", "product")}
    policies = {name: ActivePatrol(explore=0.0, max_gap_days=3) for name in robots}
    gone = {"milk", "book"}
    chosen: dict[str, list[str]] = {name: [] for name in robots}
    for day in range(1, 9):
        if day == 5:  # the user teaches one more view of the kitchen: learnt again
            for r in robots.values():
                r.teach("kitchen", [Detection(i) for i in HOUSE["kitchen"]])
                r.learn_contexts()
            gone = {"apple"}
        for left in (3, 2, 1):
            for name, r in robots.items():
                c = policies[name].next_context(r, day, left, np.random.default_rng(day))
                chosen[name].append(c)
                r.observe([Detection(i) for i in HOUSE[c] if i not in gone], c, day)
        for r in robots.values():
            r.end_day(day)
    assert chosen["product"] == chosen["probabilistic"]
    assert len(set(chosen["product"])) == 3  # the choices depend on the views


def test_active_patrol_parameters_are_checked() -> None:
    with pytest.raises(ValidationError, match="'explore' parameter of ActivePatrol"):
        ActivePatrol(explore=-0.1)
    with pytest.raises(ValidationError, match="'max_gap_days' parameter of ActivePatrol"):
        ActivePatrol(max_gap_days=1.5)  # type: ignore[arg-type]
    p = ActivePatrol(explore=0.25, max_gap_days=1)
    assert (p.explore, p.max_gap_days) == (0.25, 1)
    default = ActivePatrol()
    assert (default.explore, default.max_gap_days) == (0.05, 4)


# --------------------------------------------------------------------------- the schedule


def test_each_day_follows_the_schedule_from_its_start_and_wraps_around() -> None:
    memory = Memory(["kitchen", "office", "dining"], None)
    policy = ScheduledPatrol(["office", "kitchen", "office"])
    assert tour(policy, memory, [1], visits=4) == ["office", "kitchen", "office", "office"]
    # the next day starts again from the first entry, not where day 1 stopped
    assert tour(policy, memory, [2], visits=2) == ["office", "kitchen"]
    assert tour(policy, memory, [2], visits=2) == ["office", "office"]  # day 2 goes on
    assert tour(policy, memory, [1]) == ["office"]  # another day: from the start


def test_a_schedule_of_unpatrolled_contexts_is_refused_when_used() -> None:
    memory = Memory(["kitchen", "office"], None)
    policy = ScheduledPatrol(["kitchen", "garage", "attic"])
    with pytest.raises(UnknownContextError, match=r"'garage'.*") as info:
        tour(policy, memory, [1])
    assert "'kitchen', 'office'" in str(info.value)
    memory.patrolled_contexts = ("kitchen", "garage", "attic")
    assert tour(policy, memory, [1], visits=3) == ["kitchen", "garage", "attic"]


@pytest.mark.parametrize(
    "schedule", [[], (), "kitchen", None, ["kitchen", ""], ["kitchen", "  "], ["kitchen", 3]]
)
def test_a_schedule_must_be_a_list_of_context_names(schedule: Any) -> None:
    with pytest.raises(ValidationError, match="'schedule' parameter of ScheduledPatrol"):
        ScheduledPatrol(schedule)


def test_a_schedule_is_kept_as_given() -> None:
    names = ["kitchen", "office"]
    policy = ScheduledPatrol(names)
    names.append("garage")
    assert policy.schedule == ("kitchen", "office")
    assert policy.name == "scheduled" and isinstance(policy, PatrolPolicy)


# --------------------------------------------------------------------------- the others


def test_the_cyclic_patrol_carries_its_tour_over_days() -> None:
    memory = Memory(["a", "b", "c"], None)
    policy = make_patrol("cyclic")
    assert isinstance(policy, CyclicPatrol)
    assert tour(policy, memory, [1, 2], visits=2) == ["a", "b", "c", "a"]


def test_the_random_patrol_draws_uniformly() -> None:
    memory = Memory(["a", "b", "c"], None)
    visits = tour(RandomPatrol(), memory, [1], visits=600)
    counts = [visits.count(c) for c in "abc"]
    assert all(150 < n < 250 for n in counts)


def test_policies_are_registered_by_name() -> None:
    assert make_patrol("active") is not make_patrol("active")  # a fresh one each time
    register_patrol("schedule-test", lambda: ScheduledPatrol(["kitchen"]))
    try:
        assert make_patrol("schedule-test").name == "scheduled"
    finally:
        del PATROL_POLICIES["schedule-test"]
    with pytest.raises(ValidationError, match="'patrol' parameter of make_patrol.*'random'"):
        make_patrol("nearest")
    with pytest.raises(ValidationError, match="'patrol' parameter of make_patrol"):
        make_patrol(["random"])  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="'name' parameter of register_patrol"):
        register_patrol("", RandomPatrol)
    with pytest.raises(ValidationError, match="'factory' parameter of register_patrol"):
        register_patrol("x", "random")  # type: ignore[arg-type]
    assert "x" not in PATROL_POLICIES
