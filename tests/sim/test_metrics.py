"""Scores and their conventions."""

from __future__ import annotations

import math

from hypothesis import given
from hypothesis import strategies as st

from ctxmem.sim.metrics import Totals, score, spread

NAMES = st.sets(st.sampled_from(["milk", "apple", "book", "cereal", "honey", "mouse"]))


def test_hand_worked_score() -> None:
    s = score(["milk", "apple", "book"], ["milk", "banana"])
    assert (s.tp, s.fp, s.fn) == (("milk",), ("apple", "book"), ("banana",))
    t = Totals.of([s, score(["cereal"], ["cereal"])])
    assert (t.tp, t.fp, t.fn, t.weeks) == (2, 2, 1, 2)
    assert t.precision == 0.5 and math.isclose(t.recall, 2 / 3)
    assert math.isclose(t.f1, 4 / 7) and t.false_alarms_per_week == 1.0


def test_empty_conventions() -> None:
    t = Totals.of([score([], [])])
    assert (t.precision, t.recall, t.f1) == (1.0, 1.0, 1.0)
    t = Totals.of([score([], ["milk"])])
    assert (t.precision, t.recall, t.f1) == (1.0, 0.0, 0.0)
    t = Totals.of([score(["milk"], [])])
    assert (t.precision, t.recall, t.f1) == (0.0, 1.0, 0.0)
    assert Totals.of([]).false_alarms_per_week == 0.0


@given(NAMES, NAMES)
def test_counts_partition_the_sets(pred: set[str], truth: set[str]) -> None:
    s = score(pred, truth)
    assert len(s.tp) + len(s.fp) == len(pred)
    assert len(s.tp) + len(s.fn) == len(truth)
    t = Totals.of([s])
    assert 0.0 <= t.f1 <= 1.0
    if t.tp + t.fp and t.tp + t.fn and t.tp:
        assert math.isclose(t.f1, 2 * t.precision * t.recall / (t.precision + t.recall))


def test_spread() -> None:
    s = spread([1.0, 2.0, 3.0])
    assert (s.mean, s.sd, s.low, s.high, s.n) == (2.0, 1.0, 1.0, 3.0, 3)
    assert spread([4.0]).sd == 0.0
    assert spread([]).n == 0
