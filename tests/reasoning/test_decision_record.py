"""The F1 rules with a record of earlier reports (the pooled F1): every entry point takes
the record into account, and the record is checked."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ctxmem.exceptions import ValidationError
from ctxmem.reasoning.decision import best_f1_set, cost_set, expected_f1, expected_f1_by_size

PROBS = st.lists(st.floats(0.0, 1.0), min_size=0, max_size=6)
#: (past_tp, past_total) with past_total >= 2 past_tp, as a record always is.
RECORDS = st.tuples(st.floats(0.0, 20.0), st.floats(0.0, 20.0)).map(
    lambda t: (t[0], 2 * t[0] + t[1])
)


@settings(max_examples=60)
@given(p=PROBS, record=RECORDS)
def test_every_size_is_valued_with_the_record(p: list[float], record: tuple[float, float]) -> None:
    arr = np.array(p)
    tp, total = record
    order, values = expected_f1_by_size(arr, past_tp=tp, past_total=total)
    for k in range(arr.shape[0] + 1):
        report = np.zeros(arr.shape[0], dtype=bool)
        report[order[:k]] = True
        assert values[k] == pytest.approx(
            expected_f1(arr, report, past_tp=tp, past_total=total), abs=1e-12
        )
    best = best_f1_set(arr, past_tp=tp, past_total=total)
    assert int(best.sum()) == int(np.argmax(values >= values.max() - 1e-12))


def test_a_record_changes_the_values() -> None:
    _, alone = expected_f1_by_size([0.5, 0.2])
    order, pooled = expected_f1_by_size([0.5, 0.2], past_tp=3.0, past_total=10.0)
    assert order.tolist() == [0, 1]
    # nothing reported: F1 = 2 * 3 / (10 + b) for b items gone
    assert pooled[0] == pytest.approx(0.4 * 6 / 10 + 0.5 * 6 / 11 + 0.1 * 6 / 12)
    assert alone[0] == pytest.approx(0.4)  # F1 1 only when nothing is gone
    assert not np.allclose(alone, pooled)
    assert expected_f1([0.5], [False], past_tp=3.0, past_total=10.0) == pytest.approx(
        0.5 * 0.6 + 0.5 * 6 / 11
    )


def test_an_empty_record_is_the_report_alone() -> None:
    p = np.array([0.7, 0.1, 0.4])
    a, b = expected_f1_by_size(p), expected_f1_by_size(p, past_tp=0.0, past_total=0.0)
    np.testing.assert_array_equal(a[1], b[1])
    np.testing.assert_array_equal(best_f1_set(p), best_f1_set(p, past_tp=0.0, past_total=0.0))


def test_the_best_set_is_the_fewest_items_among_equally_good_ones() -> None:
    # an item surely gone and one surely not: reporting the second adds nothing but a miss
    assert best_f1_set([1.0, 0.0]).tolist() == [True, False]
    # nothing can be gone: the empty report is perfect
    assert best_f1_set([0.0, 0.0]).tolist() == [False, False]
    order, values = expected_f1_by_size([0.0, 0.0])
    assert values.tolist() == [1.0, 0.0, 0.0] and order.tolist() == [0, 1]


def test_ties_keep_the_given_order() -> None:
    order, _ = expected_f1_by_size([0.3, 0.6, 0.3, 0.6])
    assert order.tolist() == [1, 3, 0, 2]
    assert best_f1_set([0.6, 0.6, 0.6])[0]
    # a household of many items, many of them alike
    p = np.random.default_rng(0).choice([0.05, 0.3, 0.6, 0.9], 60)
    order, _ = expected_f1_by_size(p)
    assert order.tolist() == sorted(range(60), key=lambda i: (-p[i], i))


@pytest.mark.parametrize(
    ("tp", "total", "match"),
    [
        (-0.5, 1.0, "'past_tp' parameter of expected_f1_by_size must be a number in \\[0, inf\\)"),
        (0.0, -1.0, "'past_total' parameter of expected_f1_by_size must be a number in \\[0,"),
        (2.0, 3.9, "'past_total' .* must be at least 2 \\* past_tp = 4.0. Got 3.9"),
    ],
)
def test_every_entry_point_checks_the_record(tp: float, total: float, match: str) -> None:
    with pytest.raises(ValidationError, match=match):
        expected_f1_by_size([0.5], past_tp=tp, past_total=total)
    with pytest.raises(ValidationError, match=match.replace("expected_f1_by_size", "expected_f1")):
        expected_f1([0.5], [True], past_tp=tp, past_total=total)
    assert expected_f1([0.5], [True], past_tp=2.0, past_total=4.0) == pytest.approx(
        0.5 * 6 / 6 + 0.5 * 4 / 5
    )


def test_the_cost_rule_weighs_misses_against_false_alarms() -> None:
    p = [0.2, 0.25, 0.5, 0.6, 0.9]
    assert cost_set(p).tolist() == [False, False, False, True, True]  # equal costs: P > 1/2
    assert cost_set(p, false_alarm=1.0, miss=3.0).tolist() == [False, False, True, True, True]
    assert cost_set(p, false_alarm=3.0, miss=1.0).tolist() == [False, False, False, False, True]
    # at miss = 4 false alarms, P = 0.2 costs the same either way: not reported
    assert cost_set(p, false_alarm=1.0, miss=4.0).tolist() == [False, True, True, True, True]
    with pytest.raises(ValidationError, match="'miss' parameter of cost_set"):
        cost_set(p, miss=0.0)
    with pytest.raises(ValidationError, match="'p' parameter of expected_f1 must be"):
        expected_f1([-0.1], [True])
