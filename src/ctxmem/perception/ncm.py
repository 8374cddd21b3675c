"""Nearest-class-mean classification of crop features, with open-set rejection (paper §II-B).

The paper names each detected crop by the nearest mean of the household's
own object categories, learned from a few example images per category. Every
crop is forced into a category there, and clutter became 22.6% phantom
detections in the paper's Exp. 1. :class:`NearestClassMean` adds a rejection
option so that such crops come out as ``"unknown"``:

``rejection="distance"``
    reject when the nearest mean is farther than a threshold θ;
``rejection="ratio"``
    reject when ``d₁ > r·d₂`` (nearest vs second-nearest class mean).

Both are calibrated from the training stream itself, prequentially: each
example is scored against the means *before* it is added (so its own
distance is an honest held-out distance), and θ (or r) is the ``quantile`` of
those scores times ``margin``. An explicit ``threshold`` overrides it.

The calibrated value has a floor from the geometry of the class means
(``gap_floor``), so that views taught from a static camera — near-identical,
with held-out distances of almost 0 — do not make every later view "unknown".
Let g_k be the distance from mean m_k to the nearest other mean. Under the
nearest-mean rule, the ball of radius g_k / 2 about m_k lies inside the region
that m_k wins (for any point x in it, d(x, m_j) ≥ g_k − d(x, m_k) ≥ g_k / 2 ≥
d(x, m_k)): a view in that ball is closer to m_k than to any other mean, so the
means themselves already vouch for it. Hence the threshold of class k is

    θ_k = max(θ, gap_floor · g_k)         (``gap_floor`` = 0.5: that inscribed ball)

under the Euclidean metric. The cosine distance 1 − cos φ is not a metric, but the
angle φ is (on the sphere of directions), so there the ball is taken in angle:
with α_k = arccos(1 − g_k), θ_k = max(θ, 1 − cos(gap_floor · α_k)) — for two
orthogonal means (g = 1) the floor is 1 − cos 45° ≈ 0.29, not 0.5. For the ratio
rule r_k = max(r, gap_floor): a view at least twice as close to its nearest mean
as to the second is never rejected. The floor needs two classes; it does not
shrink with more examples, because near-duplicate examples carry no evidence
that the class is tight. Classes whose views are near-duplicates (a
root-mean-square distance to their mean under ``NEAR_DUPLICATE_SPREAD`` of the
mean's norm) raise a :class:`~ctxmem.exceptions.NearDuplicateViewsWarning`.

The learner has river's shape: ``learn_one(x, y)``, ``predict_one(x)``,
``predict_proba_one(x) -> dict``; learned state ends in ``_``;
:meth:`~NearestClassMean.get_state` / :meth:`~NearestClassMean.from_state` save it.

>>> import numpy as np
>>> from ctxmem.perception.ncm import NearestClassMean
>>> ncm = NearestClassMean(metric="euclidean", rejection="none")
>>> ncm.learn_one(np.array([0.0, 0.0]), "cup")
>>> ncm.learn_one(np.array([4.0, 0.0]), "milk")
>>> ncm.predict_one(np.array([1.0, 0.5]))
'cup'

References
----------
.. [1] T. Mensink, J. Verbeek, F. Perronnin, G. Csurka, "Distance-Based Image
   Classification: Generalizing to New Classes at Near-Zero Cost", TPAMI 2013.
"""

from __future__ import annotations

import json
import os
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ctxmem._typing import FloatArray
from ctxmem._validation import as_float_array, check_in, check_number, check_probability, must
from ctxmem.exceptions import (
    NearDuplicateViewsWarning,
    NotFittedError,
    ShapeError,
    ValidationError,
    WeightsError,
)

__all__ = [
    "NEAR_DUPLICATE_SPREAD",
    "NCMParams",
    "NearestClassMean",
    "class_distances",
    "gap_floors",
    "load_classifier",
    "nearest_other_gaps",
    "save_classifier",
]

_STATE_VERSION = 2

#: A class whose examples lie, root-mean-square, closer to their mean than this fraction of
#: the mean's norm is "taught from near-duplicate views". Measured with EfficientNet-Lite0 on
#: a 290 × 280 photo: five copies with pixel noise of σ = 2 spread 0.03–0.06; the same photo
#: shifted by 2 px, enlarged by 10% or flipped lies 0.2–0.36 from that mean.
NEAR_DUPLICATE_SPREAD = 0.08


@dataclass(frozen=True)
class NCMParams:
    """Parameters of :class:`NearestClassMean` (checked on construction).

    Parameters
    ----------
    metric : {"cosine", "euclidean"}
        ``"cosine"``: ``1 − cos(x, m)`` against means of L2-normalised features;
        ``"euclidean"``: ``‖x − m‖`` against plain means.
    rejection : {"distance", "ratio", "none"}
        Open-set rule, see the module docstring.
    quantile : float in [0, 1]
        Which quantile of the calibration scores sets θ (or r).
    margin : float > 0, default 2.0
        Multiplies the calibrated θ (or r); > 1 rejects less. Teaching views of
        one object are usually more alike than the robot's later views of it,
        so the held-out distances seen in training underestimate real ones; the
        default doubles them.
    threshold : float > 0, optional
        A fixed θ (``"distance"``) or r (``"ratio"``) instead of calibration.
    min_calibration : int ≥ 1
        Fewer calibration scores than this and no ``threshold``: nothing is rejected.
    unknown_label : str
        The label of rejected inputs.
    gap_floor : float in [0, 1], default 0.5
        The calibrated θ of a class is at least this fraction of the distance from
        its mean to the nearest other class mean (the calibrated r at least this
        value); 0 turns the floor off. An explicit ``threshold`` has no floor.
        See the module docstring for the derivation.
    """

    metric: str = "cosine"
    rejection: str = "distance"
    quantile: float = 0.95
    margin: float = 2.0
    threshold: float | None = None
    min_calibration: int = 3
    unknown_label: str = "unknown"
    gap_floor: float = 0.5

    def __post_init__(self) -> None:
        owner = "NearestClassMean"
        check_in(self.metric, "metric", owner, ("cosine", "euclidean"))
        check_in(self.rejection, "rejection", owner, ("distance", "ratio", "none"))
        check_probability(self.quantile, "quantile", owner)
        check_number(self.margin, "margin", owner, low=0.0, low_inclusive=False)
        if self.threshold is not None:
            check_number(self.threshold, "threshold", owner, low=0.0, low_inclusive=False)
        if (
            isinstance(self.min_calibration, bool)
            or not isinstance(self.min_calibration, int)
            or self.min_calibration < 1
        ):
            raise ValidationError(
                must("min_calibration", owner, "an int ≥ 1", self.min_calibration)
            )
        if not isinstance(self.unknown_label, str) or not self.unknown_label:
            raise ValidationError(
                must("unknown_label", owner, "a non-empty str", self.unknown_label)
            )
        check_number(self.gap_floor, "gap_floor", owner, low=0.0, high=1.0)


def class_distances(x: FloatArray, means: FloatArray, metric: str) -> FloatArray:
    """Distances of rows ``x`` (N, D) to class means (K, D) → (N, K).

    ``"euclidean"``: ``‖x − m‖``. ``"cosine"``: ``1 − x·m / (‖x‖‖m‖)`` in [0, 2]
    (a zero vector is at distance 1 from everything).
    """
    if metric == "euclidean":
        # ‖x−m‖² = ‖x‖² − 2x·m + ‖m‖² loses precision far from the origin, which would
        # break translation invariance; the direct difference does not.
        diff = x[:, None, :] - means[None, :, :]
        out: FloatArray = np.sqrt(np.einsum("nkd,nkd->nk", diff, diff))
        return out
    xn = np.linalg.norm(x, axis=1, keepdims=True)
    mn = np.linalg.norm(means, axis=1, keepdims=True)
    cos = (x @ means.T) / np.maximum(xn * mn.T, 1e-300)
    cos[(xn[:, 0] == 0), :] = 0.0
    cos[:, (mn[:, 0] == 0)] = 0.0
    dist: FloatArray = 1.0 - np.clip(cos, -1.0, 1.0)
    return dist


def gap_floors(means: FloatArray, metric: str, fraction: float) -> FloatArray:
    """The floor of each class's distance threshold θ_k (K,); 0 when K < 2.

    Euclidean: ``fraction · g_k``; cosine: ``1 − cos(fraction · arccos(1 − g_k))``
    (the same fraction of the angle), with g_k from :func:`nearest_other_gaps`.
    ``fraction = 0.5`` is the largest ball about m_k that m_k wins under the
    nearest-mean rule (module docstring).
    """
    gaps = nearest_other_gaps(means, metric)
    if gaps.size < 2:
        return np.zeros(gaps.size)
    if metric == "cosine":
        out: FloatArray = 1.0 - np.cos(fraction * np.arccos(np.clip(1.0 - gaps, -1.0, 1.0)))
        return out
    out = fraction * gaps
    return out


def nearest_other_gaps(means: FloatArray, metric: str) -> FloatArray:
    """Distance from each class mean (K, D) to the nearest other one → (K,); ``inf`` if K < 2."""
    k = means.shape[0]
    if k < 2:
        return np.full(k, np.inf)
    d = class_distances(means, means, metric)
    d[np.arange(k), np.arange(k)] = np.inf
    out: FloatArray = d.min(axis=1)
    return out


class NearestClassMean:
    """Incremental nearest-class-mean classifier with open-set rejection.

    Parameters
    ----------
    metric, rejection, quantile, margin, threshold, min_calibration, unknown_label, gap_floor
        See :class:`NCMParams`; stored unchanged in ``params``.

    Attributes
    ----------
    classes_ : list of str
        Class labels in the order they were first learned (K).
    sums_ : ndarray of shape (K, D)
        Per-class sums of (L2-normalised, for cosine) features.
    counts_ : ndarray of shape (K,)
        Examples per class.
    means_ : ndarray of shape (K, D)
        ``sums_ / counts_``.
    sq_dev_ : ndarray of shape (K,)
        Per-class sums of squared distances of the examples to their mean
        (Welford's update; NaN for classes loaded from a version-1 state).
    spreads_ : ndarray of shape (K,)
        Root-mean-square distance of each class's examples to its mean.
    thresholds_ : ndarray of shape (K,) or None
        θ_k (or r_k) in force for each class, floors included.
    distance_scores_ : list of float
        Prequential distances of each example to its class mean before it was added.
    ratio_scores_ : list of float
        Prequential ``d(own) / d(nearest other)`` of each example.

    Notes
    -----
    :meth:`predict_proba_one` is a softmax over ``−d / T`` with ``T`` the median
    calibration distance (see :attr:`temperature_` for its floor), so the output
    does not change when every feature is shifted (Euclidean) or scaled. With
    rejection on, an ``unknown_label`` entry competes with pseudo-distance θ_k
    of the nearest class k (``"distance"``) or ``r·d₂`` (``"ratio"``): the argmax
    of the probabilities is exactly :meth:`predict_one`.

    Examples
    --------
    Near-identical views calibrate θ to almost 0; the floor keeps it at half the
    distance between the two means:

    >>> import warnings
    >>> import numpy as np
    >>> X = np.array([[0, 0], [0, 1e-3], [1e-3, 0], [4, 0], [4, 1e-3], [4.001, 0]])
    >>> ncm = NearestClassMean(metric="euclidean")
    >>> with warnings.catch_warnings(record=True):   # "milk": near-duplicate views
    ...     ncm.learn_many(X, ["cup"] * 3 + ["milk"] * 3)
    >>> ncm.threshold_ < 0.01
    True
    >>> ncm.thresholds_.round(3).tolist()
    [2.0, 2.0]
    >>> ncm.predict_one(np.array([1.0, 0.5])), ncm.predict_one(np.array([2.0, 9.0]))
    ('cup', 'unknown')
    """

    def __init__(
        self,
        metric: str = "cosine",
        rejection: str = "distance",
        quantile: float = 0.95,
        margin: float = 2.0,
        threshold: float | None = None,
        min_calibration: int = 3,
        unknown_label: str = "unknown",
        gap_floor: float = 0.5,
    ) -> None:
        self.params = NCMParams(
            metric,
            rejection,
            quantile,
            margin,
            threshold,
            min_calibration,
            unknown_label,
            gap_floor,
        )
        self.classes_: list[str] = []
        self.sums_: FloatArray = np.empty((0, 0))
        self.counts_: FloatArray = np.empty(0)
        self.sq_dev_: FloatArray = np.empty(0)
        self.distance_scores_: list[float] = []
        self.ratio_scores_: list[float] = []
        # Classes already warned about near-duplicate views (not learned state).
        self._warned: set[str] = set()

    # -- learned state -----------------------------------------------------------------
    @property
    def feature_dim_(self) -> int:
        """D, fixed by the first example (0 before)."""
        return int(self.sums_.shape[1]) if self.classes_ else 0

    @property
    def means_(self) -> FloatArray:
        """Class means (K, D)."""
        return self.sums_ / self.counts_[:, None]

    @property
    def spreads_(self) -> FloatArray:
        """Root-mean-square distance of each class's examples to its mean (K,)."""
        out: FloatArray = np.sqrt(self.sq_dev_ / self.counts_)
        return out

    @property
    def threshold_(self) -> float | None:
        """The calibrated θ (``"distance"``) or r (``"ratio"``) before the floor, or the
        explicit ``threshold``; ``None``: nothing is rejected (see :attr:`thresholds_`)."""
        p = self.params
        if p.rejection == "none":
            return None
        if p.threshold is not None:
            return float(p.threshold)
        scores = self.distance_scores_ if p.rejection == "distance" else self.ratio_scores_
        if len(scores) < p.min_calibration:
            return None
        return float(np.quantile(np.asarray(scores), p.quantile)) * p.margin

    def _floors(self) -> FloatArray:
        """The per-class floor of θ_k (``"distance"``) or r_k (``"ratio"``); 0 where none."""
        p = self.params
        k = len(self.classes_)
        if p.threshold is not None or p.gap_floor == 0.0 or k < 2:
            return np.zeros(k)
        if p.rejection == "ratio":
            return np.full(k, p.gap_floor)
        return gap_floors(self.means_, p.metric, p.gap_floor)

    @property
    def thresholds_(self) -> FloatArray | None:
        """θ_k (``"distance"``) or r_k (``"ratio"``) in force for each class (K,), aligned
        with ``classes_``: ``max(threshold_, floor)``. ``None``: nothing is rejected."""
        theta = self.threshold_
        if theta is None:
            return None
        out: FloatArray = np.maximum(theta, self._floors())
        return out

    @property
    def temperature_(self) -> float:
        """Softmax temperature T: the median calibration distance, with a floor (1 when none).

        With near-duplicate views the median collapses and so would every
        probability to 0 or 1. For the usual distance distributions the 95%
        quantile is about twice the median, so a calibrated θ = margin · q₀.₉₅ goes
        with T ≈ θ / (2 · margin); the floor is that T for θ = the median of the
        classes' distance floors (:func:`gap_floors`).
        """
        t = float(np.median(self.distance_scores_)) if self.distance_scores_ else 0.0
        p = self.params
        if p.gap_floor > 0.0 and len(self.classes_) >= 2:
            floors = gap_floors(self.means_, p.metric, p.gap_floor)
            t = max(t, float(np.median(floors)) / (2.0 * p.margin))
        return t if t > 0 else 1.0

    # -- checks ------------------------------------------------------------------------
    def _check_x(self, x: Any, name: str, owner: str) -> FloatArray:
        arr = as_float_array(x, name, owner, ndim=1)
        if self.classes_ and arr.shape[0] != self.feature_dim_:
            raise ShapeError(must(name, owner, f"a vector of length {self.feature_dim_}", arr))
        if arr.shape[0] == 0:
            raise ShapeError(must(name, owner, "a non-empty vector", arr))
        return arr

    def _prepare(self, x: FloatArray, name: str, owner: str) -> FloatArray:
        if self.params.metric == "cosine":
            norm = float(np.linalg.norm(x))
            if norm == 0.0:
                raise ValidationError(must(name, owner, "a non-zero vector (cosine metric)", x))
            return x / norm
        return x

    def _check_fitted(self, owner: str) -> None:
        if not self.classes_:
            raise NotFittedError(f"{owner}: nothing learned yet; call learn_one(x, y) first")

    # -- learning ----------------------------------------------------------------------
    def _check_label(self, y: Any, owner: str) -> str:
        if not isinstance(y, str) or not y:
            raise ValidationError(must("y", owner, "a non-empty str", y))
        if y == self.params.unknown_label:
            raise ValidationError(
                must("y", owner, f"a class other than the unknown label {y!r}", y)
            )
        return y

    def _learn(self, rows: FloatArray, labels: list[str]) -> None:
        """Learn checked, prepared ``rows`` (N, D); warn, then commit (a raise changes nothing)."""
        classes = list(self.classes_)
        sums = self.sums_.copy() if classes else np.empty((0, rows.shape[1]))
        counts = self.counts_.copy()
        sq_dev = self.sq_dev_.copy()
        distance_scores = list(self.distance_scores_)
        ratio_scores = list(self.ratio_scores_)
        metric = self.params.metric
        for x, y in zip(rows, labels, strict=True):
            # Prequential calibration: score x against the means before it joins them.
            if y in classes:
                k = classes.index(y)
                d = class_distances(x[None, :], sums / counts[:, None], metric)[0]
                own = float(d[k])
                distance_scores.append(own)
                others = np.delete(d, k)
                if others.size:
                    nearest_other = float(others.min())
                    ratio_scores.append(own / nearest_other if nearest_other > 0 else 1.0)
                # Welford: sq_dev += (x − mean_before) · (x − mean_after)
                before = sums[k] / counts[k]
                sums[k] += x
                counts[k] += 1.0
                sq_dev[k] += float((x - before) @ (x - sums[k] / counts[k]))
            else:
                classes.append(y)
                sums = np.vstack([sums, x[None, :]])
                counts = np.append(counts, 1.0)
                sq_dev = np.append(sq_dev, 0.0)
        self._warn_near_duplicates(classes, sums, counts, sq_dev, set(labels))
        self.classes_, self.sums_, self.counts_, self.sq_dev_ = classes, sums, counts, sq_dev
        self.distance_scores_, self.ratio_scores_ = distance_scores, ratio_scores

    def _warn_near_duplicates(
        self,
        classes: list[str],
        sums: FloatArray,
        counts: FloatArray,
        sq_dev: FloatArray,
        touched: set[str],
    ) -> None:
        """Warn (once per class) about classes whose examples are near-duplicates."""
        p = self.params
        floors = gap_floors(sums / counts[:, None], p.metric, p.gap_floor)
        means = sums / counts[:, None]
        for k, label in enumerate(classes):
            if label not in touched or label in self._warned or counts[k] < 3:
                continue
            spread = float(np.sqrt(sq_dev[k] / counts[k]))
            norm = float(np.linalg.norm(means[k]))
            relative = spread / norm if norm > 0 else (0.0 if spread == 0 else np.inf)
            if not relative < NEAR_DUPLICATE_SPREAD:  # NaN (unknown spread): no warning
                continue
            if p.rejection == "none":
                held = "nothing is rejected (rejection='none')"
            elif p.threshold is not None:
                held = f"the fixed threshold {p.threshold:g} applies"
            elif floors[k] > 0:
                held = (
                    "its rejection threshold is held up by the distance to the nearest other "
                    f"category (at least {floors[k]:.3g})"
                )
            else:
                held = (
                    "no other category holds its rejection threshold up, so most new views "
                    "will come out unknown; teach a second category or pass threshold="
                )
            warnings.warn(
                f"The {int(counts[k])} views taught for {label!r} are near-duplicates (they "
                f"lie {100 * relative:.2g}% of the feature size from their mean, under "
                f"{100 * NEAR_DUPLICATE_SPREAD:g}%): later views from another angle or distance "
                f"will look farther away than any taught one. Teach views from a few positions; "
                f"until then {held}.",
                NearDuplicateViewsWarning,
                stacklevel=4,
            )
            self._warned.add(label)

    def learn_one(self, x: Any, y: str) -> None:
        """Add one example ``x`` (D,) of class ``y``; a new ``y`` adds a class.

        Raises
        ------
        ShapeError
            If ``x`` is not a vector of the learned length D.
        ValidationError
            If ``x`` holds NaN/inf (or is zero under cosine), or ``y`` is not a
            non-empty str or is the ``unknown_label``.

        Warns
        -----
        NearDuplicateViewsWarning
            Once per class, when its examples are near-duplicates (see the module docstring).
        """
        owner = "NearestClassMean.learn_one"
        arr = self._prepare(self._check_x(x, "x", owner), "x", owner)
        self._learn(arr[None, :], [self._check_label(y, owner)])

    def learn_many(self, X: Any, y: Sequence[str]) -> None:
        """``learn_one`` for each row of ``X`` (N, D) and label of ``y`` (N), in order.

        Everything is checked before anything is learned.

        Raises
        ------
        ShapeError
            If ``X`` is not (N, D) with the learned D, or ``y`` does not hold N labels.
        ValidationError
            If ``X`` holds NaN/inf (or a zero row under cosine), or a label is invalid.

        Warns
        -----
        NearDuplicateViewsWarning
            Once per class, when its examples are near-duplicates (see the module docstring).
        """
        owner = "NearestClassMean.learn_many"
        arr = as_float_array(X, "X", owner, ndim=2)
        if isinstance(y, str):
            raise ValidationError(must("y", owner, "a sequence of labels, not one str", y))
        labels = list(y)
        if len(labels) != arr.shape[0]:
            raise ShapeError(must("y", owner, f"{arr.shape[0]} labels (one per row of X)", y))
        if arr.shape[1] == 0:
            raise ShapeError(must("X", owner, "an array of shape (N, D) with D ≥ 1", arr))
        if self.classes_ and arr.shape[1] != self.feature_dim_:
            raise ShapeError(must("X", owner, f"an array of shape (N, {self.feature_dim_})", arr))
        for label in labels:
            if not isinstance(label, str) or not label or label == self.params.unknown_label:
                raise ValidationError(
                    must("y", owner, "non-empty str labels other than the unknown label", label)
                )
        if arr.shape[0] == 0:
            return
        if self.params.metric == "cosine":
            norms = np.linalg.norm(arr, axis=1, keepdims=True)
            if (norms == 0).any():
                raise ValidationError(must("X", owner, "free of zero rows (cosine metric)", arr))
            arr = arr / norms
        self._learn(arr, labels)

    # -- prediction --------------------------------------------------------------------
    def _scores(self, X: FloatArray) -> tuple[FloatArray, FloatArray | None]:
        """Distances (N, K) and, with rejection on, the unknown pseudo-distance (N,)."""
        d = class_distances(X, self.means_, self.params.metric)
        thetas = self.thresholds_
        if thetas is None:
            return d, None
        nearest = thetas[d.argmin(axis=1)]
        if self.params.rejection == "distance":
            return d, nearest
        if d.shape[1] < 2:
            return d, None
        second = np.partition(d, 1, axis=1)[:, 1]
        return d, nearest * second

    def _proba(self, X: FloatArray) -> tuple[list[str], FloatArray]:
        d, unknown = self._scores(X)
        labels = list(self.classes_)
        if unknown is not None:
            d = np.concatenate([d, unknown[:, None]], axis=1)
            labels.append(self.params.unknown_label)
        z = -d / self.temperature_
        z -= z.max(axis=1, keepdims=True)
        p = np.exp(z)
        p /= p.sum(axis=1, keepdims=True)
        return labels, p

    def predict_proba_one(self, x: Any) -> dict[str, float]:
        """Class probabilities for ``x`` (D,); includes ``unknown_label`` when rejection is on.

        Raises
        ------
        NotFittedError
            If nothing was learned.
        ShapeError, ValidationError
            If ``x`` is not a finite vector of length D.
        """
        owner = "NearestClassMean.predict_proba_one"
        self._check_fitted(owner)
        labels, p = self._proba(self._check_x(x, "x", owner)[None, :])
        return dict(zip(labels, (float(v) for v in p[0]), strict=True))

    def predict_one(self, x: Any) -> str:
        """The nearest class of ``x`` (D,), or ``unknown_label`` when rejected."""
        owner = "NearestClassMean.predict_one"
        self._check_fitted(owner)
        return self.predict(self._check_x(x, "x", owner)[None, :])[0]

    def predict_proba(self, X: Any) -> tuple[list[str], FloatArray]:
        """Batch probabilities: the column labels and an (N, K[+1]) array."""
        owner = "NearestClassMean.predict_proba"
        self._check_fitted(owner)
        arr = as_float_array(X, "X", owner, shape=(None, self.feature_dim_))
        return self._proba(arr)

    def predict(self, X: Any) -> list[str]:
        """Batch :meth:`predict_one` for the rows of ``X`` (N, D)."""
        owner = "NearestClassMean.predict"
        self._check_fitted(owner)
        arr = as_float_array(X, "X", owner, shape=(None, self.feature_dim_))
        d, unknown = self._scores(arr)
        best = d.argmin(axis=1)
        out = [self.classes_[int(k)] for k in best]
        if unknown is not None:
            rejected = d[np.arange(d.shape[0]), best] > unknown
            out = [
                self.params.unknown_label if r else c for c, r in zip(out, rejected, strict=True)
            ]
        return out

    # -- state -------------------------------------------------------------------------
    def get_state(self) -> dict[str, Any]:
        """Everything learned plus the parameters, as plain numpy/JSON-able values."""
        return {
            "version": _STATE_VERSION,
            "params": asdict(self.params),
            "classes": list(self.classes_),
            "sums": self.sums_.copy(),
            "counts": self.counts_.copy(),
            "sq_dev": self.sq_dev_.copy(),
            "distance_scores": np.asarray(self.distance_scores_, dtype=np.float64),
            "ratio_scores": np.asarray(self.ratio_scores_, dtype=np.float64),
        }

    @classmethod
    def from_state(cls, state: Mapping[str, Any]) -> NearestClassMean:
        """Rebuild a classifier from :meth:`get_state`'s output.

        Raises
        ------
        WeightsError
            If the state is malformed or of another version. A version-1 state
            (before ``sq_dev``) loads with unknown spreads (NaN).
        """
        try:
            version = int(state["version"])
            if version not in (1, _STATE_VERSION):
                raise WeightsError(f"NCM state version {state['version']} is not {_STATE_VERSION}")
            model = cls(**dict(state["params"]))
            classes = [str(c) for c in state["classes"]]
            sums = np.asarray(state["sums"], dtype=np.float64)
            counts = np.asarray(state["counts"], dtype=np.float64)
            if version == 1 or state.get("sq_dev") is None:
                sq_dev = np.full(len(classes), np.nan)
            else:
                sq_dev = np.asarray(state["sq_dev"], dtype=np.float64).reshape(-1)
            if classes:
                if (
                    sums.ndim != 2
                    or sums.shape[0] != len(classes)
                    or counts.shape != (len(classes),)
                    or sq_dev.shape != (len(classes),)
                ):
                    raise WeightsError(
                        f"NCM state holds {len(classes)} classes but sums of shape "
                        f"{sums.shape}, counts of shape {counts.shape} and spreads of shape "
                        f"{sq_dev.shape}"
                    )
                if (counts < 1).any() or not np.isfinite(sums).all() or (sq_dev < 0).any():
                    raise WeightsError(
                        "NCM state holds non-positive counts, non-finite sums or negative spreads"
                    )
                model.classes_ = classes
                model.sums_ = sums
                model.counts_ = counts
                model.sq_dev_ = sq_dev
            model.distance_scores_ = [float(v) for v in np.asarray(state["distance_scores"])]
            model.ratio_scores_ = [float(v) for v in np.asarray(state["ratio_scores"])]
        except (KeyError, TypeError, ValueError) as e:
            if isinstance(e, WeightsError):
                raise
            raise WeightsError(f"malformed NCM state: {e!r}") from e
        return model

    def __repr__(self) -> str:
        p = self.params
        return (
            f"NearestClassMean(metric={p.metric!r}, rejection={p.rejection!r}, "
            f"classes={len(self.classes_)})"
        )


def save_classifier(path: str | Path, model: NearestClassMean, backbone_identity: str) -> Path:
    """Write ``model`` and the identity of the backbone its features came from to an ``.npz``.

    The file is written next to ``path`` under a temporary name and then moved
    into place, so an existing file is never left half-written.

    Raises
    ------
    ValidationError
        If ``path`` is a folder or its folder does not exist.
    """
    state = model.get_state()
    meta = {
        "version": state["version"],
        "params": state["params"],
        "classes": state["classes"],
        "backbone": backbone_identity,
    }
    p = Path(path)
    if p.is_dir():
        raise ValidationError(must("path", "save_classifier", "a file path, not a folder", str(p)))
    if not p.parent.is_dir():
        raise ValidationError(
            must("path", "save_classifier", "a file in an existing folder", str(p))
        )
    tmp = p.with_name(f".{p.name}.{os.getpid()}.tmp")
    try:
        with tmp.open("wb") as f:
            np.savez(
                f,
                meta=np.asarray(json.dumps(meta)),
                sums=state["sums"],
                counts=state["counts"],
                sq_dev=state["sq_dev"],
                distance_scores=state["distance_scores"],
                ratio_scores=state["ratio_scores"],
            )
        os.replace(tmp, p)
    finally:
        tmp.unlink(missing_ok=True)
    return p


def load_classifier(
    path: str | Path, backbone_identity: str | None = None
) -> tuple[NearestClassMean, str]:
    """Read a classifier saved by :func:`save_classifier`; returns it and its backbone identity.

    Raises
    ------
    WeightsError
        If the file is missing or malformed, or ``backbone_identity`` is given and
        differs from the one saved (features of another backbone are meaningless).
    """
    p = Path(path)
    if not p.is_file():
        raise WeightsError(f"the classifier file {str(p)!r} does not exist or is not a file")
    with p.open("rb") as f:
        magic = f.read(4)
    if magic != b"PK\x03\x04":
        raise WeightsError(
            f"the file {str(p)!r} is not a classifier file: those are .npz archives written by "
            "ctxmem teach-objects or PerceptionPipeline.save"
        )
    try:
        with np.load(p, allow_pickle=False) as data:
            meta = json.loads(str(data["meta"]))
            state = {
                "version": meta["version"],
                "params": meta["params"],
                "classes": meta["classes"],
                "sums": data["sums"],
                "counts": data["counts"],
                "sq_dev": data["sq_dev"] if "sq_dev" in data.files else None,
                "distance_scores": data["distance_scores"],
                "ratio_scores": data["ratio_scores"],
            }
            saved = str(meta["backbone"])
    except WeightsError:
        raise
    except Exception as e:  # OSError, BadZipFile, KeyError, JSONDecodeError, ...
        raise WeightsError(
            f"the file {str(p)!r} is not a readable classifier file (corrupt, truncated, or an "
            f".npz of something else): {e}"
        ) from e
    if backbone_identity is not None and saved != backbone_identity:
        raise WeightsError(
            f"the classifier file {str(p)!r} holds features of backbone {saved!r}, "
            f"not of {backbone_identity!r}; teach the objects again with this backbone"
        )
    return NearestClassMean.from_state(state), saved
