"""The active patrol: what it chooses, that it starves no context, and that it only reads
the robot's own knowledge."""

from __future__ import annotations

import numpy as np
import pytest

from ctxmem.encoding import Detection
from ctxmem.exceptions import ValidationError
from ctxmem.reasoning.patrol import ActivePatrol, make_patrol
from ctxmem.runtime import GroceryReminder
from ctxmem.sim.runner import run_experiment

HOUSE = {
    "home_office": ["book", "mouse", "keyboard"],
    "kitchen": ["milk", "apple", "cereal", "honey"],
    "dining_area": [],
}


def learned(reasoner: str) -> GroceryReminder:
    r = GroceryReminder(reasoner=reasoner, storage=())
    for v in range(5):
        for ctx, items in HOUSE.items():
            r.teach(
                ctx, [Detection(i) for k, i in enumerate(items) if k != v % 4], allow_empty=True
            )
    r.learn_contexts()
    return r


@pytest.mark.parametrize("reasoner", ["probabilistic", "product"])
def test_goes_where_a_decision_can_flip(reasoner: str) -> None:
    r = learned(reasoner)
    # the kitchen shows everything but milk twice: milk is now close to the threshold
    for _ in range(2):
        r.observe([Detection(i) for i in ("apple", "cereal", "honey")], "kitchen", 1)
    policy = ActivePatrol(explore=0.0)
    rng = np.random.default_rng(0)
    assert policy.next_context(r, 1, 3, rng) == "kitchen"


def test_no_context_is_starved() -> None:
    r = learned("probabilistic")
    policy = ActivePatrol(explore=0.0, max_gap_days=2)
    rng = np.random.default_rng(1)
    last: dict[str, int] = {}
    for day in range(1, 13):
        for left in (3, 2, 1):
            c = policy.next_context(r, day, left, rng)
            assert c in r.patrolled_contexts
            last[c] = day
            r.observe([], c, day)
        r.end_day(day)
        assert all(day - last.get(c, 0) <= 2 for c in r.patrolled_contexts)


def test_same_seed_same_visits() -> None:
    a = run_experiment(1, seed=4, reasoner="probabilistic", patrol="active")
    b = run_experiment(1, seed=4, reasoner="probabilistic", patrol="active")
    assert a.visits == b.visits
    assert make_patrol("active").name == "active"


def test_bad_parameters() -> None:
    with pytest.raises(ValidationError, match="'explore' parameter of ActivePatrol"):
        ActivePatrol(explore=1.5)
    with pytest.raises(ValidationError, match="'max_gap_days'"):
        ActivePatrol(max_gap_days=0)
