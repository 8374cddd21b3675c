"""Nearest-class-mean: learning, open-set rejection, invariances, state, errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from ctxmem.exceptions import NotFittedError, ShapeError, ValidationError, WeightsError
from ctxmem.perception.ncm import (
    NearestClassMean,
    class_distances,
    load_classifier,
    save_classifier,
)


def _blobs(seed: int, n: int = 6, d: int = 8, spread: float = 0.3) -> tuple[np.ndarray, list[str]]:
    rng = np.random.default_rng(seed)
    centres = {"cup": np.eye(d)[0] * 5, "milk": np.eye(d)[1] * 5, "book": np.eye(d)[2] * 5}
    X, y = [], []
    for _ in range(n):
        for label, c in centres.items():
            X.append(c + rng.normal(0, spread, d))
            y.append(label)
    return np.array(X), y


# -- small named strategies ------------------------------------------------------------
finite = st.floats(-50, 50, allow_nan=False, allow_infinity=False)
training_sets = st.integers(2, 5).flatmap(
    lambda d: st.tuples(
        arrays(np.float64, st.tuples(st.integers(2, 10), st.just(d)), elements=finite),
        st.lists(st.sampled_from(["a", "b", "c"]), min_size=10, max_size=10),
        arrays(np.float64, (4, d), elements=finite),
        arrays(np.float64, d, elements=finite),
    )
)


def test_learns_and_predicts_blobs() -> None:
    X, y = _blobs(0)
    ncm = NearestClassMean(metric="euclidean", rejection="none")
    for row, label in zip(X, y, strict=True):
        ncm.learn_one(row, label)
    assert ncm.classes_ == ["cup", "milk", "book"]
    assert ncm.counts_.tolist() == [6, 6, 6]
    Xt, yt = _blobs(1)
    assert ncm.predict(Xt) == yt
    proba = ncm.predict_proba_one(Xt[0])
    assert set(proba) == {"cup", "milk", "book"}
    assert abs(sum(proba.values()) - 1) < 1e-12
    assert max(proba, key=proba.__getitem__) == "cup"


def test_incremental_new_class_any_time() -> None:
    X, y = _blobs(0)
    ncm = NearestClassMean(metric="cosine", rejection="none")
    ncm.learn_many(X[:6], y[:6])
    ncm.learn_one(np.eye(8)[5] * 5, "honey")  # a new category, one example
    assert ncm.classes_[-1] == "honey"
    assert ncm.predict_one(np.eye(8)[5] * 4 + 0.1) == "honey"


@pytest.mark.parametrize("metric", ["euclidean", "cosine"])
def test_distance_rejection_turns_clutter_into_unknown(metric: str) -> None:
    X, y = _blobs(0)
    ncm = NearestClassMean(metric=metric, rejection="distance", quantile=1.0, margin=1.5)
    ncm.learn_many(X, y)
    assert ncm.threshold_ is not None
    Xt, yt = _blobs(2)
    assert ncm.predict(Xt) == yt  # true objects are kept
    clutter = np.random.default_rng(3).normal(0, 1, (20, 8)) + np.eye(8)[7] * 5
    assert set(ncm.predict(clutter)) == {"unknown"}
    proba = ncm.predict_proba_one(clutter[0])
    assert max(proba, key=proba.__getitem__) == "unknown"


def test_ratio_rejection_refuses_ambiguous_crops() -> None:
    X, y = _blobs(0)
    ncm = NearestClassMean(metric="euclidean", rejection="ratio", quantile=1.0, margin=1.2)
    ncm.learn_many(X, y)
    assert ncm.threshold_ is not None
    between = (np.eye(8)[0] + np.eye(8)[1]) * 2.5  # halfway between cup and milk
    assert ncm.predict_one(between) == "unknown"
    assert ncm.predict_one(np.eye(8)[0] * 5) == "cup"


def test_fixed_threshold_and_too_little_calibration() -> None:
    ncm = NearestClassMean(metric="euclidean", rejection="distance")
    ncm.learn_one(np.zeros(2), "cup")
    assert ncm.threshold_ is None  # no calibration scores yet: nothing rejected
    assert ncm.predict_one(np.array([100.0, 0.0])) == "cup"
    fixed = NearestClassMean(metric="euclidean", threshold=1.0)
    fixed.learn_one(np.zeros(2), "cup")
    assert fixed.predict_one(np.array([0.5, 0.0])) == "cup"
    assert fixed.predict_one(np.array([2.0, 0.0])) == "unknown"


@given(training_sets)
def test_euclidean_ncm_is_translation_invariant(case: tuple) -> None:
    X, labels, Xt, shift = case
    y = labels[: X.shape[0]]
    a = NearestClassMean(metric="euclidean", rejection="distance", min_calibration=1)
    b = NearestClassMean(metric="euclidean", rejection="distance", min_calibration=1)
    a.learn_many(X, y)
    b.learn_many(X + shift, y)
    da = class_distances(Xt, a.means_, "euclidean")
    db = class_distances(Xt + shift, b.means_, "euclidean")
    np.testing.assert_allclose(da, db, atol=1e-6)
    # compare decisions only where no tie or threshold is within rounding error
    pa, pb = a.predict(Xt), b.predict(Xt + shift)
    theta = a.threshold_
    for i in range(Xt.shape[0]):
        gaps = np.abs(da[i][:, None] - da[i][None, :])[~np.eye(da.shape[1], dtype=bool)]
        near_tie = gaps.size and gaps.min() < 1e-6
        near_theta = theta is not None and abs(da[i].min() - theta) < 1e-6
        if not (near_tie or near_theta):
            assert pa[i] == pb[i]


@given(training_sets)
def test_predict_is_argmax_of_proba_and_state_round_trips(case: tuple) -> None:
    X, labels, Xt, _ = case
    ncm = NearestClassMean(metric="euclidean", rejection="distance", min_calibration=1)
    ncm.learn_many(X, labels[: X.shape[0]])
    clone = NearestClassMean.from_state(ncm.get_state())
    assert clone.predict(Xt) == ncm.predict(Xt)
    cols, p = ncm.predict_proba(Xt)
    np.testing.assert_allclose(p.sum(axis=1), 1.0)
    for i, label in enumerate(ncm.predict(Xt)):
        # the argmax agrees unless two scores tie to rounding
        top = np.sort(p[i])[::-1]
        if top[0] - top[1] > 1e-9:
            assert cols[int(p[i].argmax())] == label


@given(arrays(np.float64, (6, 3), elements=finite), st.floats(0.1, 10))
def test_cosine_ncm_ignores_feature_scale(X: np.ndarray, scale: float) -> None:
    X = X + 100.0  # keep rows away from zero
    y = ["a", "b", "a", "b", "a", "b"]
    a = NearestClassMean(metric="cosine", rejection="none")
    b = NearestClassMean(metric="cosine", rejection="none")
    a.learn_many(X, y)
    b.learn_many(X * scale, y)
    np.testing.assert_allclose(a.means_, b.means_, atol=1e-9)


def test_errors_are_clear_and_leave_state_unchanged() -> None:
    ncm = NearestClassMean(metric="euclidean")
    with pytest.raises(NotFittedError, match="learn_one"):
        ncm.predict_one(np.zeros(3))
    ncm.learn_one(np.zeros(3), "cup")
    before = ncm.get_state()
    with pytest.raises(ShapeError, match="length 3"):
        ncm.learn_one(np.zeros(4), "cup")
    with pytest.raises(ValidationError, match="NaN"):
        ncm.learn_one(np.array([0.0, np.nan, 0.0]), "cup")
    with pytest.raises(ValidationError, match="unknown label"):
        ncm.learn_one(np.zeros(3), "unknown")
    with pytest.raises(ValidationError, match="'y'"):
        ncm.learn_one(np.zeros(3), 3)  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="'y'"):
        ncm.learn_many(np.zeros((2, 3)), ["cup", ""])
    with pytest.raises(ShapeError, match="shape"):
        ncm.predict(np.zeros((2, 5)))
    after = ncm.get_state()
    assert after["classes"] == before["classes"]
    np.testing.assert_array_equal(after["sums"], before["sums"])
    with pytest.raises(ValidationError, match="'metric'"):
        NearestClassMean(metric="manhattan")
    with pytest.raises(ValidationError, match="'quantile'"):
        NearestClassMean(quantile=1.5)
    with pytest.raises(ValidationError, match="non-zero"):
        NearestClassMean(metric="cosine").learn_one(np.zeros(3), "cup")


def test_save_load_refuses_other_backbone_and_bad_files(tmp_path: Path) -> None:
    X, y = _blobs(0)
    ncm = NearestClassMean()
    ncm.learn_many(X, y)
    path = save_classifier(tmp_path / "objects.npz", ncm, "efficientnet-lite0:abc")
    loaded, identity = load_classifier(path, "efficientnet-lite0:abc")
    assert identity == "efficientnet-lite0:abc"
    assert loaded.predict(X) == ncm.predict(X)
    assert loaded.threshold_ == ncm.threshold_
    with pytest.raises(WeightsError, match="resnet18:def"):
        load_classifier(path, "resnet18:def")
    broken = tmp_path / "broken.npz"
    broken.write_bytes(path.read_bytes()[:100])
    with pytest.raises(WeightsError, match="broken.npz"):
        load_classifier(broken)
