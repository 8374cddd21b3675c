"""The report rules of ctxmem.decision, against enumeration of every outcome."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ctxmem.exceptions import ShapeError, ValidationError
from ctxmem.reasoning.decision import best_f1_set, cost_set, expected_f1, expected_f1_by_size

PROBS = st.lists(st.floats(0.0, 1.0), min_size=0, max_size=7)


def _f1(report: np.ndarray, gone: np.ndarray) -> float:
    k, g, tp = int(report.sum()), int(gone.sum()), int((report & gone).sum())
    return 1.0 if k + g == 0 else 2.0 * tp / (k + g)


def _brute_expected_f1(p: np.ndarray, report: np.ndarray) -> float:
    total = 0.0
    for outcome in itertools.product([False, True], repeat=p.shape[0]):
        gone = np.array(outcome, dtype=bool)
        weight = float(np.prod(np.where(gone, p, 1.0 - p)))
        total += weight * _f1(report, gone)
    return total


@settings(max_examples=150)
@given(p=PROBS, bits=st.integers(0, 2**7 - 1))
def test_expected_f1_is_the_average_over_outcomes(p: list[float], bits: int) -> None:
    arr = np.array(p)
    report = np.array([(bits >> i) & 1 == 1 for i in range(arr.shape[0])], dtype=bool)
    assert expected_f1(arr, report) == pytest.approx(_brute_expected_f1(arr, report), abs=1e-12)


def _brute_every_set(p: np.ndarray, past_tp: float = 0.0, past_total: float = 0.0) -> np.ndarray:
    """The expected (pooled) F1 of every report, entry ``bits`` for the report of the items
    whose bit is set: the average over all 2**n outcomes of :func:`_brute_expected_f1` and
    :func:`_brute_pooled`, for all 2**n reports at once (one matrix of reports x outcomes)."""
    n = p.shape[0]
    sets = (np.arange(2**n)[:, None] >> np.arange(n)) & 1  # (2**n, n): reports and outcomes
    weights = np.prod(np.where(sets == 1, p, 1.0 - p), axis=1)  # P(outcome)
    tp = sets @ sets.T  # [report, outcome]: items both reported and gone
    size = sets.sum(axis=1)
    den = past_total + size[:, None] + size[None, :]
    f1 = np.where(den == 0, 1.0, 2.0 * (past_tp + tp) / np.where(den == 0, 1.0, den))
    return f1 @ weights


def _bits(report: np.ndarray) -> int:
    return sum(1 << i for i in range(report.shape[0]) if report[i])


@settings(max_examples=60)
@given(p=PROBS)
def test_the_best_set_beats_every_other_set(p: list[float]) -> None:
    arr = np.array(p)
    best = best_f1_set(arr)
    value = _brute_expected_f1(arr, best)
    every = _brute_every_set(arr)  # every report set, all 2**n of them
    assert every[_bits(best)] == pytest.approx(value, abs=1e-12)  # the two brute forces agree
    assert np.all(every <= value + 1e-12)


@settings(max_examples=100)
@given(p=PROBS)
def test_every_size_is_the_top_k(p: list[float]) -> None:
    arr = np.array(p)
    order, values = expected_f1_by_size(arr)
    assert values.shape == (arr.shape[0] + 1,)
    assert np.all(np.diff(arr[order]) <= 0)
    for k in range(arr.shape[0] + 1):
        report = np.zeros(arr.shape[0], dtype=bool)
        report[order[:k]] = True
        assert values[k] == pytest.approx(expected_f1(arr, report), abs=1e-12)


def test_the_best_set_reports_nothing_when_nothing_is_likely_gone() -> None:
    assert not best_f1_set([0.01, 0.02, 0.03]).any()
    assert best_f1_set([0.99, 0.98]).all()
    assert best_f1_set([]).shape == (0,)


def test_the_cut_depends_on_the_household() -> None:
    """An item at P(gone) 0.3 is left out beside unlikely or likely losses, reported among
    many uncertain ones (where F1 rewards recall): no single threshold does that."""
    assert not best_f1_set([0.3, 0.01, 0.01, 0.01])[0]
    assert not best_f1_set([0.3, 0.95, 0.9, 0.85])[0]
    assert best_f1_set([0.3] + [0.2] * 6).all()


@settings(max_examples=100)
@given(p=PROBS, fa=st.floats(0.01, 100), miss=st.floats(0.01, 100))
def test_the_cost_rule_minimises_expected_cost(p: list[float], fa: float, miss: float) -> None:
    arr = np.array(p)
    chosen = cost_set(arr, false_alarm=fa, miss=miss)
    cost = np.where(chosen, (1 - arr) * fa, arr * miss)
    assert np.all(cost <= np.minimum((1 - arr) * fa, arr * miss) + 1e-12)


def test_bad_input_is_refused() -> None:
    with pytest.raises(ValidationError, match="'p' parameter of best_f1_set must be probabilities"):
        best_f1_set([0.5, 1.5])
    with pytest.raises(ShapeError, match="'p' parameter of expected_f1_by_size"):
        expected_f1_by_size([[0.5]])
    with pytest.raises(ValidationError, match="'report' parameter of expected_f1"):
        expected_f1([0.5, 0.5], [1, 0])
    with pytest.raises(ValidationError, match="'false_alarm' parameter of cost_set"):
        cost_set([0.5], false_alarm=0)
    with pytest.raises(ValidationError, match="'p' parameter of cost_set"):
        cost_set([np.nan])


def _brute_pooled(p: np.ndarray, report: np.ndarray, past_tp: float, past_total: float) -> float:
    total = 0.0
    for outcome in itertools.product([False, True], repeat=p.shape[0]):
        gone = np.array(outcome, dtype=bool)
        weight = float(np.prod(np.where(gone, p, 1.0 - p)))
        k, g, tp = int(report.sum()), int(gone.sum()), int((report & gone).sum())
        den = past_total + k + g
        total += weight * (1.0 if den == 0 else 2.0 * (past_tp + tp) / den)
    return total


PAST = st.tuples(st.floats(0.0, 20.0), st.floats(0.0, 20.0)).map(lambda t: (t[0], 2 * t[0] + t[1]))


@settings(max_examples=60)
@given(p=PROBS, past=PAST, bits=st.integers(0, 2**7 - 1))
def test_pooled_expected_f1_is_the_average_over_outcomes(
    p: list[float], past: tuple[float, float], bits: int
) -> None:
    arr = np.array(p)
    report = np.array([(bits >> i) & 1 == 1 for i in range(arr.shape[0])], dtype=bool)
    got = expected_f1(arr, report, past_tp=past[0], past_total=past[1])
    assert got == pytest.approx(_brute_pooled(arr, report, *past), abs=1e-12)


@settings(max_examples=40)
@given(p=PROBS, past=PAST)
def test_the_best_pooled_set_beats_every_other_set(
    p: list[float], past: tuple[float, float]
) -> None:
    arr = np.array(p)
    best = best_f1_set(arr, past_tp=past[0], past_total=past[1])
    value = _brute_pooled(arr, best, *past)
    every = _brute_every_set(arr, *past)  # every report set, all 2**n of them
    assert every[_bits(best)] == pytest.approx(value, abs=1e-12)  # the two brute forces agree
    assert np.all(every <= value + 1e-12)


def test_a_poorer_record_lowers_the_cut() -> None:
    p = np.array([0.9, 0.45, 0.3, 0.05])
    good = best_f1_set(p, past_tp=95.0, past_total=200.0)  # pooled F1 0.95 so far
    poor = best_f1_set(p, past_tp=40.0, past_total=200.0)  # pooled F1 0.40 so far
    assert good.tolist() == [True, False, False, False]
    assert poor.tolist() == [True, True, True, False]  # p > about 0.4 / 2


@pytest.mark.parametrize(
    ("past_tp", "past_total", "match"),
    [
        (-1.0, 0.0, "past_tp"),
        (1.0, 1.0, "past_total.*at least 2 \\* past_tp"),
        ("x", 1.0, "past_tp"),
    ],
)
def test_a_bad_record_is_refused(past_tp: object, past_total: object, match: str) -> None:
    with pytest.raises(ValidationError, match=match):
        best_f1_set([0.5], past_tp=past_tp, past_total=past_total)  # type: ignore[arg-type]
