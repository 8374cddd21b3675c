"""Predicting missing items: the algebra of the paper's §II-F and its reasoners.

The algebra (DESIGN.md §2)
--------------------------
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

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np

from ctxmem._typing import BoolArray, FloatArray
from ctxmem._validation import as_float_array, check_int, must
from ctxmem.exceptions import NotFittedError, ShapeError, ValidationError

if TYPE_CHECKING:
    from ctxmem.ltcm import LongTermMemory
    from ctxmem.stcm import Observation, ShortTermMemory

__all__ = [
    "REASONERS",
    "MissingItem",
    "MissingReport",
    "ProductReasoner",
    "Reasoner",
    "log_missing_activation",
    "make_reasoner",
    "missing_activation",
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
        """The record of ``name``, or ``None`` if it is not reported."""
        return next((i for i in self.items if i.name == name), None)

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


@runtime_checkable
class Reasoner(Protocol):
    """What the runtime needs of a missing-item reasoner.

    The runtime calls :meth:`bind` after the long-term memory learned,
    :meth:`observe` after every patrol view, :meth:`end_day` at every day
    boundary, :meth:`report` when the short-term memory is due, and
    :meth:`reset` after shopping.
    """

    name: str

    def bind(self, ltcm: LongTermMemory) -> None: ...

    def observe(self, observation: Observation) -> None: ...

    def end_day(self, day: int) -> None: ...

    def report(self, stcm: ShortTermMemory, day: int) -> MissingReport: ...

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

    def report(self, stcm: ShortTermMemory, day: int) -> MissingReport:
        """Apply the product rule to the window that ends on ``day``."""
        check_int(day, "day", "ProductReasoner.report", low=0)
        if self._ltcm is None:
            raise NotFittedError("ProductReasoner.report needs bind(ltcm) after learning first.")
        ltcm = self._ltcm
        centroids, lambdas, contexts = ltcm.patrolled_model()
        d = centroids.shape[1]
        window = stcm.window_of(day)
        lvs = stcm.lvs(day, size=d) if window else np.zeros((0, d))
        missing, strength = window_missing(lvs, centroids, lambdas)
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
                        "window": [day - stcm.days + 1, day],
                        "observations": len(window),
                        "visits_to_expected": sum(o.context in expected for o in window),
                    },
                )
            )
        items.sort(key=lambda i: (-i.strength, i.name))
        return MissingReport(day, self.name, tuple(items))


# -- the registry of reasoners ---------------------------------------------------------------

#: Factories of the reasoners selectable by name (``--reasoner NAME``).
REASONERS: dict[str, Callable[[], Reasoner]] = {"product": ProductReasoner}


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
