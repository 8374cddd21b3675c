"""Which items to report, given each one's probability of being gone.

A reasoner ends with P(gone) for every habitually used item. A fixed threshold
on it is not a decision rule: the best cut for a household that loses one item a
week is not the best for one that loses eight. This module turns the
probabilities into a reported set by an objective instead:

- :func:`best_f1_set` maximises the *expected* F1 of the report under the
  probabilities, items taken as independent. For independent items the optimum
  is the k most probable for some k (Jansche 2007; Ye, Chai, Lee & Chieu 2012),
  and :func:`expected_f1` computes the expectation of every such k exactly from
  the Poisson-binomial distributions of the gone items inside and outside the
  set, in O(n³) for n items;
- :func:`cost_set` minimises the expected cost when a false alarm costs
  ``false_alarm`` and a forgotten item costs ``miss``: report an item when
  P(gone) · miss > (1 − P(gone)) · false_alarm.

F1 of an empty report when nothing is gone is taken as 1 (nothing to remind,
nothing reminded), and 0 when something is gone.

F1 pooled over many reports — the sums of true positives, false alarms and misses
of every report, as a household's record over weeks is scored — is not the mean of
the reports' F1. ``past_tp`` and ``past_total`` give the functions the reports
before this one (their expected true positives, and their 2·tp + fp + fn): the
expectation is then of the pooled F1, 2 (past_tp + a) / (past_total + k + a + b)
for a report of k items of which a are gone, b gone items left out. Adding an item
of probability p then pays when p exceeds about half the pooled F1 (Lipton, Elkan
& Naryanaswamy 2014), so a household whose record is poor is reminded of items
less certainly gone, and one with a good record only of near-certain ones.

References
----------
.. [1] M. Jansche, "A Maximum Expected Utility Framework for Binary Sequence
   Labeling", ACL 2007.
.. [2] N. Ye, K. M. A. Chai, W. S. Lee, H. L. Chieu, "Optimizing F-measures: A
   Tale of Two Approaches", ICML 2012.
.. [3] Z. C. Lipton, C. Elkan, B. Naryanaswamy, "Optimal Thresholding of
   Classifiers to Maximize F1 Measure", ECML PKDD 2014.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ctxmem._typing import BoolArray, FloatArray, IntArray
from ctxmem._validation import as_float_array, check_number, must
from ctxmem.exceptions import ValidationError

__all__ = ["best_f1_set", "cost_set", "expected_f1", "expected_f1_by_size"]


def _check_p(p: Any, owner: str) -> FloatArray:
    arr = as_float_array(p, "p", owner, ndim=1)
    if ((arr < 0) | (arr > 1)).any():
        raise ValidationError(must("p", owner, "probabilities in [0, 1]", p))
    return arr


def _poisson_binomial_prefixes(p: FloatArray) -> list[FloatArray]:
    """dist[k][a] = P(a of the first k items are gone), k = 0 … n."""
    dist = [np.ones(1)]
    for pi in p:
        prev = dist[-1]
        nxt = np.zeros(prev.shape[0] + 1)
        nxt[:-1] += prev * (1.0 - pi)
        nxt[1:] += prev * pi
        dist.append(nxt)
    return dist


def _check_past(past_tp: Any, past_total: Any, owner: str) -> tuple[float, float]:
    tp = check_number(past_tp, "past_tp", owner, low=0.0)
    total = check_number(past_total, "past_total", owner, low=0.0)
    if total < 2.0 * tp:
        raise ValidationError(
            must("past_total", owner, f"at least 2 * past_tp = {2.0 * tp!r}", past_total)
        )
    return tp, total


def _by_size(
    p: FloatArray, past_tp: float = 0.0, past_total: float = 0.0
) -> tuple[IntArray, FloatArray]:
    """The items by decreasing P(gone), and the expected F1 of each top-k report, k = 0 … n."""
    n = p.shape[0]
    order: IntArray = np.argsort(-p, kind="stable")
    q = p[order]
    inside = _poisson_binomial_prefixes(q)
    outside = _poisson_binomial_prefixes(q[::-1])[::-1]  # outside[k]: items k … n-1
    values = np.array(
        [_expected_f1(inside[k], outside[k], past_tp, past_total) for k in range(n + 1)]
    )
    return order, values


def _expected_f1(
    inside: FloatArray, outside: FloatArray, past_tp: float = 0.0, past_total: float = 0.0
) -> float:
    """E[F1] of a report of k = len(inside) - 1 items from the distributions of the gone.

    ``inside[a]``: P(a reported items are gone); ``outside[b]``: P(b others are gone).
    F1 = 2 (past_tp + a) / (past_total + k + a + b), and 1 where that is 0 / 0.
    """
    k = inside.shape[0] - 1
    a = np.arange(k + 1, dtype=np.float64)[:, None]
    b = np.arange(outside.shape[0], dtype=np.float64)[None, :]
    num = 2.0 * (past_tp + a)
    den = past_total + k + a + b
    f1 = np.divide(num, den, out=np.ones(np.broadcast_shapes(num.shape, den.shape)), where=den > 0)
    return float(inside @ f1 @ outside)


def expected_f1_by_size(
    p: Any, *, past_tp: float = 0.0, past_total: float = 0.0
) -> tuple[IntArray, FloatArray]:
    """Expected F1 of reporting the k most probable items, for every k = 0 … n.

    Parameters
    ----------
    p : array-like, shape (n,)
        P(gone) of each item, in [0, 1], items independent.
    past_tp, past_total : float, default 0
        The reports before this one, for the pooled F1 (see the module's notes):
        their true positives and their 2·tp + fp + fn (expected or counted).

    Returns
    -------
    order : IntArray, shape (n,)
        The items by decreasing probability (ties in their given order).
    values : FloatArray, shape (n + 1,)
        ``values[k]``: the expected F1 of reporting ``order[:k]``.

    Examples
    --------
    >>> order, values = expected_f1_by_size([0.1, 0.9])
    >>> order.tolist(), values.round(4).tolist()
    ([1, 0], [0.09, 0.87, 0.6367])
    """
    owner = "expected_f1_by_size"
    return _by_size(_check_p(p, owner), *_check_past(past_tp, past_total, owner))


def expected_f1(p: Any, report: Any, *, past_tp: float = 0.0, past_total: float = 0.0) -> float:
    """Expected F1 of reporting the items where ``report`` is True.

    Parameters
    ----------
    p : array-like, shape (n,)
        P(gone) of each item, in [0, 1], items independent.
    report : array-like of bool, shape (n,)
    past_tp, past_total : float, default 0
        The reports before this one, for the pooled F1 (see :func:`expected_f1_by_size`).

    Examples
    --------
    >>> round(expected_f1([0.5, 0.5], [True, False]), 4)
    0.4167
    """
    owner = "expected_f1"
    arr = _check_p(p, owner)
    past = _check_past(past_tp, past_total, owner)
    mask = np.asarray(report)
    if mask.shape != arr.shape or mask.dtype != np.bool_:
        raise ValidationError(must("report", owner, f"a bool array of shape {arr.shape}", report))
    inside = _poisson_binomial_prefixes(arr[mask])[-1]
    outside = _poisson_binomial_prefixes(arr[~mask])[-1]
    return _expected_f1(inside, outside, *past)


def best_f1_set(p: Any, *, past_tp: float = 0.0, past_total: float = 0.0) -> BoolArray:
    """The report of highest expected F1 (the fewest items among equally good ones).

    Parameters
    ----------
    p : array-like, shape (n,)
        P(gone) of each item, in [0, 1], items independent.
    past_tp, past_total : float, default 0
        The reports before this one, for the pooled F1 (see :func:`expected_f1_by_size`).

    Returns
    -------
    BoolArray, shape (n,)

    Examples
    --------
    >>> best_f1_set([0.9, 0.2, 0.6, 0.05]).tolist()
    [True, False, True, False]

    After a poor record (1 true positive in a pool of 2·tp + fp + fn = 6) the item at
    0.4 is worth reporting too:

    >>> best_f1_set([0.9, 0.2, 0.4, 0.05], past_tp=1.0, past_total=6.0).tolist()
    [True, False, True, False]
    """
    owner = "best_f1_set"
    arr = _check_p(p, owner)
    order, values = _by_size(arr, *_check_past(past_tp, past_total, owner))
    k = int(np.argmax(values >= values.max() - 1e-12))
    out = np.zeros(arr.shape[0], dtype=np.bool_)
    out[order[:k]] = True
    return out


def cost_set(p: Any, false_alarm: float = 1.0, miss: float = 1.0) -> BoolArray:
    """The report of least expected cost: P(gone) · miss > (1 − P(gone)) · false_alarm.

    Parameters
    ----------
    p : array-like, shape (n,)
        P(gone) of each item, in [0, 1].
    false_alarm, miss : float
        The cost of reminding of an item that is not gone, and of not reminding
        of one that is (positive; only their ratio matters).

    Examples
    --------
    >>> cost_set([0.1, 0.3, 0.8], false_alarm=1.0, miss=3.0).tolist()
    [False, True, True]
    """
    owner = "cost_set"
    arr = _check_p(p, owner)
    fa = check_number(false_alarm, "false_alarm", owner, low=0.0, low_inclusive=False)
    ms = check_number(miss, "miss", owner, low=0.0, low_inclusive=False)
    out: BoolArray = arr * ms > (1.0 - arr) * fa
    return out
