"""Patrol policies."""

from __future__ import annotations

import numpy as np
import pytest

from ctxmem.exceptions import ValidationError
from ctxmem.reasoning.patrol import (
    PATROL_POLICIES,
    CyclicPatrol,
    PatrolPolicy,
    RandomPatrol,
    make_patrol,
    register_patrol,
)


class Knows:
    patrolled_contexts = ("home_office", "kitchen", "dining_area")


def test_random_patrol_is_uniform_over_patrolled_contexts() -> None:
    p = make_patrol("random")
    assert isinstance(p, RandomPatrol) and isinstance(p, PatrolPolicy)
    rng = np.random.default_rng(0)
    picks = [p.next_context(Knows(), 1, 1, rng) for _ in range(6000)]  # type: ignore[arg-type]
    for c in Knows.patrolled_contexts:
        assert 1800 < picks.count(c) < 2200


def test_cyclic_patrol_takes_turns() -> None:
    p = make_patrol("cyclic")
    assert isinstance(p, CyclicPatrol)
    rng = np.random.default_rng(0)
    picks = [p.next_context(Knows(), 1, 1, rng) for _ in range(6)]  # type: ignore[arg-type]
    assert picks == list(Knows.patrolled_contexts) * 2
    assert make_patrol("cyclic") is not p  # fresh state per run


def test_unknown_policy_names_the_options() -> None:
    with pytest.raises(ValidationError, match=r"'patrol'.*'active', 'cyclic', 'random'.*'greedy'"):
        make_patrol("greedy")


def test_register_a_policy() -> None:
    class Kitchen:
        name = "kitchen-only"

        def next_context(
            self, reminder: object, day: int, visits_left: int, rng: np.random.Generator
        ) -> str:
            return "kitchen"

    register_patrol("kitchen-only", Kitchen)
    try:
        assert make_patrol("kitchen-only").next_context(Knows(), 1, 1, None) == "kitchen"  # type: ignore[arg-type]
    finally:
        del PATROL_POLICIES["kitchen-only"]
    with pytest.raises(ValidationError, match="'factory'"):
        register_patrol("x", 3)  # type: ignore[arg-type]
