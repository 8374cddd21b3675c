"""Nearest-class-mean: learning, open-set rejection, invariances, state, errors."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from ctxmem.exceptions import (
    CtxmemWarning,
    NearDuplicateViewsWarning,
    NotFittedError,
    ShapeError,
    ValidationError,
    WeightsError,
)
from ctxmem.perception.ncm import (
    NearestClassMean,
    class_distances,
    gap_floors,
    load_classifier,
    nearest_other_gaps,
    save_classifier,
)

# Random and repeated training sets are near-duplicates by design here; the tests of that
# warning catch it explicitly.
pytestmark = pytest.mark.filterwarnings("ignore::ctxmem.exceptions.NearDuplicateViewsWarning")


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
    thetas = a.thresholds_
    for i in range(Xt.shape[0]):
        gaps = np.abs(da[i][:, None] - da[i][None, :])[~np.eye(da.shape[1], dtype=bool)]
        near_tie = gaps.size and gaps.min() < 1e-6
        near_theta = thetas is not None and abs(da[i].min() - thetas[da[i].argmin()]) < 1e-6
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


# -- the threshold's floor and near-duplicate views --------------------------------------
def _static_camera(seed: int = 0, noise: float = 1e-3) -> tuple[np.ndarray, list[str]]:
    """Five near-identical views each of two objects, as a fixed camera gives them."""
    rng = np.random.default_rng(seed)
    cup, milk = np.eye(8)[0] * 5 + 1, np.eye(8)[1] * 5 + 1
    X = np.array([c + rng.normal(0, noise, 8) for c in (cup,) * 5 + (milk,) * 5])
    return X, ["cup"] * 5 + ["milk"] * 5


def _quiet(ncm: NearestClassMean, X: np.ndarray, y: list[str]) -> NearestClassMean:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NearDuplicateViewsWarning)
        ncm.learn_many(X, y)
    return ncm


@pytest.mark.parametrize("metric", ["euclidean", "cosine"])
def test_near_duplicate_views_keep_a_threshold_from_the_class_means(metric: str) -> None:
    X, y = _static_camera()
    ncm = _quiet(NearestClassMean(metric=metric), X, y)
    assert ncm.threshold_ is not None and ncm.threshold_ < 0.02  # calibration collapsed
    thetas = ncm.thresholds_
    assert thetas is not None
    np.testing.assert_allclose(thetas, gap_floors(ncm.means_, metric, 0.5))
    moved = X[0] + np.random.default_rng(1).normal(0, 0.3, 8)  # the cup, seen from elsewhere
    assert ncm.predict_one(moved) == "cup"
    assert max(ncm.predict_proba_one(moved).items(), key=lambda kv: kv[1])[0] == "cup"
    assert ncm.predict_one(np.eye(8)[5] * 5) == "unknown"  # an object nobody taught
    bare = _quiet(NearestClassMean(metric=metric, gap_floor=0.0), X, y)
    assert bare.predict_one(moved) == "unknown"  # what the floor prevents


def test_floors_for_ratio_rejection_and_fixed_thresholds() -> None:
    X, y = _static_camera()
    ratio = _quiet(NearestClassMean(metric="euclidean", rejection="ratio"), X, y)
    assert ratio.thresholds_ is not None and ratio.thresholds_.tolist() == [0.5, 0.5]
    assert ratio.predict_one(X[0] + np.eye(8)[1] * 1.5) == "cup"  # d₁ < d₂ / 2
    assert ratio.predict_one((X[0] + X[5]) / 2) == "unknown"  # halfway: ambiguous
    fixed = _quiet(NearestClassMean(metric="euclidean", threshold=0.01), X, y)
    assert fixed.thresholds_ is not None and fixed.thresholds_.tolist() == [0.01, 0.01]
    one = _quiet(NearestClassMean(metric="euclidean"), X[:5], y[:5])
    assert one.thresholds_ is not None and one.thresholds_[0] == one.threshold_  # no other mean


def test_gap_floors_are_half_the_gap_and_half_the_angle() -> None:
    means = np.array([[0.0, 0.0], [4.0, 0.0], [0.0, 10.0]])
    np.testing.assert_allclose(nearest_other_gaps(means, "euclidean"), [4.0, 4.0, 10.0])
    np.testing.assert_allclose(gap_floors(means, "euclidean", 0.5), [2.0, 2.0, 5.0])
    orthogonal = np.eye(2)
    np.testing.assert_allclose(gap_floors(orthogonal, "cosine", 0.5), 1 - np.cos(np.pi / 4))
    assert gap_floors(means[:1], "euclidean", 0.5).tolist() == [0.0]


@given(
    arrays(np.float64, (4, 3), elements=st.floats(-10, 10)),
    arrays(np.float64, 3, elements=st.floats(-1, 1)),
    st.integers(0, 3),
)
def test_the_euclidean_floor_ball_is_won_by_its_own_mean(
    means: np.ndarray, direction: np.ndarray, k: int
) -> None:
    """Any point within the floor of mean k is at least as close to k as to any other mean."""
    floor = gap_floors(means, "euclidean", 0.5)[k]
    norm = np.linalg.norm(direction)
    if norm == 0 or floor == 0:
        return
    x = means[k] + direction / norm * floor * 0.999
    d = class_distances(x[None, :], means, "euclidean")[0]
    assert d[k] <= d.min() + 1e-9


@given(
    arrays(np.float64, (2, 3), elements=st.floats(0.1, 10)),
    arrays(np.float64, 3, elements=st.floats(-1, 1)),
)
def test_the_cosine_floor_is_inside_the_angle_bisector(
    means: np.ndarray, direction: np.ndarray
) -> None:
    floor = gap_floors(means, "cosine", 0.5)[0]
    u = means[0] / np.linalg.norm(means[0])
    side = direction - (direction @ u) * u  # a direction away from mean 0 on the sphere
    if np.linalg.norm(side) < 1e-6 or floor < 1e-9:
        return
    side /= np.linalg.norm(side)
    angle = np.arccos(1 - floor) * 0.999
    x = np.cos(angle) * u + np.sin(angle) * side
    d = class_distances(x[None, :], means, "cosine")[0]
    assert d[0] <= d[1] + 1e-9


def test_spread_is_welford_of_the_taught_examples() -> None:
    X, y = _blobs(4)
    ncm = NearestClassMean(metric="euclidean", rejection="none")
    ncm.learn_many(X[:9], y[:9])
    for row, label in zip(X[9:], y[9:], strict=True):
        ncm.learn_one(row, label)
    for k, label in enumerate(ncm.classes_):
        rows = X[[i for i, t in enumerate(y) if t == label]]
        rms = np.sqrt(((rows - rows.mean(axis=0)) ** 2).sum(axis=1).mean())
        assert ncm.spreads_[k] == pytest.approx(rms)


def test_near_duplicate_views_warn_once_per_class_and_only_then() -> None:
    assert issubclass(NearDuplicateViewsWarning, CtxmemWarning)
    assert issubclass(NearDuplicateViewsWarning, UserWarning)
    X, y = _static_camera()
    ncm = NearestClassMean(metric="euclidean")
    with pytest.warns(NearDuplicateViewsWarning, match="'cup' are near-duplicates") as caught:
        ncm.learn_many(X, y)
    assert len(caught) == 2  # cup and milk, once each
    assert "nearest other category" in str(caught[0].message)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ncm.learn_many(X, y)  # warned already
        varied, labels = _blobs(0)
        NearestClassMean(metric="euclidean").learn_many(varied, labels)  # no warning
    lonely = NearestClassMean(metric="cosine")
    with pytest.warns(NearDuplicateViewsWarning, match="teach a second category"):
        for row in X[:5]:
            lonely.learn_one(row, "cup")


def test_a_warning_turned_error_learns_nothing() -> None:
    X, y = _static_camera()
    ncm = NearestClassMean(metric="euclidean")
    with warnings.catch_warnings():
        warnings.simplefilter("error", NearDuplicateViewsWarning)
        with pytest.raises(NearDuplicateViewsWarning):
            ncm.learn_many(X, y)
    assert ncm.classes_ == [] and ncm.distance_scores_ == []


def test_state_keeps_spreads_and_reads_version_one(tmp_path: Path) -> None:
    X, y = _blobs(0)
    ncm = NearestClassMean()
    ncm.learn_many(X, y)
    clone = NearestClassMean.from_state(ncm.get_state())
    np.testing.assert_allclose(clone.spreads_, ncm.spreads_)
    np.testing.assert_allclose(clone.thresholds_, ncm.thresholds_)  # type: ignore[arg-type]
    old = ncm.get_state()
    old["version"] = 1
    del old["sq_dev"]
    legacy = NearestClassMean.from_state(old)
    assert np.isnan(legacy.spreads_).all()
    assert legacy.predict(X) == ncm.predict(X)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        legacy.learn_many(X[:3], y[:3])  # an unknown spread never warns
    bad = ncm.get_state()
    bad["sq_dev"] = -bad["sq_dev"]
    with pytest.raises(WeightsError, match="negative spreads"):
        NearestClassMean.from_state(bad)
    loaded, _ = load_classifier(save_classifier(tmp_path / "o.npz", ncm, "b"))
    np.testing.assert_allclose(loaded.spreads_, ncm.spreads_)


def test_learn_many_refuses_a_single_string_of_labels() -> None:
    ncm = NearestClassMean()
    with pytest.raises(ValidationError, match="not one str"):
        ncm.learn_many(np.ones((3, 2)), "cup")
    with pytest.raises(ValidationError, match="'gap_floor'"):
        NearestClassMean(gap_floor=1.5)
    ncm.learn_many(np.ones((0, 2)), [])
    assert ncm.classes_ == []
