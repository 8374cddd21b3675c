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


@given(problems())
def test_the_strength_of_an_item_is_its_geometric_mean_activation(
    p: tuple[np.ndarray, ...],
) -> None:
    x, c, lam = p
    missing, strength = window_missing(x, c, lam)
    if len(x) == 0:
        return
    logs = np.array([log_missing_activation(row, c, lam) for row in x])  # (N, d)
    np.testing.assert_array_equal(missing, np.isfinite(logs).all(axis=0) & (c > 0).any(axis=0))
    for j in np.flatnonzero(missing):
        assert strength[j] == pytest.approx(np.exp(logs[:, j].mean()), rel=1e-12)
    assert (strength[~missing] == 0).all()


def test_one_view_gives_each_item_its_own_strength() -> None:
    c, lam = [[1.0, 1.0, 1.0]], [1.0, 2.0, 3.0]
    missing, strength = window_missing([[0.0, 0.0, 1.0]], c, lam)
    assert missing.tolist() == [True, True, False]
    np.testing.assert_allclose(strength, [np.exp(-1.0), np.exp(-2.0), 0.0])


def test_a_long_window_is_the_window_of_its_views_in_blocks() -> None:
    rng = np.random.default_rng(0)
    c = rng.uniform(0.0, 1.0, (200, 100))  # 20 000 entries: blocks of 400 views
    lam = rng.uniform(0.5, 3.0, 100)
    x = rng.uniform(0.0, 0.9, (402, 100))  # a full block and two views
    x[:, 3] = 2.0  # always seen at least as strongly as held
    missing, strength = window_missing(x, c, lam)
    logs = np.array([log_missing_activation(row, c, lam) for row in x])
    assert not missing[3] and missing.sum() == 99
    np.testing.assert_allclose(strength[missing], np.exp(logs.mean(axis=0))[missing], rtol=1e-10)
    seen = x.copy()
    seen[401, 5] = 5.0  # one view in the last block sees item 5: it is not missing
    seen[0, 6] = 5.0  # nor item 6, seen in the first block only
    missing_now = window_missing(seen, c, lam)[0]
    assert not missing_now[5] and not missing_now[6] and missing_now.sum() == 97


def test_log_activation_is_the_log_of_the_mean_over_clusters() -> None:
    c = np.array([[1.0, 0.0], [0.5, 2.0], [3.0, 0.0]])
    lam = np.array([2.0, 0.5])
    x = np.array([0.25, 1.0])
    z = np.where(x < c, np.exp(lam * (x - c)), 0.0)
    np.testing.assert_allclose(log_missing_activation(x, c, lam), np.log(z.mean(axis=0)))
    np.testing.assert_allclose(missing_activation(x, c, lam), z.mean(axis=0))
    # nothing missing anywhere: -inf and 0, never NaN
    assert log_missing_activation([5.0, 5.0], c, lam).tolist() == [-np.inf, -np.inf]
    assert missing_activation([5.0, 5.0], c, lam).tolist() == [0.0, 0.0]
    # huge exponents: the largest term leads, the mean is still exact
    far = log_missing_activation([0.0], [[1.0], [2.0]], [800.0])
    np.testing.assert_allclose(far, [-800.0 + np.log(0.5)])


def test_a_seen_count_or_confidence_rises_to_what_any_cluster_holds() -> None:
    c = [[2.0, 0.5, 0.0], [1.0, 1.0, 0.0]]
    out = saturate_seen([[1.0, 0.2, 0.3], [0.0, 3.0, 0.0]], c)
    np.testing.assert_array_equal(out, [[2.0, 1.0, 0.3], [0.0, 3.0, 0.0]])
    assert saturate_seen(np.zeros((0, 2)), np.zeros((0, 2))).shape == (0, 2)
    np.testing.assert_array_equal(saturate_seen([[0.5, 0.0]], np.zeros((0, 2))), [[0.5, 0.0]])
    with pytest.raises(ShapeError, match="'lvs' parameter of saturate_seen"):
        saturate_seen([[1.0]], c)
    with pytest.raises(ValidationError, match="'lvs' parameter of saturate_seen"):
        saturate_seen([[-1.0, 0.0, 0.0]], c)


def test_a_report_finds_its_items_by_any_spelling() -> None:
    r = MissingReport(2, "product", (MissingItem("Orange Juice", 0.4),))
    assert r.item("  orange JUICE ") is r.items[0]
    assert r.item(3) is None  # type: ignore[arg-type]
    assert MissingReport(1, "product").item("milk") is None


def test_a_report_as_a_dictionary() -> None:
    item = MissingItem("milk", 0.5, probability=0.75, explanation={"last_seen": None})
    r = MissingReport(4, "probabilistic", (item,)).with_storage({"milk": "pantry"})
    assert r.to_dict() == {
        "day": 4,
        "reasoner": "probabilistic",
        "missing": [],
        "in_storage": ["milk"],
        "items": [
            {
                "name": "milk",
                "strength": 0.5,
                "in_storage": True,
                "probability": 0.75,
                "explanation": {"last_seen": None, "spare_in": "pantry"},
            }
        ],
    }
    assert item.to_dict()["explanation"] is not item.explanation  # a copy
    assert MissingItem("x", 0.1).to_dict()["in_storage"] is False


def test_a_report_reads_as_a_short_table() -> None:
    items = (
        MissingItem("milk", 0.123456, explanation={"expected_in": ["kitchen"]}),
        MissingItem("rice", 0.5, in_storage=True, explanation={"spare_in": "pantry"}),
        MissingItem("tea", 0.25, in_storage=True),
    )
    text = repr(MissingReport(3, "product", items))
    first, *lines = text.splitlines()
    rest = [" | ".join(cell.strip() for cell in line.split("|")) for line in lines]
    assert first == (
        "MissingReport · day 3 · product reasoner · to buy: milk · in storage: rice, tea"
    )
    assert rest[0].split(" | ") == ["item", "strength", "to do", "why"]
    assert rest[2].split(" | ")[:4] == ["milk", "0.123", "buy", "expected in: kitchen"]
    assert rest[3].split(" | ") == ["rice", "0.5", "fetch: pantry", ""]  # where, not why
    assert rest[4].split(" | ")[:3] == ["tea", "0.25", "fetch from storage"]
    assert all(len(line) <= 100 for line in text.splitlines())
    empty = repr(MissingReport(1, "product"))
    assert empty.splitlines()[1] == "nothing missing" and "to buy: —" in empty


def test_a_long_reason_is_cut_before_a_long_name() -> None:
    name = "extra virgin olive oil from the farm shop down the road, tin"  # 60 columns
    why = {"expected_in": ["kitchen", "pantry", "the attic"]}  # 39 columns of reason
    text = repr(MissingReport(1, "product", (MissingItem(name, 0.5, explanation=why),)))
    row = text.splitlines()[3]
    assert len(row) <= 100 and row.startswith(name + " | ") and row.endswith("…")


def test_a_probabilistic_report_shows_the_probability() -> None:
    r = MissingReport(3, "probabilistic", (MissingItem("milk", 0.9, probability=0.8),))
    head, _, row = repr(r).splitlines()[1:]
    assert head.split("|")[1].strip() == "P(gone)" and row.split("|")[1].strip() == "0.8"


def test_a_report_in_html_escapes_every_name() -> None:
    r = MissingReport(2, "<b>", (MissingItem("<milk>", 0.5, explanation={"spare_in": "<p>"}),))
    r = r.with_storage({"<milk>": "<p>"})
    page = r._repr_html_()
    assert "<milk>" not in page and "&lt;milk&gt;" in page and "fetch: &lt;p&gt;" in page
    assert "&lt;b&gt; reasoner" in page
    assert MissingReport(2, "product")._repr_html_() == (
        "<p>MissingReport · day 2 · product reasoner · to buy: — · in storage: —: "
        "nothing missing.</p>"
    )


def test_the_reasoners_moved_but_are_found_here_with_a_warning() -> None:
    import ctxmem.predict as predict
    from ctxmem.reasoning import ProductReasoner

    moved = "ctxmem.predict.ProductReasoner moved to ctxmem.reasoning.product.ProductReasoner"
    with pytest.warns(DeprecationWarning, match=moved):
        assert predict.ProductReasoner is ProductReasoner
    assert "ProbabilisticReasoner" in dir(predict) and "window_missing" in dir(predict)
    with pytest.raises(AttributeError, match="has no attribute 'Oracle'"):
        predict.Oracle  # noqa: B018


def test_a_window_of_negative_views_is_refused() -> None:
    with pytest.raises(ValidationError, match="'lvs' parameter of window_missing must be non-neg"):
        window_missing([[1.0, -0.5]], [[1.0, 1.0]], [1.0, 1.0])
    with pytest.raises(ShapeError, match="'centroids' parameter of saturate_seen"):
        saturate_seen([[1.0, 0.0]], [1.0, 1.0])
    with pytest.raises(ValidationError, match="'lambdas' parameter of window_missing"):
        window_missing([[1.0, 0.0]], [[1.0, 1.0]], [1.0, -1.0])
