"""The missing-item algebra and the product reasoner."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from ctxmem.exceptions import ShapeError, ValidationError
from ctxmem.predict import (
    MissingItem,
    MissingReport,
    log_missing_activation,
    missing_activation,
    saturate_seen,
    window_missing,
)
from ctxmem.reasoning import make_reasoner
from strategies import missing_problems

finite = st.floats(0.0, 5.0, allow_nan=False, allow_infinity=False)
problems = missing_problems


@given(problems())
def test_activation_bounds_and_sign(p: tuple[np.ndarray, ...]) -> None:
    x, c, lam = p
    for row in x:
        v = missing_activation(row, c, lam)
        assert v.shape == (c.shape[1],)
        assert v.dtype == np.float64
        assert ((v >= 0) & (v < 1)).all()
        # v_j > 0 exactly when x_j < c_ij for some cluster (each z^i_j > 0 iff x_j < c_ij)
        np.testing.assert_array_equal(v > 0, (row < c).any(axis=0))


def test_activation_by_hand() -> None:
    # two clusters; item 0 seen as learned, item 1 missing from both, item 2 in neither
    c = np.array([[1.0, 1.0, 0.0], [1.0, 0.5, 0.0]])
    lam = np.array([1.0, 2.0, 1.0])
    v = missing_activation([1.0, 0.0, 0.0], c, lam)
    np.testing.assert_allclose(v, [0.0, (np.exp(-2.0) + np.exp(-1.0)) / 2, 0.0])


def test_equality_is_not_missing() -> None:
    # the paper writes "> 1": with equality kept, x == c would count as missing
    assert missing_activation([1.0, 0.0], [[1.0, 0.0]], [1.0, 1.0]).tolist() == [0.0, 0.0]


def test_tiny_differences_stay_strictly_inside_bounds() -> None:
    v = missing_activation([1.0 - 1e-15, 0.0], [[1.0, 1.0]], [1e-300, 1e6])
    assert 0.0 < v[0] < 1.0  # exp() rounds to 1: kept just below 1
    assert v[1] > 0.0  # exp(-1e6) underflows: floored at the smallest normal double
    assert np.isfinite(log_missing_activation([0.0, 0.0], [[1.0, 1.0]], [1.0, 1e6])).all()


@given(problems(presence=True))
def test_presence_lvs_reduce_to_the_set_formula(p: tuple[np.ndarray, ...]) -> None:
    x, c, lam = p
    missing, strength = window_missing(x, c, lam)
    held = (c > 0).any(axis=0)
    seen = (x > 0).any(axis=0) if len(x) else np.zeros(c.shape[1], bool)
    np.testing.assert_array_equal(missing, held & ~seen)
    assert ((strength > 0) == missing).all()


@given(problems(), st.randoms(use_true_random=False))
def test_window_is_order_invariant(p: tuple[np.ndarray, ...], rnd: object) -> None:
    x, c, lam = p
    perm = np.random.default_rng(len(x)).permutation(len(x))
    m1, s1 = window_missing(x, c, lam)
    m2, s2 = window_missing(x[perm], c, lam)
    np.testing.assert_array_equal(m1, m2)
    np.testing.assert_allclose(s1, s2, rtol=1e-12)


@given(problems(), hnp.arrays(np.float64, 6, elements=finite))
def test_adding_an_observation_never_adds_a_missing_item(
    p: tuple[np.ndarray, ...], extra: np.ndarray
) -> None:
    x, c, lam = p
    more = np.vstack([x, extra[: c.shape[1]]])
    before, _ = window_missing(x, c, lam)
    after, _ = window_missing(more, c, lam)
    assert not (after & ~before).any()


def test_long_window_of_tiny_activations_does_not_underflow() -> None:
    c = np.array([[1.0, 1.0]])
    lam = np.array([30.0, 1.0])
    x = np.zeros((100_000, 2))
    x[:, 1] = 1.0  # item 1 always seen; item 0 never: each v = exp(-30) ~ 1e-13
    assert np.prod(np.full(100_000, np.exp(-30.0))) == 0.0  # the naive product underflows
    missing, strength = window_missing(x, c, lam)
    assert missing.tolist() == [True, False]
    np.testing.assert_allclose(strength[0], np.exp(-30.0), rtol=1e-9)


def test_empty_window_reports_every_held_item() -> None:
    missing, strength = window_missing(np.zeros((0, 3)), [[1.0, 0.0, 0.2]], [1.0, 1.0, 1.0])
    assert missing.tolist() == [True, False, True]
    assert strength.tolist() == [1.0, 0.0, 1.0]


@pytest.mark.parametrize(
    ("args", "exc", "text"),
    [
        (([1.0, 0.0], [[1.0, 0.0, 0.0]], [1.0, 1.0, 1.0]), ShapeError, "'x' parameter"),
        (([1.0, 0.0], [1.0, 0.0], [1.0, 1.0]), ShapeError, "'centroids' parameter"),
        (([1.0, 0.0], np.zeros((0, 2)), [1.0, 1.0]), ShapeError, "at least one cluster"),
        (([1.0, 0.0], [[1.0, 0.0]], [1.0]), ShapeError, "'lambdas' parameter"),
        (([1.0, 0.0], [[1.0, 0.0]], [1.0, 0.0]), ValidationError, "strictly positive"),
        (([-1.0, 0.0], [[1.0, 0.0]], [1.0, 1.0]), ValidationError, "non-negative"),
        (([np.nan, 0.0], [[1.0, 0.0]], [1.0, 1.0]), ValidationError, "NaN"),
        (([np.inf, 0.0], [[1.0, 0.0]], [1.0, 1.0]), ValidationError, "infinities"),
    ],
)
def test_bad_shapes_and_values(args: tuple[object, ...], exc: type, text: str) -> None:
    with pytest.raises(exc, match=text):
        missing_activation(*args)


def test_window_shape_errors() -> None:
    with pytest.raises(ShapeError, match="'lvs' parameter of window_missing"):
        window_missing(np.zeros((3, 2)), [[1.0, 1.0, 1.0]], [1.0, 1.0, 1.0])
    with pytest.raises(ShapeError):
        window_missing(np.zeros(3), [[1.0, 1.0, 1.0]], [1.0, 1.0, 1.0])


def test_report_storage_and_serialisation() -> None:
    r = MissingReport(4, "product", (MissingItem("milk", 0.5), MissingItem("cereal", 0.2)))
    s = r.with_storage({"cereal": "storage_space"})
    assert (s.missing, s.in_storage) == (("milk",), ("cereal",))
    assert r.in_storage == ()  # the original is unchanged
    d = s.to_dict()
    assert d["items"][1]["explanation"] == {"spare_in": "storage_space"}
    assert s.item("bread") is None


def test_reasoner_registry() -> None:
    with pytest.raises(ValidationError, match="'reasoner' parameter of make_reasoner"):
        make_reasoner("oracle")
    with pytest.raises(ValidationError):
        make_reasoner(3)  # type: ignore[arg-type]


@given(problems(presence=True))
def test_seen_is_seen_leaves_presence_lvs_bit_identical(p: tuple[np.ndarray, ...]) -> None:
    x, c, lam = p
    out = saturate_seen(x, c)
    assert out.tobytes() == x.tobytes()
    for got, want in zip(window_missing(out, c, lam), window_missing(x, c, lam), strict=True):
        assert got.tobytes() == want.tobytes()


@given(problems())
def test_seen_is_seen_any_detection_zeroes_the_factor(p: tuple[np.ndarray, ...]) -> None:
    x, c, lam = p
    missing, _ = window_missing(saturate_seen(x, c), c, lam)
    seen = (x > 0).any(axis=0)
    assert not (missing & seen).any()  # an item detected at all is never missing
    # and the set formula holds for any LVs: held and never detected
    np.testing.assert_array_equal(missing, (c > 0).any(axis=0) & ~seen)
