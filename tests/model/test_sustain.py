"""Tests of ctxmem.sustain: conformance, the learner contract, bad input, properties."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from ctxmem.exceptions import NotFittedError, ShapeError, ValidationError
from ctxmem.sustain import (
    LAMBDA_FLOOR,
    DimensionLayout,
    Sustain,
    SustainParams,
    cluster_activations,
    competition_outputs,
    dimension_distances,
    humble_targets,
    lambda_step,
    response_probabilities,
)
from strategies import labelled_trials, mixed_dims, nominal_dims, stimulus, sustain_params

SHEPARD = SustainParams(r=9.01245, beta=1.252233, d=16.924073, eta=0.092327, tau=0.0)

# The 16 trials of the published Type I reference trace, in order: 6 stimulus units, then the label.
TYPE_I_TRIALS = (
    "010110A", "011001A", "101001B", "101010B", "100110B", "010101A",
    "011010A", "100101B", "101001B", "101010B", "100110B", "010110A",
    "010101A", "011010A", "011001A", "100101B",
)  # fmt: skip

TYPE_I_P_A = [
    0.5000000, 0.7048023, 0.6914555, 0.3314012, 0.3007559, 0.8508128, 0.8982222, 0.1217004,
    0.0401654, 0.0188616, 0.0095516, 0.9793772, 0.9918582, 0.9965313, 0.9986130, 0.0020124,
]  # fmt: skip


def type_i_trials() -> list[tuple[np.ndarray, str]]:
    return [(np.array([float(c) for c in t[:6]]), t[6]) for t in TYPE_I_TRIALS]


def fresh(**kw: object) -> Sustain:
    return Sustain(SHEPARD, dims=[2, 2, 2], labels=["A", "B"], **kw)  # type: ignore[arg-type]


def trained(dims: list[object], trials: list[tuple[np.ndarray, str]], **kw: object) -> Sustain:
    m = Sustain(kw.pop("params", SHEPARD), dims=dims, **kw)  # type: ignore[arg-type]
    for x, y in trials:
        m.learn_one(x, y)
    return m


# --------------------------------------------------------------------------- conformance


@pytest.mark.parametrize("declared", [True, False], ids=["labels-declared", "labels-discovered"])
def test_type_i_trace_matches_published_reference(declared: bool) -> None:
    # Built without declaring the labels: they are discovered as they arrive.
    m = fresh() if declared else Sustain(SHEPARD, dims=[2, 2, 2])
    p_a = [m.learn_one(x, y).proba["A"] for x, y in type_i_trials()]
    np.testing.assert_allclose(p_a, TYPE_I_P_A, atol=1e-6, rtol=0)
    assert m.n_clusters_ == 2
    np.testing.assert_allclose(m.lambdas_, [2.477232, 1.527723, 1.473505], atol=1e-6, rtol=0)
    assert m.cluster_labels_ == ("A", "B")
    assert m.centroids_.shape == (2, 6)


def test_type_i_recruits_on_first_trial_and_on_first_b() -> None:
    m = fresh()
    results = [m.learn_one(x, y) for x, y in type_i_trials()]
    assert [r.recruited for r in results].count(True) == 2
    assert results[0].recruited and results[0].winner == 0
    assert results[2].recruited and results[2].winner == 1
    # a Type I cluster ends near the prototype: exact on the relevant dimension
    np.testing.assert_allclose(m.centroids_[0, :2], [0.0, 1.0])
    np.testing.assert_allclose(m.centroids_[1, :2], [1.0, 0.0])


def test_pure_functions_by_hand() -> None:
    lay = DimensionLayout.parse([2, "continuous"])
    x = np.array([1.0, 0.0, 2.5])
    h = np.array([[0.0, 1.0, 1.0], [1.0, 0.0, 2.5]])
    mu = dimension_distances(x, h, lay.membership)
    np.testing.assert_allclose(mu, [[1.0, 1.5], [0.0, 0.0]])
    lam = np.array([1.0, 2.0])
    act = cluster_activations(mu, lam, r=1.0)
    np.testing.assert_allclose(act, [(np.exp(-1.0) + 2 * np.exp(-3.0)) / 3.0, 1.0])
    out = competition_outputs(act, beta=2.0)
    np.testing.assert_allclose(out, act**2 / np.sum(act**2) * act)
    np.testing.assert_allclose(response_probabilities(np.array([0.0, 0.0]), 5.0), [0.5, 0.5])
    t = humble_targets(np.array([1.3, 0.2, -0.4]), np.array([True, False, False]))
    np.testing.assert_allclose(t, [1.3, 0.0, -0.4])
    new = lambda_step(np.array([1.0, 1.0]), np.array([0.0, 2.0]), eta=0.5)
    np.testing.assert_allclose(new, [1.5, 1.0 - 0.5 * np.exp(-2.0)])


def test_lambda_floor_keeps_lambda_positive_on_far_continuous_values() -> None:
    # λμ = 2 with μ = 100: eq. 13 alone would give 0.02 - 0.135 < 0
    new = lambda_step(np.array([0.02]), np.array([100.0]), eta=1.0)
    assert new[0] == LAMBDA_FLOOR


def test_activation_has_no_overflow_for_large_lambda() -> None:
    mu = np.array([[0.0, 1.0]])
    act = cluster_activations(mu, np.array([1e40, 1e40]), r=9.0)
    np.testing.assert_allclose(act, [0.5])


# --------------------------------------------------------------------------- contract


def test_continuous_constructor_shapes() -> None:
    m = Sustain.continuous(4, labels=["kitchen", "office"])
    assert m.layout.dims == ("continuous",) * 4
    m.learn_one([1.0, 0.0, 2.0, 0.0], "kitchen")
    m.learn_one([0.0, 1.0, 0.0, 3.0], "office")
    m.learn_one([0.0, 1.0, 0.0, 2.5], "office")
    assert m.centroids_.shape == (2, 4)
    assert m.lambdas_.shape == (4,)
    assert m.weights_.shape == (2, 2)
    assert m.cluster_labels_ == ("kitchen", "office")
    assert m.predict_one([1.0, 0.0, 2.0, 0.0]) == "kitchen"
    same = Sustain(None, dims=["continuous"] * 4)
    assert same.layout.dims == m.layout.dims


def test_labels_are_discovered_as_they_arrive() -> None:
    m = Sustain(SHEPARD, dims=[2, 2])
    r1 = m.learn_one([1, 0, 1, 0], "x")
    # one known label: the softmax also spans the nominal dimension's value not seen yet
    assert r1.proba == {"x": 0.5}
    r2 = m.learn_one([0, 1, 0, 1], "y")
    assert set(r2.proba) == {"x", "y"} and m.labels_ == ("x", "y")
    assert m.weights_.shape == (2, 2)
    assert m.predict_one([0, 1, 0, 1]) == "y"


def test_learned_state_is_read_only() -> None:
    m = fresh()
    m.learn_one(type_i_trials()[0][0], "A")
    with pytest.raises(ValueError):
        m.centroids_[0, 0] = 5.0
    with pytest.raises(ValueError):
        m.lambdas_[0] = 5.0


def test_recruit_wins_even_when_tied_with_an_older_cluster() -> None:
    m = fresh()
    x = np.array([1.0, 0.0, 1.0, 0.0, 1.0, 0.0])
    m.learn_one(x, "A")
    res = m.learn_one(x, "B")
    assert res.recruited and res.winner == 1 and res.activation == 1.0
    assert m.cluster_labels_ == ("A", "B")


def test_ties_go_to_earliest_cluster() -> None:
    m = Sustain(SHEPARD, dims=[2, 2], labels=["A", "B"])
    m.learn_one([1, 0, 1, 0], "A")
    m.learn_one([0, 1, 0, 1], "B")
    # equidistant from both clusters, label A: cluster 0 wins, no recruit
    res = m.learn_one([1, 0, 0, 1], "A")
    assert res.winner == 0 and not res.recruited


def test_unsupervised_recruitment_follows_tau() -> None:
    far = [np.array([1.0, 0, 1, 0, 1, 0]), np.array([0.0, 1, 0, 1, 0, 1])]
    strict = Sustain(SustainParams(tau=0.9), dims=[2, 2, 2])
    lax = Sustain(SustainParams(tau=0.0), dims=[2, 2, 2])
    for x in far:
        strict.learn_one(x)
        lax.learn_one(x)
    assert strict.n_clusters_ == 2 and strict.cluster_labels_ == (None, None)
    assert lax.n_clusters_ == 1
    assert strict.weights_.shape == (2, 0)
    with pytest.raises(NotFittedError):
        strict.predict_proba_one(far[0])


def test_supervised_trial_recruits_when_winner_is_unsupervised() -> None:
    m = Sustain(SHEPARD, dims=[2, 2])
    m.learn_one([1, 0, 1, 0])
    res = m.learn_one([1, 0, 1, 0], "A")
    assert res.recruited and m.cluster_labels_ == (None, "A")


def test_learn_many_is_learn_one_in_the_drawn_order() -> None:
    trials = type_i_trials()
    X = np.stack([x for x, _ in trials])
    y = [lab for _, lab in trials]
    a = fresh()
    res = a.learn_many(X, y, epochs=2, rng=7)
    b = fresh()
    gen = np.random.default_rng(7)
    expected = []
    for _ in range(2):
        for i in gen.permutation(len(y)):
            expected.append(b.learn_one(X[i], y[i]).proba)
    assert [r.proba for r in res] == expected
    np.testing.assert_array_equal(a.centroids_, b.centroids_)
    c = fresh()
    c.learn_many(X, y, shuffle=False)
    d = fresh()
    for x, lab in trials:
        d.learn_one(x, lab)
    np.testing.assert_array_equal(c.lambdas_, d.lambdas_)


def test_learn_many_uses_the_model_seed() -> None:
    trials = type_i_trials()
    X = np.stack([x for x, _ in trials])
    y = [lab for _, lab in trials]
    a, b = fresh(seed=3), fresh(seed=3)
    a.learn_many(X, y, epochs=3)
    b.learn_many(X, y, epochs=3)
    np.testing.assert_array_equal(a.centroids_, b.centroids_)


# --------------------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("r", 0.0),
        ("r", -1.0),
        ("beta", 0.0),
        ("d", -2.0),
        ("eta", 0.0),
        ("eta", 1.5),
        ("tau", -0.1),
        ("tau", 1.01),
        ("r", float("nan")),
        ("d", float("inf")),
        ("beta", "2"),
        ("eta", True),
    ],
)
def test_bad_params_are_refused_by_name(name: str, value: object) -> None:
    with pytest.raises(ValidationError, match=f"'{name}' parameter of SustainParams"):
        SustainParams(**{name: value})  # type: ignore[arg-type]


@pytest.mark.parametrize(
    "dims", [[], "222", [0], [2, 0], [2, "cont"], [True], [2.5], None, 3, [[2]]]
)
def test_malformed_dims_are_refused(dims: object) -> None:
    with pytest.raises(ValidationError, match="dims"):
        Sustain(SHEPARD, dims=dims)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"params": "fast"}, "'params'"),
        ({"labels": "AB"}, "'labels'"),
        ({"labels": ["A", "A"]}, "repeated"),
        ({"labels": [None]}, "'labels'"),
        ({"seed": -1}, "'seed'"),
    ],
)
def test_bad_constructor_arguments(kw: dict[str, object], match: str) -> None:
    args: dict[str, object] = {"params": SHEPARD, "dims": [2, 2]}
    args.update(kw)
    with pytest.raises(ValidationError, match=match):
        Sustain(**args)  # type: ignore[arg-type]


def test_predict_before_learning_raises_not_fitted() -> None:
    m = fresh()
    x = type_i_trials()[0][0]
    with pytest.raises(NotFittedError):
        m.predict_proba_one(x)
    with pytest.raises(NotFittedError):
        m.predict_one(x)
    with pytest.raises(NotFittedError):
        m.cluster_activations_one(x)


@pytest.mark.parametrize(
    ("x", "exc", "match"),
    [
        (np.zeros(5), ShapeError, r"shape \(6\)"),
        (np.zeros((1, 6)), ShapeError, "'x'"),
        ([0, 1, 0, 1, 1, np.inf], ValidationError, "infinities"),
        ([0, 1, np.nan, 1, 1, 0], ValidationError, "nominal dimension 1"),
        ([np.nan] * 6, ValidationError, "at least one dimension"),
        (["a"] * 6, ValidationError, "real numbers"),
    ],
)
def test_bad_x_raises_and_changes_nothing(x: object, exc: type, match: str) -> None:
    m = fresh()
    for xi, yi in type_i_trials()[:5]:
        m.learn_one(xi, yi)
    before = m.get_state()
    with pytest.raises(exc, match=match):
        m.learn_one(x, "A")
    with pytest.raises(exc, match=match):
        m.predict_proba_one(x)
    assert m.get_state() == before


def test_unhashable_label_raises_and_changes_nothing() -> None:
    m = fresh()
    before = m.get_state()
    with pytest.raises(ValidationError, match="'y'"):
        m.learn_one(type_i_trials()[0][0], ["A"])  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="'y'"):
        m.learn_one(type_i_trials()[0][0], ("A", ["B"]))
    assert m.get_state() == before


def test_learn_many_checks_every_row_before_learning() -> None:
    m = fresh()
    X = np.stack([x for x, _ in type_i_trials()])
    X[9, 0] = np.nan
    before = m.get_state()
    with pytest.raises(ValidationError, match=r"X\[9\]"):
        m.learn_many(X, ["A"] * 16)
    with pytest.raises(ShapeError, match="'y'"):
        m.learn_many(X[:3], ["A"])
    with pytest.raises(ValidationError, match="'epochs'"):
        m.learn_many(X[:3], ["A"] * 3, epochs=0)
    assert m.get_state() == before


def test_from_state_refuses_bad_states() -> None:
    m = fresh()
    for x, y in type_i_trials():
        m.learn_one(x, y)
    good = m.get_state()
    with pytest.raises(ValidationError, match="'state'"):
        Sustain.from_state([1, 2])
    with pytest.raises(ValidationError, match="'state'"):
        Sustain.from_state({k: v for k, v in good.items() if k != "lambdas"})
    bad = dict(good, centroids=[[0.0] * 6])
    with pytest.raises(ShapeError, match="centroids"):
        Sustain.from_state(bad)
    bad = dict(good, lambdas=[1.0, -1.0, 1.0])
    with pytest.raises(ValidationError, match="positive"):
        Sustain.from_state(bad)
    bad = dict(good, cluster_labels=["A", "Z"])
    with pytest.raises(ValidationError, match="cluster_labels"):
        Sustain.from_state(bad)
    bad = dict(good, params={"r": -1.0})
    with pytest.raises(ValidationError, match="'r'"):
        Sustain.from_state(bad)


# --------------------------------------------------------------------------- persistence


def test_state_is_json_and_round_trips_exactly() -> None:
    m = fresh(seed=5)
    trials = type_i_trials()
    for x, y in trials[:10]:
        m.learn_one(x, y)
    restored = Sustain.from_state(json.loads(json.dumps(m.get_state())))
    for x, _ in trials:
        assert restored.predict_proba_one(x) == m.predict_proba_one(x)
    X = np.stack([x for x, _ in trials])
    y = [lab for _, lab in trials]
    a = m.learn_many(X, y)
    b = restored.learn_many(X, y)  # same generator state, same order
    assert [r.proba for r in a] == [r.proba for r in b]


def test_empty_model_round_trips() -> None:
    m = Sustain.continuous(3, labels=["a"])
    r = Sustain.from_state(json.loads(json.dumps(m.get_state())))
    assert r.n_clusters_ == 0 and r.labels_ == ("a",) and r.centroids_.shape == (0, 3)


# --------------------------------------------------------------------------- properties


@given(
    dims=mixed_dims(),
    params=sustain_params(),
    data=st.data(),
)
def test_probabilities_sum_to_one_and_lambda_stays_positive(
    dims: list[object], params: SustainParams, data: st.DataObject
) -> None:
    trials = data.draw(labelled_trials(dims, nan_rate=0.2, high=50.0))
    m = Sustain(params, dims=dims, labels=["c0"])  # type: ignore[arg-type]
    for x, y in trials:
        res = m.learn_one(x, y)
        p = np.array(list(res.proba.values()))
        assert np.all((p >= 0) & (p <= 1))
        # with a single known label the rest of the mass is "a value not seen yet"
        assert abs(p.sum() - 1.0) < 1e-9 if len(p) > 1 else p.sum() <= 1.0
        assert np.all(m.lambdas_ > 0) and np.all(np.isfinite(m.lambdas_))
        assert 0 <= res.winner < m.n_clusters_
    q = np.array(list(m.predict_proba_one(trials[0][0]).values()))
    assert abs(q.sum() - 1.0) < 1e-9 if len(q) > 1 else q.sum() <= 1.0


@given(dims=mixed_dims(), params=sustain_params(), data=st.data())
def test_recruited_cluster_sits_at_the_stimulus(
    dims: list[object], params: SustainParams, data: st.DataObject
) -> None:
    trials = data.draw(labelled_trials(dims, nan_rate=0.3))
    m = Sustain(params, dims=dims)  # type: ignore[arg-type]
    for x, y in trials:
        res = m.learn_one(x, y)
        if res.recruited:
            known = ~np.isnan(x)
            np.testing.assert_allclose(m.centroids_[res.winner][known], x[known], atol=1e-12)
            np.testing.assert_array_equal(m.centroids_[res.winner][~known], m.layout.fill[~known])
            assert res.winner == m.n_clusters_ - 1
            assert m.cluster_labels_[res.winner] == y


@given(dims=mixed_dims(), params=sustain_params(), data=st.data())
def test_unknown_dimensions_do_not_learn(
    dims: list[object], params: SustainParams, data: st.DataObject
) -> None:
    trials = data.draw(labelled_trials(dims, min_size=2))
    m = trained(dims, trials[:-1], params=params)  # type: ignore[arg-type]
    x = data.draw(stimulus(dims, nan_rate=0.5))
    unknown_units = np.isnan(x)
    unknown_dims = ~m.layout.known_dims(x)
    before_pos, before_lam = m.centroids_.copy(), m.lambdas_.copy()
    res = m.learn_one(x, trials[-1][1])
    k_old = before_pos.shape[0]
    np.testing.assert_array_equal(
        m.centroids_[:k_old][:, unknown_units], before_pos[:, unknown_units]
    )
    np.testing.assert_array_equal(m.lambdas_[unknown_dims], before_lam[unknown_dims])
    if not res.recruited:
        assert m.n_clusters_ == k_old


@given(dims=nominal_dims(), data=st.data())
def test_unknown_dimension_is_left_out_of_activation(dims: list[int], data: st.DataObject) -> None:
    """A NaN dimension gives the same activations as deleting that dimension."""
    trials = data.draw(labelled_trials([*dims, 3], min_size=2))
    m = trained([*dims, 3], trials)  # type: ignore[arg-type]
    x = data.draw(stimulus(dims))
    full = np.concatenate([x, [np.nan] * 3])
    state = m.get_state()
    state["dims"] = dims
    state["centroids"] = [row[: x.shape[0]] for row in state["centroids"]]
    state["lambdas"] = state["lambdas"][: len(dims)]
    small = Sustain.from_state(state)
    np.testing.assert_allclose(
        m.cluster_activations_one(full), small.cluster_activations_one(x), rtol=1e-12
    )


@given(dims=mixed_dims(), params=sustain_params(), data=st.data())
def test_relabelling_is_a_symmetry(
    dims: list[object], params: SustainParams, data: st.DataObject
) -> None:
    trials = data.draw(labelled_trials(dims))
    rename = {"c0": "z", "c1": "x", "c2": "y"}
    a = trained(dims, trials, params=params)
    b = trained(dims, [(x, rename[y]) for x, y in trials], params=params)
    np.testing.assert_array_equal(a.centroids_, b.centroids_)
    np.testing.assert_array_equal(a.lambdas_, b.lambdas_)
    assert tuple(rename[lab] for lab in a.cluster_labels_) == b.cluster_labels_
    pa, pb = a.predict_proba_one(trials[0][0]), b.predict_proba_one(trials[0][0])
    assert {rename[k]: v for k, v in pa.items()} == pb


@given(
    dims=mixed_dims(),
    params=sustain_params(),
    order=st.permutations(["c0", "c1", "c2"]),
    data=st.data(),
)
def test_order_of_label_declaration_does_not_matter(
    dims: list[object], params: SustainParams, order: list[str], data: st.DataObject
) -> None:
    trials = data.draw(labelled_trials(dims))
    a = trained(dims, trials, params=params, labels=["c0", "c1", "c2"])
    b = trained(dims, trials, params=params, labels=order)
    np.testing.assert_allclose(a.centroids_, b.centroids_, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(a.lambdas_, b.lambdas_, rtol=1e-12)
    assert a.cluster_labels_ == b.cluster_labels_
    pa, pb = a.predict_proba_one(trials[0][0]), b.predict_proba_one(trials[0][0])
    for lab in pa:
        assert pa[lab] == pytest.approx(pb[lab], abs=1e-12)


@given(dims=nominal_dims(), params=sustain_params(tau=0.0), data=st.data())
def test_permuting_dimensions_is_a_symmetry(
    dims: list[int], params: SustainParams, data: st.DataObject
) -> None:
    trials = data.draw(labelled_trials(dims))
    perm = data.draw(st.permutations(range(len(dims))))
    starts = np.cumsum([0, *dims])
    units = np.concatenate([np.arange(starts[j], starts[j + 1]) for j in perm])
    a = Sustain(params, dims=dims)
    for x, y in trials:
        if a.n_clusters_ >= 2:
            top = np.sort(a.cluster_activations_one(x))[-2:]
            assume(top[1] - top[0] > 1e-9)  # an exact tie may break either way in floats
        a.learn_one(x, y)
    b = trained([dims[j] for j in perm], [(x[units], y) for x, y in trials], params=params)
    assert a.n_clusters_ == b.n_clusters_
    np.testing.assert_allclose(a.lambdas_[list(perm)], b.lambdas_, rtol=1e-9)
    np.testing.assert_allclose(a.centroids_[:, units], b.centroids_, atol=1e-9)


@given(dims=mixed_dims(), params=sustain_params(), data=st.data())
def test_state_round_trip_gives_identical_predictions(
    dims: list[object], params: SustainParams, data: st.DataObject
) -> None:
    trials = data.draw(labelled_trials(dims, nan_rate=0.2))
    m = trained(dims, trials, params=params)
    r = Sustain.from_state(json.loads(json.dumps(m.get_state())))
    probe = data.draw(stimulus(dims, nan_rate=0.2))
    assert r.predict_proba_one(probe) == m.predict_proba_one(probe)
    assert r.cluster_labels_ == m.cluster_labels_
