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
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ctxmem._typing import FloatArray
from ctxmem._validation import as_float_array, check_in, check_number, check_probability, must
from ctxmem.exceptions import NotFittedError, ShapeError, ValidationError, WeightsError

__all__ = [
    "NCMParams",
    "NearestClassMean",
    "class_distances",
    "load_classifier",
    "save_classifier",
]

_STATE_VERSION = 1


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
    """

    metric: str = "cosine"
    rejection: str = "distance"
    quantile: float = 0.95
    margin: float = 2.0
    threshold: float | None = None
    min_calibration: int = 3
    unknown_label: str = "unknown"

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
    out = 1.0 - np.clip(cos, -1.0, 1.0)
    return out


class NearestClassMean:
    """Incremental nearest-class-mean classifier with open-set rejection.

    Parameters
    ----------
    metric, rejection, quantile, margin, threshold, min_calibration, unknown_label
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
    distance_scores_ : list of float
        Prequential distances of each example to its class mean before it was added.
    ratio_scores_ : list of float
        Prequential ``d(own) / d(nearest other)`` of each example.

    Notes
    -----
    :meth:`predict_proba_one` is a softmax over ``−d / T`` with ``T`` the median
    calibration distance (1 when there is none), so the output does not change
    when every feature is shifted (Euclidean) or scaled. With rejection on, an
    ``unknown_label`` entry competes with pseudo-distance θ (``"distance"``) or
    ``r·d₂`` (``"ratio"``): the argmax of the probabilities is exactly
    :meth:`predict_one`.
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
    ) -> None:
        self.params = NCMParams(
            metric, rejection, quantile, margin, threshold, min_calibration, unknown_label
        )
        self.classes_: list[str] = []
        self.sums_: FloatArray = np.empty((0, 0))
        self.counts_: FloatArray = np.empty(0)
        self.distance_scores_: list[float] = []
        self.ratio_scores_: list[float] = []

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
    def threshold_(self) -> float | None:
        """θ (``"distance"``) or r (``"ratio"``) now in force; ``None``: nothing is rejected."""
        p = self.params
        if p.rejection == "none":
            return None
        if p.threshold is not None:
            return float(p.threshold)
        scores = self.distance_scores_ if p.rejection == "distance" else self.ratio_scores_
        if len(scores) < p.min_calibration:
            return None
        return float(np.quantile(np.asarray(scores), p.quantile)) * p.margin

    @property
    def temperature_(self) -> float:
        """Softmax temperature: the median calibration distance (1 when there is none)."""
        if not self.distance_scores_:
            return 1.0
        t = float(np.median(self.distance_scores_))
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
    def learn_one(self, x: Any, y: str) -> None:
        """Add one example ``x`` (D,) of class ``y``; a new ``y`` adds a class.

        Raises
        ------
        ShapeError
            If ``x`` is not a vector of the learned length D.
        ValidationError
            If ``x`` holds NaN/inf (or is zero under cosine), or ``y`` is not a
            non-empty str or is the ``unknown_label``.
        """
        owner = "NearestClassMean.learn_one"
        arr = self._prepare(self._check_x(x, "x", owner), "x", owner)
        if not isinstance(y, str) or not y:
            raise ValidationError(must("y", owner, "a non-empty str", y))
        if y == self.params.unknown_label:
            raise ValidationError(
                must("y", owner, f"a class other than the unknown label {y!r}", y)
            )
        # Prequential calibration: score x against the means before it joins them.
        if self.classes_:
            d = class_distances(arr[None, :], self.means_, self.params.metric)[0]
            if y in self.classes_:
                k = self.classes_.index(y)
                own = float(d[k])
                self.distance_scores_.append(own)
                others = np.delete(d, k)
                if others.size:
                    nearest_other = float(others.min())
                    self.ratio_scores_.append(own / nearest_other if nearest_other > 0 else 1.0)
        if y in self.classes_:
            k = self.classes_.index(y)
            self.sums_[k] += arr
            self.counts_[k] += 1.0
        else:
            if not self.classes_:
                self.sums_ = np.empty((0, arr.shape[0]))
            self.classes_.append(y)
            self.sums_ = np.vstack([self.sums_, arr[None, :]])
            self.counts_ = np.append(self.counts_, 1.0)

    def learn_many(self, X: Any, y: Sequence[str]) -> None:
        """``learn_one`` for each row of ``X`` (N, D) and label of ``y`` (N), in order.

        Everything is checked before anything is learned.
        """
        owner = "NearestClassMean.learn_many"
        arr = as_float_array(X, "X", owner, ndim=2)
        labels = list(y)
        if len(labels) != arr.shape[0]:
            raise ShapeError(must("y", owner, f"{arr.shape[0]} labels (one per row of X)", y))
        if self.classes_ and arr.shape[1] != self.feature_dim_:
            raise ShapeError(must("X", owner, f"an array of shape (N, {self.feature_dim_})", arr))
        for label in labels:
            if not isinstance(label, str) or not label or label == self.params.unknown_label:
                raise ValidationError(
                    must("y", owner, "non-empty str labels other than the unknown label", label)
                )
        if self.params.metric == "cosine" and (np.linalg.norm(arr, axis=1) == 0).any():
            raise ValidationError(must("X", owner, "free of zero rows (cosine metric)", arr))
        for row, label in zip(arr, labels, strict=True):
            self.learn_one(row, label)

    # -- prediction --------------------------------------------------------------------
    def _scores(self, X: FloatArray) -> tuple[FloatArray, FloatArray | None]:
        """Distances (N, K) and, with rejection on, the unknown pseudo-distance (N,)."""
        d = class_distances(X, self.means_, self.params.metric)
        theta = self.threshold_
        if theta is None:
            return d, None
        if self.params.rejection == "distance":
            return d, np.full(X.shape[0], theta)
        if d.shape[1] < 2:
            return d, None
        second = np.partition(d, 1, axis=1)[:, 1]
        return d, theta * second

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
            "distance_scores": np.asarray(self.distance_scores_, dtype=np.float64),
            "ratio_scores": np.asarray(self.ratio_scores_, dtype=np.float64),
        }

    @classmethod
    def from_state(cls, state: Mapping[str, Any]) -> NearestClassMean:
        """Rebuild a classifier from :meth:`get_state`'s output.

        Raises
        ------
        WeightsError
            If the state is malformed or of another version.
        """
        try:
            if int(state["version"]) != _STATE_VERSION:
                raise WeightsError(f"NCM state version {state['version']} is not {_STATE_VERSION}")
            model = cls(**dict(state["params"]))
            classes = [str(c) for c in state["classes"]]
            sums = np.asarray(state["sums"], dtype=np.float64)
            counts = np.asarray(state["counts"], dtype=np.float64)
            if classes:
                if sums.shape != (len(classes), sums.shape[1]) or counts.shape != (len(classes),):
                    raise WeightsError(
                        f"NCM state holds {len(classes)} classes but sums of shape "
                        f"{sums.shape} and counts of shape {counts.shape}"
                    )
                if (counts < 1).any() or not np.isfinite(sums).all():
                    raise WeightsError("NCM state holds non-positive counts or non-finite sums")
                model.classes_ = classes
                model.sums_ = sums
                model.counts_ = counts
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
    """Write ``model`` and the identity of the backbone its features came from to an ``.npz``."""
    state = model.get_state()
    meta = {
        "version": state["version"],
        "params": state["params"],
        "classes": state["classes"],
        "backbone": backbone_identity,
    }
    p = Path(path)
    with p.open("wb") as f:
        np.savez(
            f,
            meta=np.asarray(json.dumps(meta)),
            sums=state["sums"],
            counts=state["counts"],
            distance_scores=state["distance_scores"],
            ratio_scores=state["ratio_scores"],
        )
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
    try:
        with np.load(p, allow_pickle=False) as data:
            meta = json.loads(str(data["meta"]))
            state = {
                "version": meta["version"],
                "params": meta["params"],
                "classes": meta["classes"],
                "sums": data["sums"],
                "counts": data["counts"],
                "distance_scores": data["distance_scores"],
                "ratio_scores": data["ratio_scores"],
            }
            saved = str(meta["backbone"])
    except WeightsError:
        raise
    except Exception as e:  # OSError, BadZipFile, KeyError, JSONDecodeError, ...
        raise WeightsError(f"cannot read the classifier file {str(p)!r}: {e}") from e
    if backbone_identity is not None and saved != backbone_identity:
        raise WeightsError(
            f"the classifier file {str(p)!r} holds features of backbone {saved!r}, "
            f"not of {backbone_identity!r}; teach the objects again with this backbone"
        )
    return NearestClassMean.from_state(state), saved
