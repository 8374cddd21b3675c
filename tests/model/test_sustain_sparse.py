"""The sparse learning engine of continuous SUSTAIN against the dense reference.

A model over continuous dimensions learns through sums over the non-zero units of
the stimulus and the clusters (eq. 5 rewritten); ``_dense_reference = True`` makes the
same model learn through the dense trial instead. Over whole training runs both must
pick the same winner and recruit on the same trials, so positions and tunings are
equal bit for bit; activations, weights and probabilities differ by rounding only:
at most 1e-12 absolute (activations and probabilities lie in [0, 1], weights are of
order 1).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from hypothesis import example, given, settings
from hypothesis import strategies as st

from ctxmem.encoding import Vocabulary
from ctxmem.ltcm import LongTermMemory
from ctxmem.sustain import (
    DimensionLayout,
    LearnResult,
    Sustain,
    SustainParams,
    dimension_distances,
)
from strategies import sustain_params

TOL = 1e-12


@st.composite
def sparse_households(draw: Any, nan: bool = False) -> tuple[np.ndarray, list[Any]]:
    """Taught views of a few contexts over a larger vocabulary: a context holds a handful
    of objects, a view drops some of them and may see a count other than 1; with
    ``nan`` some views leave some objects unknown (NaN)."""
    vocab = draw(st.integers(3, 40))
    n_ctx = draw(st.integers(1, 8))
    rows: list[np.ndarray] = []
    ys: list[Any] = []
    for c in range(n_ctx):
        held = draw(st.lists(st.integers(0, vocab - 1), min_size=1, max_size=6, unique=True))
        for _ in range(draw(st.integers(1, 4))):
            x = np.zeros(vocab)
            for j in held:
                x[j] = draw(st.sampled_from([0.0, 1.0, 1.0, 2.0, 0.5]))
            if nan:
                for j in draw(st.lists(st.integers(0, vocab - 1), max_size=3)):
                    x[j] = np.nan
                if np.isnan(x).all():
                    x[0] = 0.0
            rows.append(x)
            ys.append(None if nan and draw(st.booleans()) else f"c{c}")
    return np.stack(rows), ys


def train(
    X: np.ndarray, y: list[Any], params: SustainParams, epochs: int, seed: int, dense: bool
) -> tuple[Sustain, list[LearnResult]]:
    m = Sustain(params, dims=["continuous"] * X.shape[1])
    m._dense_reference = dense
    return m, m.learn_many(X, y, epochs=epochs, rng=seed)


def assert_same_run(
    X: np.ndarray, y: list[Any], params: SustainParams, epochs: int, seed: int
) -> tuple[Sustain, Sustain]:
    a, ra = train(X, y, params, epochs, seed, dense=False)
    b, rb = train(X, y, params, epochs, seed, dense=True)
    assert [r.winner for r in ra] == [r.winner for r in rb]
    assert [r.recruited for r in ra] == [r.recruited for r in rb]
    np.testing.assert_array_equal(a.centroids_, b.centroids_)
    np.testing.assert_array_equal(a.lambdas_, b.lambdas_)
    assert a.cluster_labels_ == b.cluster_labels_
    assert a.labels_ == b.labels_
    np.testing.assert_allclose(a.weights_, b.weights_, rtol=0.0, atol=TOL)
    np.testing.assert_allclose(
        [r.activation for r in ra], [r.activation for r in rb], rtol=0.0, atol=TOL
    )
    for pa, pb in zip(ra, rb, strict=True):
        assert pa.proba.keys() == pb.proba.keys()
        for lab in pa.proba:
            assert abs(pa.proba[lab] - pb.proba[lab]) <= TOL
    return a, b


#: A run where the sparse sums once gave a far cluster an activation of -1.5e-16 (the dense
#: sum: 2e-17), whose power β is NaN: near 0 the dense sum decides.
_FAR_CLUSTER = np.zeros((21, 6))
_FAR_CLUSTER[10, 4:] = 1.0
_FAR_CLUSTER[11, :4] = 1.0
_FAR_CLUSTER_LABELS = [f"c{c}" for c, n in enumerate([3, 3, 3, 2, 3, 2, 2, 3]) for _ in range(n)]


@settings(max_examples=60, deadline=None)
@given(
    sparse_households(),
    sustain_params(tau=0.0),
    st.integers(1, 4),
    st.integers(0, 2**16),
)
@example(
    (_FAR_CLUSTER, _FAR_CLUSTER_LABELS),
    SustainParams(r=2.0, beta=1.5, d=1.0, eta=1.0, tau=0.0),
    2,
    1004,
)
def test_sparse_runs_are_the_dense_runs(
    data: tuple[np.ndarray, list[Any]], params: SustainParams, epochs: int, seed: int
) -> None:
    X, y = data
    assert_same_run(X, y, params, epochs, seed)


@settings(max_examples=60, deadline=None)
@given(sparse_households(nan=True), sustain_params(), st.integers(1, 3), st.integers(0, 2**16))
def test_sparse_runs_are_the_dense_runs_with_unknown_units_tau_and_unsupervised_trials(
    data: tuple[np.ndarray, list[Any]], params: SustainParams, epochs: int, seed: int
) -> None:
    X, y = data
    assert_same_run(X, y, params, epochs, seed)


def test_exactly_tied_clusters_go_to_the_same_winner_as_dense() -> None:
    # after two recruits every λ is equal: clusters "a" and "b" are then exactly as far
    # from the third stimulus, and the winner must be the one the dense sums pick
    X = np.array([[1.0, 0, 0, 0, 0], [0, 1.0, 0, 0, 0], [0, 0, 1.0, 0, 0], [0, 0, 0, 1.0, 0]])
    y = ["a", "b", "a", "b"]
    assert_same_run(X, y, SustainParams(), 3, 5)
    m = Sustain.continuous(5)
    m.learn_one(X[0], "a")
    m.learn_one(X[1], "b")
    act = m.cluster_activations_one(X[2])
    assert abs(act[0] - act[1]) <= 1e-15
    assert m.learn_one(X[2], "a").winner == 0


def test_learn_one_is_learn_many_in_the_drawn_order_on_continuous_dimensions() -> None:
    rng = np.random.default_rng(3)
    X = (rng.random((12, 30)) < 0.15).astype(float)
    y = [f"c{i % 4}" for i in range(12)]
    a = Sustain.continuous(30)
    res = a.learn_many(X, y, epochs=3, rng=11)
    b = Sustain.continuous(30)
    gen = np.random.default_rng(11)
    expected = [b.learn_one(X[i], y[i]) for _ in range(3) for i in gen.permutation(12)]
    assert res == expected
    np.testing.assert_array_equal(a.centroids_, b.centroids_)
    np.testing.assert_array_equal(a.weights_, b.weights_)
    np.testing.assert_array_equal(a.lambdas_, b.lambdas_)


def test_learning_goes_on_from_a_saved_state_as_without_saving() -> None:
    rng = np.random.default_rng(4)
    X = (rng.random((10, 25)) < 0.2).astype(float)
    y = [f"c{i % 3}" for i in range(10)]
    a = Sustain.continuous(25, seed=1)
    a.learn_many(X, y, epochs=2)
    b = Sustain.from_state(a.get_state())
    assert a.learn_many(X, y) == b.learn_many(X, y)
    np.testing.assert_array_equal(a.centroids_, b.centroids_)


def test_continuous_distances_are_the_absolute_differences_bit_for_bit() -> None:
    rng = np.random.default_rng(5)
    lay = DimensionLayout.parse(["continuous"] * 40)
    x = rng.random(40) * (rng.random(40) < 0.3)
    pos = rng.random((7, 40)) * (rng.random((7, 40)) < 0.3)
    np.testing.assert_array_equal(dimension_distances(x, pos, lay.membership), np.abs(x - pos))


def test_long_term_memory_learns_what_learn_many_learns() -> None:
    rng = np.random.default_rng(6)
    vocab = Vocabulary([f"o{i}" for i in range(60)])
    ltm = LongTermMemory(vocab, storage=(), epochs=4, seed=2)
    rows, ys = [], []
    for c in range(6):
        held = rng.choice(60, size=5, replace=False)
        for _ in range(3):
            x = np.zeros(60)
            x[held[rng.random(5) > 0.2]] = 1.0
            ltm.teach(f"c{c}", x)
            rows.append(x)
            ys.append(f"c{c}")
    model = ltm.learn()
    ref = Sustain.continuous(60)
    ref._dense_reference = True
    ref.learn_many(np.stack(rows), ys, epochs=4, rng=np.random.default_rng(2))
    np.testing.assert_array_equal(model.centroids_, ref.centroids_)
    np.testing.assert_array_equal(model.lambdas_, ref.lambdas_)
    assert model.cluster_labels_ == ref.cluster_labels_
    np.testing.assert_allclose(model.weights_, ref.weights_, rtol=0.0, atol=TOL)
