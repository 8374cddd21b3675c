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

import html
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any, Final, Protocol, runtime_checkable

import numpy as np

from ctxmem._deprecation import deprecated_alias
from ctxmem._render import explain, html_table, lines, text, text_table
from ctxmem._typing import BoolArray, FloatArray
from ctxmem._validation import as_float_array, must
from ctxmem.encoding import normalize_name
from ctxmem.exceptions import ShapeError, ValidationError

if TYPE_CHECKING:
    from ctxmem.ltcm import LongTermMemory
    from ctxmem.stcm import Observation, ShortTermMemory

__all__ = [
    "MissingItem",
    "MissingReport",
    "Reasoner",
    "log_missing_activation",
    "missing_activation",
    "report_html",
    "report_text",
    "saturate_seen",
    "unchecked_text",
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
    unchecked : bool
        The robot has not looked where the item lives recently enough to say
        it is gone (see :attr:`MissingReport.unchecked`): neither to buy nor
        to fetch.
    last_checked : int or None
        With ``unchecked``: the last day the robot looked where the item lives
        in this shopping period (``None``: not once).
    """

    name: str
    strength: float
    in_storage: bool = False
    probability: float | None = None
    explanation: Mapping[str, Any] = field(default_factory=dict)
    unchecked: bool = False
    last_checked: int | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable form (``unchecked`` and ``last_checked`` only when unchecked)."""
        out = {
            "name": self.name,
            "strength": self.strength,
            "in_storage": self.in_storage,
            "probability": self.probability,
            "explanation": dict(self.explanation),
        }
        if self.unchecked:
            out |= {"unchecked": True, "last_checked": self.last_checked}
        return out


@dataclass(frozen=True, slots=True)
class MissingReport:
    """What a reasoner concluded at the end of a day.

    Three lists, each item in at most one: ``missing`` holds the items to buy,
    on evidence of their absence; ``in_storage`` those with a spare in
    storage, to fetch; ``unchecked`` those the reasoner would report but the
    robot could not check recently enough to say (after a holiday, or a place
    it could not reach). ``items`` holds the full records of all three,
    strongest first.
    """

    day: int
    reasoner: str
    items: tuple[MissingItem, ...] = ()

    @property
    def missing(self) -> tuple[str, ...]:
        """Names of the items to buy."""
        return tuple(i.name for i in self.items if not i.in_storage and not i.unchecked)

    @property
    def in_storage(self) -> tuple[str, ...]:
        """Names of the missing items with a spare in a storage context."""
        return tuple(i.name for i in self.items if i.in_storage)

    @property
    def unchecked(self) -> tuple[str, ...]:
        """Names of the items not checked recently enough to say they are gone."""
        return tuple(i.name for i in self.items if i.unchecked)

    def with_unchecked(self, last_checked: Mapping[str, int | None]) -> MissingReport:
        """A copy where the items of ``last_checked`` (name -> the last day the robot
        checked it, or ``None``) are unchecked."""
        items = tuple(
            replace(i, unchecked=True, last_checked=last_checked[i.name])
            if i.name in last_checked
            else i
            for i in self.items
        )
        return MissingReport(self.day, self.reasoner, items)

    def item(self, name: str) -> MissingItem | None:
        """The record of ``name`` (compared by normalised name), or ``None`` if not reported."""
        if not isinstance(name, str):
            return None
        key = normalize_name(name)
        return next((i for i in self.items if normalize_name(i.name) == key), None)

    def with_storage(self, found: Mapping[str, str]) -> MissingReport:
        """A copy where the items of ``found`` (name -> storage context) are in storage."""
        items = tuple(
            replace(i, in_storage=True, explanation={**i.explanation, "spare_in": found[i.name]})
            if i.name in found
            else i
            for i in self.items
        )
        return MissingReport(self.day, self.reasoner, items)

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable form (``unchecked`` only when an item is)."""
        out = {
            "day": self.day,
            "reasoner": self.reasoner,
            "missing": list(self.missing),
            "in_storage": list(self.in_storage),
            "items": [i.to_dict() for i in self.items],
        }
        if self.unchecked:
            out["unchecked"] = list(self.unchecked)
        return out

    def __repr__(self) -> str:
        """One line per item, its explanation in words, at most 100 columns wide."""
        return report_text(self)

    def _repr_html_(self) -> str:
        """An HTML table for Jupyter (every name escaped)."""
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


# -- how a report shows itself ---------------------------------------------------------------


def _report_rows(report: MissingReport) -> tuple[list[str], list[list[str]]]:
    probabilistic = any(i.probability is not None for i in report.items)
    head = ["item", "P(gone)" if probabilistic else "strength", "to do", "why"]
    rows = []
    for i in report.items:
        spare = i.explanation.get("spare_in")
        todo = (
            f"fetch: {spare}"
            if i.in_storage and spare
            else ("fetch from storage" if i.in_storage else "buy")
        )
        if i.unchecked:
            todo = unchecked_text(i.last_checked)
        value = i.probability if i.probability is not None else i.strength
        why = {k: v for k, v in i.explanation.items() if k != "spare_in"}
        rows.append([i.name, f"{value:.3g}", todo, explain(why)])
    return head, rows


def unchecked_text(last_checked: int | None) -> str:
    """How an unchecked item is shown: "not checked since day 4" (or "not checked yet")."""
    return "not checked yet" if last_checked is None else f"not checked since day {last_checked}"


def _report_title(report: MissingReport) -> str:
    unchecked = f" · unchecked: {text(report.unchecked)}" if report.unchecked else ""
    return (
        f"MissingReport · day {report.day} · {report.reasoner} reasoner · "
        f"to buy: {text(report.missing)} · in storage: {text(report.in_storage)}{unchecked}"
    )


def report_text(report: MissingReport) -> str:
    """A report as a few lines of at most 100 columns: one per item, its reason in words."""
    title = _report_title(report)
    if not report.items:
        return lines(title, "nothing missing")
    head, rows = _report_rows(report)
    return lines(title) + "\n" + text_table(head, rows, cut_first=3)


def report_html(report: MissingReport) -> str:
    """A report as an HTML table (one row per item, its explanation in words)."""
    head, rows = _report_rows(report)
    if not rows:
        return f"<p>{html.escape(_report_title(report))}: nothing missing.</p>"
    return html_table(head, rows, caption=_report_title(report))


# -- names that moved ------------------------------------------------------------------------

#: Names this module used to hold -> the module that holds them now. They are looked up
#: there by name on first use, with a DeprecationWarning (see :func:`__getattr__`).
_MOVED: Final = {
    "ProductReasoner": "ctxmem.reasoning.product",
    "BeliefParams": "ctxmem.reasoning.belief",
    "DECISIONS": "ctxmem.reasoning.belief",
    "day_transition": "ctxmem.reasoning.belief",
    "observation_log_likelihood": "ctxmem.reasoning.belief",
    "ProbabilisticReasoner": "ctxmem.reasoning.probabilistic",
    "REASONERS": "ctxmem.reasoning.registry",
    "make_reasoner": "ctxmem.reasoning.registry",
}


def __getattr__(name: str) -> Any:
    """The reasoners, their parameters and their registry, which moved to
    :mod:`ctxmem.reasoning`: still found here, with a :class:`DeprecationWarning`.

    They are looked up by module name, not imported, so that this module, which the
    reasoners are built on, keeps no import of the layer above it.
    """
    if name in _MOVED:
        return deprecated_alias(__name__, name, _MOVED[name])
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *_MOVED])
