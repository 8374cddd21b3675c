"""Predicting missing items: the algebra of the paper's §II-F and its reasoners.

The algebra
-----------
For an LV ``x`` (``d`` object dimensions, ``x >= 0``), SUSTAIN centroids
``c_i`` (``k`` clusters) and attention tunings ``λ_j > 0``:

1. ``μ_ji = x_j − c_ij`` and ``z_j^i = exp(λ_j μ_ji)``;
2. clamp ``z_j^i ← 0`` where ``z_j^i ≥ 1`` — i.e. where ``μ_ji ≥ 0``: an item
   seen at least as strongly as the cluster holds it, or held by neither, is
   not missing (the paper's "> 1" would count both as missing);
3. ``v_j = (1/k) Σ_i z_j^i``, the *prediction LV*;
4. over a window ``x_1 … x_N``: ``V_j = Π_t v_tj``; item ``j`` is missing iff
   no factor is zero. The product is never formed: per dimension we count the
   zero factors and sum the logs of the others, and report the geometric mean
   ``exp(mean_t log v_tj)`` as the item's *strength*.

Two floating-point guards keep the exact statements true in float64:
``0 < z < 1`` exactly when ``x_j < c_ij``. Where ``λ μ`` is so close to zero
that ``exp`` rounds to 1, ``z`` is set to the largest double below 1; where it
underflows, ``log z`` is kept (the window works in logs) and the linear value
is floored at the smallest normal double, never 0.

For presence LVs (``x ∈ {0, 1}``, centroids in ``[0, 1]``) the rule reduces to
sets: missing = (items some cluster holds) − (items seen at least once).

References
----------
Ayub, Nehaniv, Dautenhahn, "Don't Forget to Buy Milk", §II-F, eq. (1).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any, Final, NamedTuple, Protocol, runtime_checkable

import numpy as np

from ctxmem._typing import BoolArray, FloatArray
from ctxmem._validation import as_float_array, check_in, check_int, check_number, must
from ctxmem.decision import best_f1_set, cost_set
from ctxmem.encoding import normalize_name
from ctxmem.exceptions import NotFittedError, ShapeError, ValidationError

if TYPE_CHECKING:
    from ctxmem.ltcm import LongTermMemory
    from ctxmem.stcm import Observation, ShortTermMemory

__all__ = [
    "REASONERS",
    "BeliefParams",
    "MissingItem",
    "MissingReport",
    "ProbabilisticReasoner",
    "ProductReasoner",
    "Reasoner",
    "day_transition",
    "log_missing_activation",
    "make_reasoner",
    "missing_activation",
    "observation_log_likelihood",
    "saturate_seen",
    "window_missing",
]

_BELOW_ONE = float(np.nextafter(1.0, 0.0))
_TINY = float(np.finfo(np.float64).tiny)


def _check_model(centroids: Any, lambdas: Any, owner: str) -> tuple[FloatArray, FloatArray]:
    c = as_float_array(centroids, "centroids", owner, ndim=2)
    if c.shape[0] == 0:
        raise ShapeError(must("centroids", owner, "an array with at least one cluster", c))
    lam = as_float_array(lambdas, "lambdas", owner, shape=(c.shape[1],))
    if (lam <= 0).any():
        raise ValidationError(must("lambdas", owner, "strictly positive", lam))
    return c, lam


def _log_z(x: FloatArray, c: FloatArray, lam: FloatArray) -> FloatArray:
    """``log z`` of eq. 1 after the clamp, shape (..., k, d); ``-inf`` where clamped to 0."""
    mu = x[..., None, :] - c  # (..., k, d)
    with np.errstate(invalid="ignore"):
        log_z = np.where(mu < 0, lam * mu, -np.inf)
    # exp(log_z) must stay below 1 where mu < 0: cap at log of the largest double below 1.
    return np.minimum(log_z, np.log(_BELOW_ONE))


def _log_mean_exp(log_z: FloatArray, axis: int) -> FloatArray:
    """``log mean exp`` along ``axis``, ``-inf`` where every term is ``-inf``."""
    peak = np.max(log_z, axis=axis, keepdims=True)
    finite_peak = np.where(np.isfinite(peak), peak, 0.0)
    with np.errstate(divide="ignore"):
        out = np.log(np.mean(np.exp(log_z - finite_peak), axis=axis)) + np.squeeze(
            finite_peak, axis=axis
        )
    return np.where(np.isfinite(np.squeeze(peak, axis=axis)), out, -np.inf)


def log_missing_activation(x: Any, centroids: Any, lambdas: Any) -> FloatArray:
    """``log v`` of the prediction LV, shape (d,); ``-inf`` where ``v = 0``.

    Same arguments as :func:`missing_activation`. Exact where ``v`` itself
    would underflow, so long windows can be summed in logs.
    """
    owner = "log_missing_activation"
    c, lam = _check_model(centroids, lambdas, owner)
    xv = as_float_array(x, "x", owner, shape=(c.shape[1],), nonnegative=True)
    return _log_mean_exp(_log_z(xv, c, lam), axis=0)


def missing_activation(x: Any, centroids: Any, lambdas: Any) -> FloatArray:
    """The prediction LV ``v`` of one input LV (eq. 1, clamp, mean over clusters).

    Parameters
    ----------
    x : array of shape (d,)
        Non-negative input LV.
    centroids : array of shape (k, d)
        Cluster positions over the object dimensions (``k >= 1``).
    lambdas : array of shape (d,)
        Attention tunings, strictly positive.

    Returns
    -------
    v : array of shape (d,)
        ``0 <= v_j < 1``; ``v_j > 0`` exactly when ``x_j < c_ij`` for some cluster.

    Raises
    ------
    ShapeError, ValidationError
        Wrong ranks or shapes; NaN or infinite values; negative ``x``; ``λ <= 0``.

    Examples
    --------
    >>> missing_activation([1.0, 0.0, 0.0], [[1.0, 1.0, 0.0]], [1.0, 2.0, 1.0])
    array([0.        , 0.13533528, 0.        ])
    """
    log_v = log_missing_activation(x, centroids, lambdas)
    return np.where(np.isfinite(log_v), np.maximum(np.exp(log_v), _TINY), 0.0)


def window_missing(lvs: Any, centroids: Any, lambdas: Any) -> tuple[BoolArray, FloatArray]:
    """Which items are missing over a window of LVs (the product rule, in logs).

    Parameters
    ----------
    lvs : array of shape (N, d)
        The window's LVs (``N >= 0``).
    centroids : array of shape (k, d)
    lambdas : array of shape (d,)

    Returns
    -------
    missing : bool array of shape (d,)
        ``True`` where every prediction LV of the window is non-zero and some
        cluster holds the item. With ``N = 0`` every item some cluster holds is
        missing: nothing was seen.
    strength : float array of shape (d,)
        ``exp(mean_t log v_tj)`` where missing (``1.0`` for an empty window), else 0.

    Examples
    --------
    >>> c = [[1.0, 1.0, 0.0]]
    >>> window_missing([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]], c, [1.0, 1.0, 1.0])[0]
    array([False,  True, False])
    """
    owner = "window_missing"
    c, lam = _check_model(centroids, lambdas, owner)
    x = as_float_array(lvs, "lvs", owner, shape=(None, c.shape[1]), nonnegative=True)
    held: BoolArray = np.any(c > 0, axis=0)
    if x.shape[0] == 0:
        return held.copy(), np.where(held, 1.0, 0.0)
    # One (N, k, d) block at most ~8M doubles at a time, so 100 000 LVs stay cheap.
    step = max(1, 8_000_000 // max(1, c.size))
    zeros = np.zeros(c.shape[1], dtype=np.int64)
    log_sum = np.zeros(c.shape[1])
    for start in range(0, x.shape[0], step):
        log_v = _log_mean_exp(_log_z(x[start : start + step], c, lam), axis=-2)  # (n, d)
        finite = np.isfinite(log_v)
        zeros += (~finite).sum(axis=0)
        log_sum += np.where(finite, log_v, 0.0).sum(axis=0)
    missing = (zeros == 0) & held
    strength = np.where(missing, np.exp(log_sum / x.shape[0]), 0.0)
    return missing, strength


def saturate_seen(lvs: Any, centroids: Any) -> FloatArray:
    """Seen is seen: raise every non-zero entry of ``lvs`` to the most any cluster holds.

    With count or confidence LVs, an item seen fewer times or at a lower
    confidence than it was taught with has ``0 < x_j < c_ij``, so eq. 1 gives
    it a non-zero factor and the product rule would report it missing although
    it was seen. The product reasoner applies this first, so that any detection
    zeroes the item's factor: ``x'_j = max(x_j, max_i c_ij)`` where ``x_j > 0``,
    ``x'_j = 0`` elsewhere. Presence LVs (``x ∈ {0, 1}``, centroids in [0, 1])
    are returned unchanged, bit for bit.

    Parameters
    ----------
    lvs : array of shape (N, d)
        Non-negative LVs.
    centroids : array of shape (k, d)

    Returns
    -------
    array of shape (N, d)

    Examples
    --------
    >>> saturate_seen([[0.4, 0.0], [1.0, 2.0]], [[0.9, 1.5]])
    array([[0.9, 0. ],
           [1. , 2. ]])
    """
    owner = "saturate_seen"
    c = as_float_array(centroids, "centroids", owner, ndim=2)
    x = as_float_array(lvs, "lvs", owner, shape=(None, c.shape[1]), nonnegative=True)
    top = c.max(axis=0) if c.shape[0] else np.zeros(c.shape[1])
    out: FloatArray = np.where(x > 0, np.maximum(x, top), x)
    return out


def _seen_in(
    views: Mapping[str, FloatArray], items: Sequence[str], labels: Sequence[str]
) -> dict[str, str]:
    """Items of ``items`` detected in some view: name -> the first context that shows it."""
    index = {name: j for j, name in enumerate(labels)}
    found: dict[str, str] = {}
    for context, lv in views.items():
        for name in items:
            j = index.get(name)
            if j is not None and j < len(lv) and lv[j] > 0:
                found.setdefault(name, context)
    return found


# -- reports -------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class MissingItem:
    """One item a reasoner believes gone from the patrolled contexts.

    Parameters
    ----------
    name : str
        The object category.
    strength : float
        How strongly the reasoner believes it: the product rule's geometric
        mean activation, or the probabilistic reasoner's probability.
    in_storage : bool
        A spare was seen in a storage context: fetch it, do not buy it.
    probability : float or None
        P(gone from the house), for reasoners that compute one.
    explanation : mapping
        Why: reasoner-specific, JSON-serialisable facts (last seen, expected
        contexts, informative visits, …).
    """

    name: str
    strength: float
    in_storage: bool = False
    probability: float | None = None
    explanation: Mapping[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable form."""
        return {
            "name": self.name,
            "strength": self.strength,
            "in_storage": self.in_storage,
            "probability": self.probability,
            "explanation": dict(self.explanation),
        }


@dataclass(frozen=True, slots=True)
class MissingReport:
    """What a reasoner concluded at the end of a day.

    ``missing`` holds the items to buy, ``in_storage`` those with a spare in
    storage; ``items`` the full records of both, strongest first.
    """

    day: int
    reasoner: str
    items: tuple[MissingItem, ...] = ()

    @property
    def missing(self) -> tuple[str, ...]:
        """Names of the items to buy."""
        return tuple(i.name for i in self.items if not i.in_storage)

    @property
    def in_storage(self) -> tuple[str, ...]:
        """Names of the missing items with a spare in a storage context."""
        return tuple(i.name for i in self.items if i.in_storage)

    def item(self, name: str) -> MissingItem | None:
        """The record of ``name`` (compared by normalised name), or ``None`` if not reported."""
        if not isinstance(name, str):
            return None
        key = normalize_name(name)
        return next((i for i in self.items if normalize_name(i.name) == key), None)

    def with_storage(self, found: Mapping[str, str]) -> MissingReport:
        """A copy where the items of ``found`` (name -> storage context) are in storage."""
        items = tuple(
            MissingItem(
                i.name,
                i.strength,
                True,
                i.probability,
                {**i.explanation, "spare_in": found[i.name]},
            )
            if i.name in found
            else i
            for i in self.items
        )
        return MissingReport(self.day, self.reasoner, items)

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable form."""
        return {
            "day": self.day,
            "reasoner": self.reasoner,
            "missing": list(self.missing),
            "in_storage": list(self.in_storage),
            "items": [i.to_dict() for i in self.items],
        }

    def __repr__(self) -> str:
        """One line per item, its explanation in words, at most 100 columns wide."""
        from ctxmem._html import report_text

        return report_text(self)

    def _repr_html_(self) -> str:
        """An HTML table for Jupyter (every name escaped)."""
        from ctxmem._html import report_html

        return report_html(self)


@runtime_checkable
class Reasoner(Protocol):
    """What the runtime needs of a missing-item reasoner.

    The runtime calls :meth:`bind` after the long-term memory learned,
    :meth:`observe` after every patrol view, :meth:`end_day` at every day
    boundary, :meth:`report` when the short-term memory is due, :meth:`spares`
    with one view (LV) of each storage context when a report has items — it
    returns which of ``items`` have a spare there (name -> storage context) — and
    :meth:`reset` after shopping.
    """

    name: str

    def bind(self, ltcm: LongTermMemory) -> None: ...

    def observe(self, observation: Observation) -> None: ...

    def end_day(self, day: int) -> None: ...

    def report(self, stcm: ShortTermMemory, day: int) -> MissingReport: ...

    def spares(self, views: Mapping[str, FloatArray], items: Sequence[str]) -> dict[str, str]: ...

    def reset(self) -> None: ...


class ProductReasoner:
    """The paper's reasoner: the product rule of :func:`window_missing` over the STCM window.

    It reasons over the clusters of the patrolled contexts: a storage context
    is never patrolled, so an item only storage holds would always look missing.

    Parameters
    ----------
    min_strength : float, default 0.0
        Report only items whose strength exceeds this (0 reproduces the paper).
    """

    name = "product"

    def __init__(self, min_strength: float = 0.0) -> None:
        if not 0.0 <= float(min_strength) < 1.0:
            raise ValidationError(
                must("min_strength", "ProductReasoner", "a number in [0, 1)", min_strength)
            )
        self.min_strength = float(min_strength)
        self._ltcm: LongTermMemory | None = None

    def bind(self, ltcm: LongTermMemory) -> None:
        """Reason over the clusters ``ltcm`` learned."""
        ltcm.check_learned("ProductReasoner.bind")
        self._ltcm = ltcm

    def observe(self, observation: Observation) -> None:
        """Nothing to do: the product rule reads the window at report time."""

    def end_day(self, day: int) -> None:
        """Nothing to do between days."""

    def reset(self) -> None:
        """Nothing is kept between reports."""

    def spares(self, views: Mapping[str, FloatArray], items: Sequence[str]) -> dict[str, str]:
        """The paper's storage check: an item is in storage if a storage view detects it."""
        return _seen_in(views, items, self._labels())

    def _labels(self) -> tuple[str, ...]:
        if self._ltcm is None:
            raise NotFittedError("ProductReasoner needs bind(ltcm) after learning first.")
        return self._ltcm.vocabulary.labels

    def report(self, stcm: ShortTermMemory, day: int) -> MissingReport:
        """Apply the product rule to the window that ends on ``day``."""
        check_int(day, "day", "ProductReasoner.report", low=0)
        if self._ltcm is None:
            raise NotFittedError("ProductReasoner.report needs bind(ltcm) after learning first.")
        ltcm = self._ltcm
        centroids, lambdas, contexts = ltcm.patrolled_model()
        d = centroids.shape[1]
        window = stcm.window_of(day)
        if not window:
            # No view since the last processing (the robot was off, or every visit failed):
            # the empty product would flag every item, yet nothing was seen gone.
            return MissingReport(day, self.name, ())
        lvs = stcm.lvs(day, size=d)
        # Seen is seen: a count or confidence below the taught one still zeroes the factor.
        missing, strength = window_missing(saturate_seen(lvs, centroids), centroids, lambdas)
        labels = ltcm.vocabulary.labels
        items = []
        for j in np.flatnonzero(missing & (strength > self.min_strength)):
            expected = sorted({contexts[i] for i in np.flatnonzero(centroids[:, j] > 0)})
            items.append(
                MissingItem(
                    labels[j],
                    float(strength[j]),
                    explanation={
                        "expected_in": expected,
                        "window": [stcm.window_start(day), day],
                        "observations": len(window),
                        "visits_to_expected": sum(o.context in expected for o in window),
                    },
                )
            )
        items.sort(key=lambda i: (-i.strength, i.name))
        return MissingReport(day, self.name, tuple(items))


# -- the probabilistic reasoner --------------------------------------------------------------


#: The rules a report may choose its items by (:attr:`BeliefParams.decision`).
DECISIONS: Final = ("threshold", "expected-f1", "pooled-f1", "cost")


@dataclass(frozen=True, slots=True)
class BeliefParams:
    """The probabilistic reasoner's model of the household and of perception.

    Parameters
    ----------
    prior_missing : float, default 0.05
        P(gone) of every item after learning and after each shopping (reset).
    run_out : float, default 0.10
        Per-day probability that a present item is used up.
    restock : float, default 0.02
        Per-day probability that a gone item comes back (put where it is expected).
    move : float, default 0.05
        Per-day probability that a present item is picked up and put down in a
        patrolled context drawn from the move destinations: uniform over the C patrolled
        contexts at first (its own included, so (C − 1)/C of these moves change where it
        is), then, with ``learn_moves``, where moved items have turned up.
    location_floor : float, default 0.05
        Share of the initial location belief spread uniformly over the patrolled
        contexts, so no context is ever ruled out for an item.
    detection_prior : tuple of 2 floats, default (2.0, 1.0)
        Beta prior (a, b) of an item's detection rate where it is (mean 2/3).
    false_detection_prior : tuple of 2 floats, default (0.5, 10.0)
        Beta prior (a, b) of an item's false-detection rate where it is not (mean ≈ 0.05).
    threshold : float, default 0.5
        An item is reported missing when P(gone) reaches it. The default reports an
        item when it is more likely gone than not: the cut of least expected cost when
        a false alarm and a miss cost the same (``decision="cost"`` with equal costs),
        so no figure is tuned into it. Lower values favour recall, higher ones fewer
        false alarms. On tuning seeds (1000 up, disjoint from the seeds 0-99 the docs
        report on) with the active patrol it has a higher F1 and fewer false alarms
        than 0.45 on each of the paper's three experiments; over the nine shipped
        scenarios about an eighth fewer false alarms at a mean F1 0.006 lower (lower
        on the noisy detector, where 0.45 does better).
        ``benchmarks/threshold_sweep.py`` and ``benchmarks/decision_rules.py
        --households`` print the trade-offs.
    learn_rates : bool, default True
        Refine the detection rates with the patrol views, not only the few taught
        views: at the end of each day, each view counts with the weight
        P(the item was there | all seen that day). Shopping (reset)
        keeps what was learned about perception; a new bind starts again.
    learn_false_rates : bool, default False
        Refine the false-detection rates with the patrol views too (with
        ``learn_rates``): each view counts toward an item's false-detection rate with
        the weight P(the item was not in the viewed context | all seen that day). The
        taught views alone underestimate the rate of a detector that sees phantoms
        (about half of it on the noisy household), and this brings the estimate close
        to the detector's; on the shipped households it did not make the reminders
        better (``docs/households.md``), so it is off by default.
    learn_run_out : bool, default True
        Learn the household's own ``run_out`` from the beliefs (an online EM): the
        expected run-outs since bind (each shopping period's growth of Σ P(gone) from
        ``prior_missing``, plus ``restock`` × the item-days gone) over the expected
        item-days present, counted a day at a time, with ``run_out_pooling`` item-days
        of ``run_out`` as the prior. An item never seen adds its prior's expectation to
        both and so does not move the estimate. A household that loses one item a week
        then stops expecting ten, and reminds less of items merely unseen: over the
        nine shipped scenarios it cut the false alarms by about a sixth at the same F1
        (``docs/households.md``).
    run_out_pooling : float, default 60
        Pseudo item-days of ``run_out`` in that estimate.
    learn_move_rate : bool, default False
        Learn the household's own ``move`` rate, as ``learn_run_out`` does the run-out
        rate: each day's expected moves given what the day's views showed (a one-day
        lag smoother: P(a move in the night before | the beliefs before it and the
        day's views)) over the expected item-days present, with ``move_pooling``
        item-days of ``move`` as the prior.
    move_pooling : float, default 60
        Pseudo item-days of ``move`` in that estimate.
    learn_moves : bool, default True
        Learn where moved items go (with ``learn_rates``): detections of items away from
        their home contexts, weighed by the belief, turn the uniform move destination
        into the household's own.
    item_pooling, context_pooling, false_pooling : float, default 30, 30 and 20
        Pseudo-views that pull each item's detection rate toward the rate pooled over
        all items, each item's rate in a context toward the item's, and each item's
        false-detection rate toward the pooled one: perception's reliability is mostly
        shared, and five taught views per context say little about one item.
    spare_prior : float, default 0.9
        P(a spare is in a storage context) for an item taught there (0.02 for any
        other item) after each shopping (reset), before the storage views since.
    spare_run_out : float, default 0.1
        Per-day probability that a spare in storage is used up. Between two looks
        into storage the belief that a spare is there decays by ``1 − spare_run_out``
        a day, so a spare seen on Monday is not taken for granted on Saturday after
        looks that missed it.
    detection_rate, false_detection_rate : float, optional
        Override the rates estimated from the taught views for every item.
    decision : {"threshold", "expected-f1", "pooled-f1", "cost"}, default "threshold"
        How a report chooses its items from their P(gone): those reaching
        ``threshold``; the set of highest expected F1 of this report under the beliefs
        (:func:`ctxmem.decision.best_f1_set`); the set of highest expected F1 pooled
        with the reports before it since :meth:`~ProbabilisticReasoner.bind` (their
        expected true positives and misses, as a household's record is scored); or
        the set of least expected cost, P(gone) · ``miss_cost`` > (1 − P(gone)) ·
        ``false_alarm_cost`` (:func:`ctxmem.decision.cost_set`). The active patrol
        aims its visits at the same cut: ``threshold``, the cost ratio's
        ``false_alarm_cost / (false_alarm_cost + miss_cost)``, or half the expected F1
        of the reports so far for the F1 rules (the F1-optimal cut, Lipton et al. 2014).
    false_alarm_cost, miss_cost : float, default 1.0
        The costs of ``decision="cost"``: reminding of an item that is there, and
        not reminding of one that is gone (positive; only their ratio matters).
    """

    prior_missing: float = 0.05
    run_out: float = 0.10
    restock: float = 0.02
    move: float = 0.05
    location_floor: float = 0.05
    detection_prior: tuple[float, float] = (2.0, 1.0)
    false_detection_prior: tuple[float, float] = (0.5, 10.0)
    threshold: float = 0.5
    learn_rates: bool = True
    learn_false_rates: bool = False
    learn_run_out: bool = True
    run_out_pooling: float = 60.0
    learn_move_rate: bool = False
    move_pooling: float = 60.0
    learn_moves: bool = True
    item_pooling: float = 30.0
    context_pooling: float = 30.0
    false_pooling: float = 20.0
    spare_prior: float = 0.9
    spare_run_out: float = 0.1
    detection_rate: float | None = None
    false_detection_rate: float | None = None
    decision: str = "threshold"
    false_alarm_cost: float = 1.0
    miss_cost: float = 1.0

    def __post_init__(self) -> None:
        owner = "BeliefParams"
        check_in(self.decision, "decision", owner, DECISIONS)
        for name in ("false_alarm_cost", "miss_cost"):
            check_number(getattr(self, name), name, owner, low=0.0, low_inclusive=False)
        for name in ("prior_missing", "threshold", "spare_prior"):  # open interval (0, 1)
            check_number(
                getattr(self, name),
                name,
                owner,
                low=0.0,
                high=1.0,
                low_inclusive=False,
                high_inclusive=False,
            )
        for name in ("run_out", "restock", "move", "spare_run_out"):
            check_number(getattr(self, name), name, owner, low=0.0, high=1.0, high_inclusive=False)
        check_number(
            self.location_floor, "location_floor", owner, low=0.0, high=1.0, low_inclusive=False
        )
        for name in (
            "item_pooling",
            "context_pooling",
            "false_pooling",
            "run_out_pooling",
            "move_pooling",
        ):
            check_number(getattr(self, name), name, owner, low=0.0)
        for name in ("detection_prior", "false_detection_prior"):
            pair = getattr(self, name)
            if not (isinstance(pair, tuple) and len(pair) == 2):
                raise ValidationError(must(name, owner, "a pair (a, b) of positive numbers", pair))
            for v in pair:
                check_number(v, name, owner, low=0.0, low_inclusive=False)
        for name in ("detection_rate", "false_detection_rate"):
            value = getattr(self, name)
            if value is not None:
                check_number(
                    value, name, owner, low=0.0, high=1.0, low_inclusive=False, high_inclusive=False
                )
        for name in (
            "learn_rates",
            "learn_false_rates",
            "learn_run_out",
            "learn_move_rate",
            "learn_moves",
        ):
            if not isinstance(getattr(self, name), bool):
                raise ValidationError(must(name, owner, "a bool", getattr(self, name)))
        if (
            self.detection_rate is not None
            and self.false_detection_rate is not None
            and self.detection_rate <= self.false_detection_rate
        ):
            raise ValidationError(
                must("detection_rate", owner, "above false_detection_rate", self.detection_rate)
            )


def _logsumexp(a: FloatArray, axis: int) -> FloatArray:
    peak = np.max(a, axis=axis, keepdims=True)
    peak = np.where(np.isfinite(peak), peak, 0.0)
    with np.errstate(divide="ignore"):
        out: FloatArray = np.log(np.sum(np.exp(a - peak), axis=axis)) + np.squeeze(peak, axis)
    return out


def _entropy(p: FloatArray) -> FloatArray:
    """Binary entropy in bits, 0 at p in {0, 1}."""
    q = np.clip(p, 1e-300, 1.0)
    r = np.clip(1.0 - p, 1e-300, 1.0)
    out: FloatArray = -(p * np.log2(q) + (1.0 - p) * np.log2(r))
    return out


def _shrunk(k: Any, n: Any, a: float, b: float) -> float:
    """Posterior mean of a rate with a Beta(a, b) prior after k successes in n trials."""
    return float((k + a) / (n + a + b))


def _shrunk_to(k: Any, n: Any, mean: Any, strength: float) -> FloatArray:
    """Posterior mean with a Beta prior of the given mean and ``strength`` pseudo-trials."""
    out: FloatArray = (k + strength * mean) / (n + strength)
    return out


def _expected_presence(
    views: Sequence[FloatArray],
    contexts: tuple[str, ...],
    centroids: FloatArray,
    lambdas: FloatArray,
    cluster_ctx: tuple[str, ...],
) -> FloatArray:
    """How strongly each context holds each item, shape (d, C), from the LTCM clusters.

    A context's clusters are averaged, each weighted by the share of the context's
    taught views it is nearest to (attention-weighted L1, SUSTAIN's metric). A
    cluster SUSTAIN recruited for one odd view (a phantom detection, a missed
    object) then weighs one view's worth, not as much as the context's main cluster.
    """
    d = centroids.shape[1]
    held = np.zeros((d, len(contexts)))
    for k, (ctx, x) in enumerate(zip(contexts, views, strict=True)):
        rows = [i for i, c in enumerate(cluster_ctx) if c == ctx]
        if not rows:
            continue
        mine = np.clip(centroids[rows], 0.0, 1.0)
        if len(x):
            dist = np.abs(x[:, None, :] - mine[None, :, :]) @ lambdas  # (n, r)
            wins = np.bincount(np.argmin(dist, axis=1), minlength=len(rows)).astype(np.float64)
        else:
            wins = np.ones(len(rows))
        held[:, k] = (wins / wins.sum()) @ mine
    return held


def observation_log_likelihood(
    detected: BoolArray, visited: int, p_detect: FloatArray, p_false: FloatArray
) -> FloatArray:
    """``log P(view | state)`` for every item and state, shape (n, 1 + C).

    State 0 is "gone from the patrolled contexts"; state ``1 + c`` is "in patrolled
    context c". In the visited context the item is detected with
    ``1 − (1 − p_detect)(1 − p_false)``; anywhere else, or when gone, only falsely,
    with ``p_false``. So a detection never favours "gone" and a miss never
    disfavours it: ``P(D=1 | there) ≥ P(D=1 | not there)``.

    Parameters
    ----------
    detected : bool array (n,)
    visited : int
        Index of the visited context among the C patrolled ones.
    p_detect : array (n, C)
        Detection rate of each item in each context, were it there.
    p_false : array (n,)
        False-detection rate of each item where it is not.
    """
    n_ctx = p_detect.shape[1]
    # Every column but the visited one holds the false-detection term: take the logs of
    # the (n,) rates once and repeat them, rather than of an (n, 1 + C) array.
    elsewhere = np.where(detected, np.log(p_false), np.log1p(-p_false))
    out: FloatArray = np.repeat(elsewhere[:, None], 1 + n_ctx, axis=1)
    here = 1.0 - (1.0 - p_detect[:, visited]) * (1.0 - p_false)
    out[:, 1 + visited] = np.where(detected, np.log(here), np.log1p(-here))
    return out


def day_transition(
    log_belief: FloatArray,
    days: int,
    params: BeliefParams,
    log_home: FloatArray,
    log_destination: FloatArray | None = None,
) -> FloatArray:
    """Advance beliefs (n, 1 + C) by ``days`` days of running out, restocking and moving.

    With P(gone) = g, P(in c) = b_c and ``home`` the initial location belief::

        g'   = g (1 − restock) + (1 − g) run_out
        b_c' = (1 − run_out) [(1 − move) b_c + move (1 − g) dest_c] + g restock home_c

    with ``dest`` where moved items go (``log_destination``, shape (C,), a distribution;
    uniform ``1 / C`` by default).

    P(gone) evolves on its own, whatever the locations: without evidence it drifts
    from the prior toward ``run_out / (run_out + restock)``, which is how old
    evidence fades. Nothing underflows: P(gone), P(present) and the locations given
    presence are advanced apart, the first two in logs (see ``_transition``).
    """
    if days <= 0:
        return log_belief
    n_ctx = log_belief.shape[1] - 1
    if log_destination is None:
        destination = np.full(n_ctx, 1.0 / n_ctx)
    else:
        destination = np.exp(log_destination - _logsumexp(log_destination, axis=0))
    beliefs = _transition(_factor(log_belief), days, params, _factor_home(log_home), destination)
    return _joint(beliefs)


class _Beliefs(NamedTuple):
    """Beliefs over the 1 + C states held as three factors, one row per item.

    ``log_gone`` and ``log_present`` (n,) are log P(gone) and log P(in some patrolled
    context); ``log_where`` (n, C) is log P(in context c | present), each row normalised,
    and ``where`` its exp (kept beside it: the day's transition and the active patrol
    read the probabilities). Held apart, P(present) is never computed as 1 − P(gone),
    and a view costs O(n) logs and exps, not O(n C).
    """

    log_gone: FloatArray
    log_present: FloatArray
    log_where: FloatArray
    where: FloatArray


class _Home(NamedTuple):
    """The initial location belief ``home`` (n, C) as a mass times a distribution."""

    where: FloatArray  # (n, C), home / mass: each row sums to 1
    log_where: FloatArray
    log_mass: FloatArray  # (n,), log Σ_c home_c: 0 for a tracked item


def _factor(log_belief: FloatArray) -> _Beliefs:
    """Split log-beliefs (n, 1 + C) into their factors (see :class:`_Beliefs`)."""
    loc = log_belief[:, 1:]
    log_present = _logsumexp(loc, axis=1)
    with np.errstate(invalid="ignore"):
        # an item surely gone has no location: any will do, its joint stays -inf
        log_where = np.where(
            np.isfinite(log_present)[:, None], loc - log_present[:, None], -np.log(loc.shape[1])
        )
    return _Beliefs(log_belief[:, 0].copy(), log_present, log_where, np.exp(log_where))


def _joint(beliefs: _Beliefs) -> FloatArray:
    """The log-beliefs (n, 1 + C) of factored ``beliefs``."""
    log_gone, log_present, log_where, _ = beliefs
    out = np.empty((log_where.shape[0], 1 + log_where.shape[1]))
    out[:, 0] = log_gone
    np.add(log_where, log_present[:, None], out=out[:, 1:])
    return out


def _factor_home(log_home: FloatArray) -> _Home:
    log_mass = _logsumexp(log_home, axis=1)
    log_where = log_home - log_mass[:, None]
    return _Home(np.exp(log_where), log_where, log_mass)


#: A row whose day mix (below) has a weight under this is mixed in logs: there an exp()
#: that underflowed could matter.
_SAFE_MIX = 1e-280


def _transition(
    beliefs: _Beliefs,
    days: int,
    params: BeliefParams,
    home: _Home,
    destination: FloatArray,
    *,
    with_logs: bool = True,
) -> _Beliefs:
    """:func:`day_transition` on factored beliefs.

    With g = P(gone), P = P(present), L_c = P(in c | present), ``home`` = m H (m its
    mass, H a distribution) and ``dest`` a distribution, the day's
    ``b_c' = (1 − run_out)[(1 − move) P L_c + move P dest_c] + g restock m H_c``
    sums to ``P' = (1 − run_out) P + g restock m``, hence::

        g'   = g (1 − restock) + P run_out
        P'   = P (1 − run_out) + g restock m
        L_c' = w [(1 − move) L_c + move dest_c] + (1 − w) H_c,   w = (1 − run_out) P / P'

    g' and P' add two (n,) terms each, in logs. L' mixes distributions, so it is summed
    as probabilities, and one log per entry gives log L', where the joint form takes
    three log-sum-exps over (n, 1 + C). A probability L_c that underflowed costs nothing
    while the rest of the mix, ``w move dest_c + (1 − w) H_c``, is far above it; the rare
    rows where it is not (``move`` zero, nothing restocked) are mixed in logs.

    With ``with_logs=False`` the last day's log L' is not computed: the ``log_where``
    returned is the day before's, every other factor is advanced.
    """
    with np.errstate(divide="ignore"):
        l_ro, l_keep = np.log(params.run_out), np.log1p(-params.run_out)
        l_rs, l_stay_gone = np.log(params.restock), np.log1p(-params.restock)
        l_mv, l_stay = np.log(params.move), np.log1p(-params.move)
        log_dest = np.log(destination)
    log_gone, log_present, log_where, where = beliefs
    home_floor = home.where.min(axis=1)
    for day in range(days):
        back = log_gone + l_rs + home.log_mass  # log g restock m
        kept = log_present + l_keep  # log (1 − run_out) P
        gone = np.logaddexp(log_gone + l_stay_gone, log_present + l_ro)
        present = np.logaddexp(back, kept)
        with np.errstate(invalid="ignore"):
            log_w, log_w_back = kept - present, back - present  # w and 1 − w
        nowhere = ~np.isfinite(present)  # nothing present, nothing back: locations kept
        log_w[nowhere], log_w_back[nowhere] = 0.0, -np.inf
        w, w_back = np.exp(log_w), np.exp(log_w_back)
        mix = w_back[:, None] * home.where
        mix += np.multiply.outer(w * params.move, destination)
        in_logs = np.flatnonzero(
            w_back * home_floor + w * params.move * destination.min() < _SAFE_MIX
        )
        where = where * (w * (1.0 - params.move))[:, None]
        where += mix
        where /= where.sum(axis=1, keepdims=True)
        before = log_where
        if with_logs or day < days - 1:
            with np.errstate(divide="ignore"):  # only rows mixed in logs below can hold a 0
                log_where = np.log(where)
        if len(in_logs):
            moved = np.logaddexp(before[in_logs] + l_stay, l_mv + log_dest)
            mixed = np.logaddexp(
                log_w[in_logs, None] + moved, log_w_back[in_logs, None] + home.log_where[in_logs]
            )
            mixed -= _logsumexp(mixed, axis=1)[:, None]
            where[in_logs] = np.exp(mixed)
            if log_where is not before:
                log_where[in_logs] = mixed
        total = np.logaddexp(gone, present)
        log_gone, log_present = gone - total, present - total
    return _Beliefs(log_gone, log_present, log_where, where)


def _visit_gains(
    gone: FloatArray,
    here: FloatArray,
    present: FloatArray,
    f: FloatArray,
    p_detect: FloatArray,
    loss: Callable[[FloatArray], FloatArray],
    visits: int,
    decision: bool,
    t: float,
) -> FloatArray:
    """How much ``visits`` views of a context are expected to reduce each item's loss.

    ``gone``, ``here`` and ``present`` are P(gone), P(in the viewed context) and P(in
    some context); ``f`` and ``p_detect`` the false-detection rate and the detection
    rate in the viewed context. Any shapes that broadcast together (the result has the
    broadcast shape): (n, 1) per item and (n, C) per item and context, or (E,) for E
    pairs of them.

    A view detects the item with q = 1 − (1 − p_detect)(1 − f) where it is and with f in
    every other state, so k detections among the views have binomial chances Q_k and F_k:
    P(gone, k) = gone F_k and P(present, k) = (present − here) F_k + here Q_k, taken as
    present F_k + here (Q_k − F_k): one product and one sum over items × contexts where
    the factors are per item.
    """
    before = loss(gone)
    miss = (1.0 - p_detect) * (1.0 - f)  # 1 − q
    q = 1.0 - miss
    # (1 − f)^m and (1 − q)^m for m = 0 … visits; f^k and q^k are carried along the loop.
    f_miss, q_miss = [np.ones_like(f)], [np.ones_like(q)]
    for _ in range(visits):
        f_miss.append(f_miss[-1] * (1.0 - f))
        q_miss.append(q_miss[-1] * miss)
    shape = np.broadcast_shapes(here.shape, present.shape, q.shape)
    after, rest = np.zeros(shape), np.empty(shape)
    f_pow, q_pow = np.ones_like(f), np.ones_like(q)
    for k in range(visits + 1):
        if k:
            f_pow = f_pow * f
            q_pow = q_pow * q
        binom = float(math.comb(visits, k))
        f_k = binom * f_pow * f_miss[visits - k]
        q_k = binom * q_pow * q_miss[visits - k]
        gone_k = gone * f_k  # P(gone, k detections)
        if decision:
            # P(k) · risk(P(gone | k)) = min((1 − t) P(gone, k), t P(present, k)); t goes
            # into the factors, which are per item where p_detect is.
            np.multiply(here, t * (q_k - f_k), out=rest)
            rest += t * f_k * present
            np.minimum(rest, (1.0 - t) * gone_k, out=rest)
            after += rest
        else:
            np.multiply(here, q_k - f_k, out=rest)
            rest += f_k * present  # P(present, k)
            pk = rest + gone_k
            after += pk * loss(gone_k / np.where(pk > 0, pk, 1.0))
    gains: FloatArray = np.maximum(before - after, 0.0)
    return gains


class ProbabilisticReasoner:
    """P(gone) for every item, filtered visit by visit (``docs/reasoner.md``).

    Each item is in one of ``1 + C`` states: gone, or in one of the ``C``
    patrolled contexts. The belief over them starts from the LTCM (where the
    clusters hold the item) and is updated exactly, by Bayes' rule, after every
    view with the likelihoods of :func:`observation_log_likelihood`; between days
    :func:`day_transition` lets items run out, come back and move. Where an item
    is expected is therefore itself a belief that follows the detections: an item
    seen in the dining area is looked for there, and its absence from the kitchen
    stops counting against it.

    Detection and false-detection rates are estimated from the taught views
    (Beta priors of :class:`BeliefParams` for few views) and, with
    ``params.learn_rates``, refined from the patrol views at the end of each day,
    unless overridden.
    Beliefs are kept as normalised log-probabilities, P(gone), P(present) and where
    an item is if present apart (:attr:`log_belief_` joins them): years of visits
    neither underflow nor drift, and a view costs O(n) logs and exps.

    Parameters
    ----------
    params : BeliefParams, optional
    """

    name = "probabilistic"

    def __init__(self, params: BeliefParams | None = None) -> None:
        if params is not None and not isinstance(params, BeliefParams):
            raise ValidationError(
                must("params", "ProbabilisticReasoner", "a BeliefParams or None", params)
            )
        self.params = params if params is not None else BeliefParams()
        self._ltcm: LongTermMemory | None = None

    # -- learning the model from the LTCM ---------------------------------------------------
    def bind(self, ltcm: LongTermMemory) -> None:
        """Estimate locations and detection rates from what ``ltcm`` learned and was taught."""
        ltcm.check_learned("ProbabilisticReasoner.bind")
        pr = self.params
        centroids, lambdas, cluster_ctx = ltcm.patrolled_model()
        contexts = tuple(dict.fromkeys(ltcm.patrolled_contexts))
        d = centroids.shape[1]
        views = [ltcm.examples(c)[:, :d] for c in contexts]
        there = _expected_presence(views, contexts, centroids, lambdas, cluster_ctx)
        tracked = there.max(axis=1) > 0
        there = there / np.where(tracked, there.max(axis=1), 1.0)[:, None]  # 1 where it is most
        home = (1 - pr.location_floor) * there / np.where(tracked, there.sum(axis=1), 1.0)[
            :, None
        ] + pr.location_floor / len(contexts)

        n_views = np.array([len(v) for v in views], dtype=np.float64)
        k_det = np.stack([(v > 0).sum(axis=0) for v in views], axis=1).astype(np.float64)
        self._taught = (k_det, np.broadcast_to(n_views, k_det.shape).copy(), there)
        # What _rates needs of the taught views, per item: the (few) contexts it lives in
        # and its detections and views weighted by how much each context holds it.
        self._lives_in = np.nonzero(there >= 0.5)
        self._taught_own = ((there * k_det).sum(axis=1), (there * self._taught[1]).sum(axis=1))
        self._online = np.zeros((2, *k_det.shape))  # soft counts of detections, views
        self._online_false = np.zeros((2, d))  # soft counts of detections, views, away
        self._moved_to = np.ones(len(contexts))  # pseudo-counts of move destinations
        p_ctx, p_false, p_item = self._rates()

        # Storage: an item taught there (seen in at least half as many views as it is
        # detected where it lives) is believed to have a spare there.
        storage = ltcm.storage_contexts
        stored = np.zeros((d, len(storage)), dtype=bool)
        for k, ctx in enumerate(storage):
            x = ltcm.examples(ctx)[:, :d]
            stored[:, k] = (x > 0).mean(axis=0) >= 0.5 * p_item if len(x) else False
        self.storage_contexts_: tuple[str, ...] = storage
        self.spare_prior_: FloatArray = np.where(stored, pr.spare_prior, 0.02)

        self._ltcm = ltcm
        self.contexts_: tuple[str, ...] = contexts
        self.labels_: tuple[str, ...] = ltcm.vocabulary.labels[:d]
        self._label_array = np.array(self.labels_, dtype=str)  # to rank reports by
        self.tracked_: BoolArray = tracked
        # The same entries among the tracked items (every item that lives somewhere is one).
        self._lives_in_tracked = (np.cumsum(tracked)[self._lives_in[0]] - 1, self._lives_in[1])
        self.home_: FloatArray = home
        self.p_detect_: FloatArray = p_ctx
        self.p_false_: FloatArray = p_false
        self.p_item_: FloatArray = p_item
        self._day_views: list[tuple[int, BoolArray]] = []  # nothing from an earlier binding
        # Expected run-outs and item-days present of the shopping periods before this one.
        self._run_out_counts = np.zeros(2)
        self._exposure = np.zeros(2)  # item-days present and gone in this period
        self._dynamics = pr  # the params the day's transition uses (run_out, move learned)
        self._move_counts = np.zeros(2)  # expected moves, item-days present
        self._day_start: tuple[FloatArray, FloatArray] | None = None
        self._period_open = False  # no shopping period of this binding to count yet
        self._f1_record = (0.0, 0.0)  # the reports' expected tp and 2 tp + fp + fn so far
        self.reset()

    def _rates(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Detection rates (d, C), false-detection rates (d,) and item rates (d,).

        From the taught views (k detections in n views of each context, weighted by
        how much the context holds the item: its own contexts tell the detection
        rate, the others the false-detection rate) plus, with ``learn_rates``, the
        patrol views' soft counts (see :meth:`_learn_from_day`). Perception's
        reliability is mostly shared, so per-item rates shrink toward the pooled rate
        and per-context rates toward the item's.
        """
        pr = self.params
        k_det, n_views, there = self._taught
        on_k, on_n = self._online
        k_own = self._taught_own[0] + on_k.sum(axis=1)  # (d,)
        n_own = self._taught_own[1] + on_n.sum(axis=1)
        p_all = _shrunk(np.sum(k_own), np.sum(n_own), *pr.detection_prior)
        p_item = _shrunk_to(k_own, n_own, p_all, strength=pr.item_pooling)
        # In a context it lives in (there >= 0.5) an item's rate is shrunk toward the
        # item's; in every other context it is the item's.
        lives_in = self._lives_in
        p_home = _shrunk_to(
            k_det[lives_in] + on_k[lives_in],
            n_views[lives_in] + on_n[lives_in],
            p_item[lives_in[0]],
            strength=pr.context_pooling,
        )
        # The false-detection rates: detections where the item is not, from the taught views
        # (summed once a binding) and the patrol views' soft counts.
        cached = getattr(self, "_taught_false", None)
        if cached is None or cached[0] is not self._taught:
            other = 1.0 - there
            cached = (self._taught, (other * k_det).sum(axis=1), (other * n_views).sum(axis=1))
            self._taught_false = cached
        k_off = cached[1] + self._online_false[0]
        n_off = cached[2] + self._online_false[1]
        f_all = _shrunk(np.sum(k_off), np.sum(n_off), *pr.false_detection_prior)
        p_false = _shrunk_to(k_off, n_off, f_all, strength=pr.false_pooling)
        if pr.false_detection_rate is not None:
            p_false = np.full_like(p_false, pr.false_detection_rate)
        p_false = np.clip(p_false, 1e-4, 0.5)
        if pr.detection_rate is not None:
            p_home = np.full_like(p_home, pr.detection_rate)
            p_item = np.full_like(p_item, pr.detection_rate)
        low = np.minimum(p_false + 1e-3, 0.999)
        p_ctx = np.empty_like(there)
        p_ctx[:] = np.clip(p_item, low, 0.999)[:, None]
        p_ctx[lives_in] = np.clip(p_home, low[lives_in[0]], 0.999)
        p_item = np.clip(p_item, p_false + 1e-3, 0.999)
        return p_ctx, p_false, p_item

    def reset(self) -> None:
        """Back to the prior: every item present (P = prior_missing) where it is expected.

        What the views taught about perception (``learn_rates``) is kept.
        """
        if self._ltcm is None:
            return
        if self.params.learn_rates and getattr(self, "_day_views", None):
            self._learn_from_day()  # the last day before shopping teaches too
        pr = self.params
        if self._period_open and pr.learn_run_out:
            self._run_out_counts += (self._period_run_outs(), self._exposure[0])
        self._exposure = np.zeros(2)
        self._period_open = True
        self._day_start = None
        self._home = _factor_home(np.log(self.home_))
        # Looked up by every view: an item's home contexts hold it at least half as much
        # as its most likely one.
        self._home_half_top: FloatArray = 0.5 * self.home_.max(axis=1)
        self._least_home = np.argmin(self.home_, axis=1)  # where its rate is the common one
        self._context_index: dict[str, int] = {c: i for i, c in enumerate(self.contexts_)}
        self._beliefs = _Beliefs(  # the locations are updated in place by observe
            np.full(len(self.labels_), np.log(pr.prior_missing)),
            np.log1p(-pr.prior_missing) + self._home.log_mass,
            self._home.log_where.copy(),
            self._home.where.copy(),
        )
        self.day_: int | None = None
        self._day_views = []
        self.spare_log_odds_: FloatArray = np.log(self.spare_prior_) - np.log1p(-self.spare_prior_)
        self._spare_day: int | None = None  # the day the spare beliefs stand at
        self._last_seen: dict[int, tuple[int, str]] = {}
        self._informative: np.ndarray = np.zeros(len(self.labels_), dtype=np.int64)

    @property
    def log_belief_(self) -> FloatArray:
        """Log-beliefs (n_items, 1 + C): column 0 "gone", column 1 + c "in context c".

        A new array at each reading, joined from the factors the reasoner keeps;
        assigning one replaces the beliefs.
        """
        return _joint(self._beliefs)

    @log_belief_.setter
    def log_belief_(self, value: FloatArray) -> None:
        self._beliefs = _factor(np.array(value, dtype=np.float64))

    # -- evidence -------------------------------------------------------------------------
    def _require_bound(self, caller: str) -> None:
        if self._ltcm is None:
            raise NotFittedError(f"{caller} needs bind(ltcm) after learning first.")

    def _period_run_outs(self) -> float:
        """Expected number of run-outs among the tracked items since the last reset.

        P(gone) grew from ``prior_missing`` by the run-outs less the items restocked,
        and ``restock`` × the item-days gone is the expected number restocked.
        """
        p0 = self.params.prior_missing
        gone = np.exp(self._beliefs.log_gone[self.tracked_])
        restocked = self._dynamics.restock * self._exposure[1]
        return max(float(np.sum(gone - p0)) + restocked, 0.0)

    def _count_exposure(self) -> FloatArray:
        """Count the next day's item-days present and gone, at the beliefs before it.

        Returns P(present) of every item, as it was counted.
        """
        tracked = self.tracked_
        present: FloatArray = np.exp(self._beliefs.log_present)
        self._exposure += (
            float(np.sum(present[tracked])),
            float(np.sum(np.exp(self._beliefs.log_gone[tracked]))),
        )
        return present

    def _learn_run_out(self) -> None:
        """Re-estimate ``run_out`` from the expected run-outs (``BeliefParams.learn_run_out``).

        Called after each day's transition, whose item-days :meth:`_count_exposure`
        counted. An item without evidence follows the prior's dynamics, which add
        ``run_out`` × its item-days present to the run-outs: it leaves the estimate
        where it is.
        """
        pr = self.params
        events = self._run_out_counts[0] + self._period_run_outs()
        exposure = self._run_out_counts[1] + self._exposure[0]
        rate = _shrunk_to(events, exposure, pr.run_out, strength=pr.run_out_pooling)
        self._dynamics = replace(self._dynamics, run_out=float(np.clip(rate, 0.0, 0.999)))

    def _count_moves(self) -> None:
        """The expected moves of the night before the day that just ended, given its views.

        With P the item's P(present) before the night, b the predicted P(in c) at the
        day's start and b' the posterior at its end, the day's views weigh each state by
        L ∝ b' / b, and P(moved | all so far) = (1 − run_out) move P Σ_c dest_c b'_c / b_c.
        An item not viewed keeps b' = b: it adds exactly ``move`` × its item-days present.
        """
        if self._day_start is None:
            return
        before, predicted = self._day_start
        tracked = self.tracked_
        posterior = np.exp(self._beliefs.log_present[:, None] + self._beliefs.log_where)
        with np.errstate(divide="ignore", invalid="ignore"):
            weight = np.where(predicted > 0, posterior / predicted, 0.0)
        kept = (1.0 - self._dynamics.run_out) * before
        moves = self._dynamics.move * kept * (weight @ self._destination())
        self._move_counts += (float(np.sum(moves[tracked])), float(np.sum(kept[tracked])))
        pr = self.params
        rate = _shrunk_to(
            self._move_counts[0], self._move_counts[1], pr.move, strength=pr.move_pooling
        )
        self._dynamics = replace(self._dynamics, move=float(np.clip(rate, 0.0, 0.999)))

    def _advance(self, day: int) -> None:
        if self.day_ is not None and day > self.day_:
            if self.params.learn_rates and self._day_views:
                self._learn_from_day()
            pr = self.params
            if pr.learn_run_out or pr.learn_move_rate:  # a day at a time: each day counted
                for step in range(day - self.day_):
                    if pr.learn_move_rate and step == 0:
                        self._count_moves()  # the day that ended held the views
                    before = self._count_exposure()
                    self._beliefs = _transition(
                        self._beliefs, 1, self._dynamics, self._home, self._destination()
                    )
                    if pr.learn_run_out:
                        self._learn_run_out()
                if pr.learn_move_rate:
                    start = np.exp(self._beliefs.log_present[:, None] + self._beliefs.log_where)
                    self._day_start = (before, start)
            else:
                self._beliefs = _transition(
                    self._beliefs, day - self.day_, self._dynamics, self._home, self._destination()
                )
        if self.day_ is None or day > self.day_:
            if self.day_ is None:  # the first day after a reset: the spare prior's day
                self._spare_day = day
            self.day_ = day

    def _destination(self) -> FloatArray:
        """Where moved items go, shape (C,): uniform at first, then where items turned up
        away from home."""
        if not self.params.learn_moves:
            return np.full(len(self.contexts_), 1.0 / len(self.contexts_))
        out: FloatArray = self._moved_to / self._moved_to.sum()
        return out

    def _log_dest(self) -> FloatArray:
        """The log of :meth:`_destination`."""
        out: FloatArray = np.log(self._destination())
        return out

    def _learn_from_day(self) -> None:
        """What the day's views taught about perception (the M-step of an online EM).

        Each view counts toward the detection rate of an item in the viewed context
        with the weight P(the item was there | everything seen up to the end of the
        day). The end-of-day belief, not the belief before each view: an item that
        ran out is then no longer taken for present, and its misses do not drag the
        detection rate down. Being computed once per day, it does not depend on the
        order of the day's views.
        """
        _, log_present, log_where, _ = self._beliefs
        here_in: dict[int, FloatArray] = {}  # P(in context c) of the viewed contexts, (n,)
        for c, detected in self._day_views:
            if c not in here_in:
                here_in[c] = np.exp(log_present + log_where[:, c])
            here = here_in[c]
            self._online[0, :, c] += here * detected
            self._online[1, :, c] += here
            if self.params.learn_false_rates:
                # where it is not: what a detection there says about false detections
                self._online_false[0] += (1.0 - here) * detected
                self._online_false[1] += 1.0 - here
            # where moved items turn up: detections away from home, weighed by belief
            away = self.home_[:, c] < self._home_half_top  # not a home context
            self._moved_to[c] += float(np.sum((here * detected * away)[self.tracked_]))
        self._day_views = []
        self.p_detect_, self.p_false_, self.p_item_ = self._rates()

    def observe(self, observation: Observation) -> None:
        """Bayes' rule for one patrol view. Views of unknown contexts (storage) are skipped."""
        self._require_bound("ProbabilisticReasoner.observe")
        if observation.context not in self.contexts_:
            return
        if self.day_ is not None and observation.day < self.day_:
            raise ValidationError(
                must(
                    "observation",
                    "ProbabilisticReasoner.observe",
                    f"from day {self.day_} or later",
                    observation.day,
                )
            )
        n = len(self.labels_)
        lv = observation.lv[:n]
        detected = np.zeros(n, dtype=bool)
        detected[: lv.shape[0]] = lv > 0
        self._advance(observation.day)
        c = self._context_index[observation.context]
        log_gone, log_present, log_where, where = self._beliefs
        # Informative: the LTCM expects the item here, or the detections say it may be here.
        here = where[:, c].copy()  # P(in c | present)
        expected_here = (self.home_[:, c] >= self._home_half_top) | (here >= 0.2)
        if self.params.learn_rates:
            self._day_views.append((c, detected))
        # Bayes' rule with observation_log_likelihood: every state but "in c" gives the view
        # the same likelihood, which cancels; "in c" gives it `ratio` times that. Detected,
        # ratio = q / f with q = 1 − (1 − p_d)(1 − f), that is 1 + p_d (1 − f) / f; missed,
        # ratio = (1 − q) / (1 − f) = 1 − p_d. The locations given presence are weighted
        # and divided by their sum, grow = others + here ratio, with `others` the other
        # contexts' share summed as it is (1 − here would lose it where here is near 1);
        # P(present) is multiplied by grow against P(gone).
        p_d, f = self.p_detect_[:, c], self.p_false_
        ratio_less_one = np.where(detected, p_d * (1.0 - f) / f, -p_d)
        ratio = 1.0 + ratio_less_one
        others = where[:, :c].sum(axis=1) + where[:, c + 1 :].sum(axis=1)
        grow = others + here * ratio
        log_grow = np.log(grow)
        log_where -= log_grow[:, None]
        log_where[:, c] += np.log1p(ratio_less_one)
        where *= (1.0 / grow)[:, None]
        where[:, c] = here * ratio / grow
        log_present = log_present + log_grow - np.log(others + here)
        total = np.logaddexp(log_gone, log_present)
        self._beliefs = _Beliefs(log_gone - total, log_present - total, log_where, where)
        self._informative = np.where(detected, 0, self._informative + expected_here)
        for j in np.flatnonzero(detected):
            self._last_seen[int(j)] = (observation.day, observation.context)

    def end_day(self, day: int) -> None:
        """Mark the day; the transition to the next day is applied when it starts."""
        self._require_bound("ProbabilisticReasoner.end_day")
        self._advance(check_int(day, "day", "ProbabilisticReasoner.end_day", low=0))

    # -- beliefs --------------------------------------------------------------------------
    def missing_probabilities(self) -> dict[str, float]:
        """P(gone from the patrolled contexts) of every tracked item."""
        self._require_bound("ProbabilisticReasoner.missing_probabilities")
        p = np.exp(self._beliefs.log_gone)
        return {self.labels_[j]: float(p[j]) for j in np.flatnonzero(self.tracked_)}

    def location_probabilities(self) -> FloatArray:
        """P(in context c | present), shape (n_items, C), columns in ``contexts_`` order."""
        self._require_bound("ProbabilisticReasoner.location_probabilities")
        loc: FloatArray = np.exp(self._beliefs.log_where)
        return loc

    def beliefs_on(self, day: int) -> FloatArray:
        """The log-beliefs (n, 1 + C) as they stand at the start of ``day`` (no state change)."""
        self._require_bound("ProbabilisticReasoner.beliefs_on")
        check_int(day, "day", "ProbabilisticReasoner.beliefs_on", low=0)
        if self.day_ is not None and day > self.day_:
            beliefs = _transition(
                self._beliefs, day - self.day_, self._dynamics, self._home, self._destination()
            )
            return _joint(beliefs)
        return self.log_belief_

    def _probabilities_on(self, day: int) -> FloatArray:
        """The beliefs of :meth:`beliefs_on` as probabilities, exp'ed factor by factor."""
        self._require_bound("ProbabilisticReasoner.beliefs_on")
        check_int(day, "day", "ProbabilisticReasoner.beliefs_on", low=0)
        beliefs = self._beliefs
        if self.day_ is not None and day > self.day_:
            beliefs = _transition(
                beliefs,
                day - self.day_,
                self._dynamics,
                self._home,
                self._destination(),
                with_logs=False,
            )
        log_gone, log_present, _, where = beliefs
        out = np.empty((len(log_gone), 1 + where.shape[1]))
        out[:, 0] = np.exp(log_gone)
        np.multiply(where, np.exp(log_present)[:, None], out=out[:, 1:])
        return out

    def visit_values(
        self, day: int, *, decision: bool = False, visits: int = 1
    ) -> dict[str, float]:
        """What ``visits`` more views of each patrolled context on ``day`` are expected to tell.

        Parameters
        ----------
        day : int
        decision : bool, default False
            ``False``: expected information about "gone or not", summed over items
            (bits). ``True``: expected reduction of the risk of the report's decision
            at :meth:`decision_threshold`, ``min((1 − t) P, t (1 − P))`` per item — it counts
            only views that can flip a decision, so it favours the items closest to the
            threshold, as the last visits before a report should.
        visits : int, default 1
            Look ahead over this many views of the same context (the number of
            detections among them is binomial in every state). One view rarely flips
            a decision; the day's remaining visits together may.

        Returns
        -------
        dict
            Context -> value, in ``contexts_`` order.
        """
        check_int(visits, "visits", "ProbabilisticReasoner.visit_values", low=1)
        b, loss = self._visit_setup(day, decision)
        values = self._visit_values_all(b, loss, visits, decision)
        return {ctx: float(values[c]) for c, ctx in enumerate(self.contexts_)}

    def best_visit(self, day: int, *, decision: bool = False, visits: int = 1) -> str:
        """The patrolled context of the highest :meth:`visit_values` (the earliest on a tie).

        Same arguments as :meth:`visit_values`. Values within rounding of the highest
        are ties: where no visit is worth anything, or two contexts are worth the same,
        rounding alone would otherwise order them, and a change of an ulp in the beliefs
        would change the choice.
        """
        check_int(visits, "visits", "ProbabilisticReasoner.best_visit", low=1)
        b, loss = self._visit_setup(day, decision)
        values = self._visit_values_all(b, loss, visits, decision)
        # The values err by a few ulp per term: (1 + C) states, visits + 1 counts, n items,
        # losses at most 1 (bits or risk). Within twice that of the highest, it is a tie.
        n, n_states = b.shape
        tolerance = 8.0 * (n_states + 20) * (visits + 1) * max(n, 1) * np.finfo(float).eps
        best = np.flatnonzero(values >= values.max() - 2.0 * tolerance)[0]
        return self.contexts_[int(best)]

    def _visit_setup(
        self, day: int, decision: bool
    ) -> tuple[FloatArray, Callable[[FloatArray], FloatArray]]:
        """The tracked items' beliefs at the start of ``day`` (n, 1 + C) and the loss."""
        b = self._probabilities_on(day)[self.tracked_]  # (n, S)
        t = self.decision_threshold()

        def loss(p: FloatArray) -> FloatArray:
            if decision:
                out: FloatArray = np.minimum((1 - t) * p, t * (1 - p))
                return out
            return _entropy(p)

        return b, loss

    def _visit_values_all(
        self,
        b: FloatArray,
        loss: Callable[[FloatArray], FloatArray],
        visits: int,
        decision: bool,
    ) -> FloatArray:
        """The value of ``visits`` views of each context, shape (C,), all at once.

        A view of context c detects an item with q_c where it is (state 1 + c) and with
        f in every other state (gone or elsewhere), so P(k detections | state) takes two
        values per context and P(k) = (1 − b_c) F_k + b_c Q_ck: O(n C K) for all C
        contexts, not O(n C² K) as one (n, 1 + C, K) block per context.

        An item's detection rate is the same in every context but the few it lives in
        (see ``_rates``): every context is first valued with that common rate, the
        chances of k detections computed per item rather than per item and context, and
        the pairs of a rate of their own are then valued again, the difference added.
        """
        t = self.decision_threshold()
        pf = self.p_false_[self.tracked_]
        pd = self.p_detect_[self.tracked_]
        n, n_ctx = pd.shape
        common = pd[np.arange(n), self._least_home[self.tracked_]]
        differs = pd != common[:, None]
        # As _rates sets them, the rates of their own are among the contexts items live in.
        own_rows, own_cols = self._lives_in_tracked
        at_home = differs[own_rows, own_cols]
        if np.count_nonzero(differs) == np.count_nonzero(at_home):
            own_rows, own_cols = own_rows[at_home], own_cols[at_home]
        else:
            own_rows, own_cols = np.nonzero(differs)
        if len(own_rows) > pd.size // 4:  # rates set otherwise: no common rate to use
            common, own_rows = pd, own_rows[:0]
        else:
            common = common[:, None]
        present = b[:, 1:].sum(axis=1)
        # Blocks of items, so that the temporaries stay within a few MB.
        step = max(1, 131_072 // max(1, n_ctx))
        values: FloatArray = np.zeros(n_ctx)
        for i in range(0, n, step):
            rows = slice(i, i + step)
            gains = _visit_gains(
                b[rows, :1],
                b[rows, 1:],
                present[rows, None],
                pf[rows, None],
                common[rows],
                loss,
                visits,
                decision,
                t,
            )
            values += gains.sum(axis=0)
        if len(own_rows):
            pair = (b[own_rows, 0], b[own_rows, 1 + own_cols], present[own_rows], pf[own_rows])
            own = _visit_gains(*pair, pd[own_rows, own_cols], loss, visits, decision, t)
            shared = _visit_gains(*pair, common[own_rows, 0], loss, visits, decision, t)
            values += np.bincount(own_cols, weights=own - shared, minlength=n_ctx)
        return values

    def spares(self, views: Mapping[str, FloatArray], items: Sequence[str]) -> dict[str, str]:
        """Which of ``items`` have a spare in storage, from one view of each storage context.

        Each view updates, by Bayes' rule, the belief that a spare is there (prior
        ``params.spare_prior`` for items taught there); the beliefs accumulate over the
        reports until :meth:`reset`, and between looks a spare is used up with
        ``params.spare_run_out`` a day. One missed detection of a taught spare therefore
        does not send the user shopping for what is in the cupboard; a few do, and
        fewer the longer ago the spare was last seen.
        """
        self._require_bound("ProbabilisticReasoner.spares")
        n = len(self.labels_)
        p, f = self.p_item_, self.p_false_
        if self.day_ is not None and self._spare_day is not None and self.day_ > self._spare_day:
            # P(spare) p decays to p (1 − spare_run_out)^days, in log-odds.
            lo = self.spare_log_odds_
            with np.errstate(divide="ignore"):
                log_p = -np.logaddexp(0.0, -lo) + (self.day_ - self._spare_day) * np.log1p(
                    -self.params.spare_run_out
                )
                self.spare_log_odds_ = log_p - np.log(-np.expm1(log_p))
        if self.day_ is not None:
            self._spare_day = self.day_
        for k, ctx in enumerate(self.storage_contexts_):
            if ctx not in views:
                continue
            lv = np.asarray(views[ctx], dtype=np.float64)[:n]
            seen = np.zeros(n, dtype=bool)
            seen[: lv.shape[0]] = lv > 0
            self.spare_log_odds_[:, k] += np.where(
                seen, np.log(p) - np.log(f), np.log1p(-p) - np.log1p(-f)
            )
        found: dict[str, str] = {}
        index = {name: j for j, name in enumerate(self.labels_)}
        for name in items:
            j = index.get(name)
            if j is None or not self.storage_contexts_:
                continue
            k = int(np.argmax(self.spare_log_odds_[j]))
            if self.spare_log_odds_[j, k] >= 0.0:
                found[name] = self.storage_contexts_[k]
        return found

    def _chosen(self, p_gone: FloatArray) -> Any:
        """The tracked items a report names, by ``params.decision``."""
        pr = self.params
        tracked = np.flatnonzero(self.tracked_)
        p = p_gone[tracked]
        if pr.decision == "expected-f1":
            keep = best_f1_set(p)
        elif pr.decision == "pooled-f1":
            keep = best_f1_set(p, past_tp=self._f1_record[0], past_total=self._f1_record[1])
        elif pr.decision == "cost":
            keep = cost_set(p, pr.false_alarm_cost, pr.miss_cost)
        else:
            keep = p >= pr.threshold
        return tracked[keep]

    def decision_threshold(self) -> float:
        """The P(gone) at which ``params.decision`` reports an item, as the patrol aims at it.

        ``threshold`` for the threshold rule, ``false_alarm_cost / (false_alarm_cost +
        miss_cost)`` for the cost rule, and for the F1 rules half the expected F1 of
        the reports since :meth:`bind` (``threshold`` before the first report).
        """
        pr = self.params
        if pr.decision == "cost":
            return pr.false_alarm_cost / (pr.false_alarm_cost + pr.miss_cost)
        if pr.decision in ("expected-f1", "pooled-f1") and self._f1_record[1] > 0:
            tp, total = self._f1_record
            return float(np.clip(tp / total, 0.01, 0.99))  # (2 tp / total) / 2
        return pr.threshold

    def report(self, stcm: ShortTermMemory, day: int) -> MissingReport:
        """Items chosen by ``params.decision`` from their P(gone), with their explanations.

        The short-term memory is not read: the beliefs already hold every view.
        """
        self._require_bound("ProbabilisticReasoner.report")
        check_int(day, "day", "ProbabilisticReasoner.report", low=0)
        self._advance(day)
        log_gone, _, log_where, _ = self._beliefs
        p_gone = np.exp(log_gone)
        rows = self._chosen(p_gone)
        # The record of the F1 rules: expected true positives and 2 tp + fp + fn so far.
        tp, total = self._f1_record
        expected_gone = float(p_gone[self.tracked_].sum())
        self._f1_record = (tp + float(p_gone[rows].sum()), total + len(rows) + expected_gone)
        # Strongest first; probabilities equal to 12 decimals, as rounding leaves items
        # that are alike, in name order.
        rows = rows[np.lexsort((self._label_array[rows], -np.round(p_gone[rows], 12)))]
        # Only the reported rows, each reduction once for all of them.
        believed = np.argmax(log_where[rows], axis=1) if len(rows) else np.zeros(0, np.int64)
        believed_p = np.exp(log_where[rows, believed])
        p_detect = self.p_detect_[rows].max(axis=1) if len(rows) else np.zeros(0)
        # The expected contexts of every reported item, in one pass: row r's are
        # names[ends[r - 1]:ends[r]].
        at, ctx = np.nonzero(self.home_[rows] >= self._home_half_top[rows, None])
        names = [self.contexts_[i] for i in ctx.tolist()]
        ends = np.cumsum(np.bincount(at, minlength=len(rows))).tolist()
        items = []
        start = 0
        for j, end, p, where, where_p, p_d, p_f, since in zip(
            rows.tolist(),
            ends,
            p_gone[rows].tolist(),
            believed.tolist(),
            believed_p.tolist(),
            p_detect.tolist(),
            self.p_false_[rows].tolist(),
            self._informative[rows].tolist(),
            strict=True,
        ):
            seen = self._last_seen.get(j)
            items.append(
                MissingItem(
                    self.labels_[j],
                    p,
                    probability=p,
                    explanation={
                        "last_seen": None if seen is None else {"day": seen[0], "context": seen[1]},
                        "expected_in": names[start:end],
                        "believed_in": {"context": self.contexts_[where], "probability": where_p},
                        "informative_visits_since": since,
                        "p_detect": p_d,
                        "p_false": p_f,
                    },
                )
            )
            start = end
        return MissingReport(day, self.name, tuple(items))


# -- the registry of reasoners ---------------------------------------------------------------

#: Factories of the reasoners selectable by name (``--reasoner NAME``).
REASONERS: dict[str, Callable[[], Reasoner]] = {
    "product": ProductReasoner,
    "probabilistic": ProbabilisticReasoner,
}


def make_reasoner(reasoner: str | Reasoner) -> Reasoner:
    """A reasoner from its registered name, or ``reasoner`` itself if it is one.

    >>> make_reasoner("product").name
    'product'
    """
    if isinstance(reasoner, str):
        if reasoner not in REASONERS:
            raise ValidationError(
                must("reasoner", "make_reasoner", f"one of {sorted(REASONERS)}", reasoner)
            )
        return REASONERS[reasoner]()
    if not isinstance(reasoner, Reasoner):
        raise ValidationError(
            must("reasoner", "make_reasoner", "a registered name or a Reasoner", reasoner)
        )
    return reasoner
