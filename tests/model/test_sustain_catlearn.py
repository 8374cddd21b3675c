"""Sustain's catlearn options: ``rule="catlearn"``, ``ties``, ``maxcat``, the tie tolerance,
one-unit dimensions, and the recognition score."""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st_

from ctxmem.exceptions import ValidationError
from ctxmem.sustain import (
    TIE_RTOL,
    Sustain,
    SustainParams,
    slp_sustain,
    winning_cluster,
)
from model.test_slp_sustain import _fixture


def _run_sustain(name: str, rule: str) -> dict[str, np.ndarray]:
    """Run a supervised catlearn fixture through Sustain, trial by trial."""
    st, tr, _ = _fixture(name)
    cs, nu = st["colskip"], sum(st["dims"])
    labels = list(range(tr.shape[1] - cs - nu))
    params = SustainParams(r=st["r"], beta=st["beta"], d=st["d"], eta=st["eta"], tau=st["tau"])
    init: dict[str, Any] = {}
    if st["cluster"] is not None:  # catlearn's clusters hold the category units too
        init = {
            "centroids": st["cluster"][:, :nu],
            "weights": st["w"][:, nu:],
            "lambdas": st["lambda"],
            "cluster_labels": [int(i) for i in np.argmax(st["cluster"][:, nu:], axis=1)],
        }
    probs, output, recognition = [], [], []
    model: Sustain | None = None
    for row in tr:
        if row[0] == 1 or model is None:
            model = Sustain(params, dims=st["dims"], labels=labels, rule=rule, **init)  # type: ignore[arg-type]
        x, y = row[cs : cs + nu], int(np.argmax(row[cs + nu :]))
        if row[0] == 2:
            probs.append(list(model.predict_proba_one(x).values()))
            output.append(np.nan)
            recognition.append(np.nan)
            continue
        res = model.learn_one(x, y)
        probs.append(list(res.proba.values()))
        output.append(res.output)
        recognition.append(res.recognition)
    return {"probs": np.array(probs), "output": np.array(output), "rec": np.array(recognition)}


SUPERVISED = [
    "F1_test_typeI",
    "F5_frozen_type1",
    "F5_frozen_type2",
    "F5_frozen_type3",
    "G1_nosof94_first",
    "G3_three_categories",
    "G7_one_unit",
]


@pytest.mark.parametrize("name", SUPERVISED)
def test_the_catlearn_rule_gives_catlearns_numbers(name: str) -> None:
    st, tr, _ = _fixture(name)
    want = slp_sustain(st, tr, xtdo=True, ties="first")
    got = _run_sustain(name, "catlearn")
    np.testing.assert_allclose(got["probs"], want["probs"], rtol=1e-12, atol=1e-13)
    learn = tr[:, 0] != 2
    x = want["xtdo"]
    np.testing.assert_allclose(got["output"][learn], x["activation"][learn], rtol=1e-12)
    np.testing.assert_allclose(got["rec"][learn], x["recognition_score"][learn], rtol=1e-12)


def test_the_catlearn_rule_from_an_initial_state() -> None:
    """G4 starts from given clusters; up to its reset (trial 64) Sustain gives catlearn's numbers.

    catlearn's reset trial (ctrl 1) with a given state restores it and learns without a
    recruitment test; a fresh Sustain's first trial may recruit, so the runs part there.
    """
    st, tr, _ = _fixture("G4_init_state")
    reset = int(np.flatnonzero(tr[:, 0] == 1)[0])
    want = slp_sustain(st, tr, ties="first")["probs"][:reset]
    got = _run_sustain("G4_init_state", "catlearn")["probs"][:reset]
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-13)


@pytest.mark.parametrize("name", ["G1_nosof94_first", "G3_three_categories"])
def test_ctxmems_rule_is_another_model(name: str) -> None:
    st, tr, _ = _fixture(name)
    want = slp_sustain(st, tr, ties="first")["probs"]
    assert np.abs(_run_sustain(name, "ctxmem")["probs"] - want).max() > 1e-3


def test_one_unit_dimensions_are_halved() -> None:
    half = Sustain(dims=[1, 1], labels=["a", "b"])
    full = Sustain(dims=["continuous", "continuous"], labels=["a", "b"])
    for m in (half, full):
        m.learn_one([0.2, 0.4], "a")
    x = [0.6, 0.4]
    lam = half.lambdas_[0]
    assert half.cluster_activations_one(x)[0] == pytest.approx(
        (lam**9.01245 * np.exp(-lam * 0.2) + lam**9.01245) / (2 * lam**9.01245)
    )
    assert full.cluster_activations_one(x)[0] < half.cluster_activations_one(x)[0]


# --------------------------------------------------------------------------- ties


def test_tied_activations_go_to_the_earliest_cluster() -> None:
    a = 0.1 + 0.2 + 0.3  # 0.6000000000000001
    b = 0.3 + 0.2 + 0.1  # 0.6
    assert a != b
    assert winning_cluster(np.array([b, a])) == 0
    assert winning_cluster(np.array([0.5, a, b])) == 1
    assert winning_cluster(np.array([0.6, 0.6 * (1 + 10 * TIE_RTOL)])) == 1
    np.testing.assert_array_equal(winning_cluster(np.array([[0.1, 0.3], [b, a]])), [1, 0])


@settings(max_examples=200)
@given(
    terms=st_.lists(st_.floats(0.01, 1.0), min_size=2, max_size=12),
    seed=st_.integers(0, 2**32 - 1),
    before=st_.lists(st_.floats(0.0, 0.5), max_size=4),
)
def test_a_permuted_sum_ties_with_the_original(
    terms: list[float], seed: int, before: list[float]
) -> None:
    """The same terms summed in another order never beat the earlier cluster."""
    shuffled = np.random.default_rng(seed).permutation(terms)
    first, second = float(np.sum(terms)), float(sum(shuffled.tolist()))
    act = np.array([*(v * 0.0 for v in before), first, second]) / max(first, second)
    assert winning_cluster(act) == len(before)


def _tie_winner(ties: str, seed: int) -> int:
    """Two clusters one dimension away from the stimulus, with equal tunings: a tie."""
    m = Sustain(dims=[2, 2], labels=["a", "b"], ties=ties, seed=seed)  # type: ignore[arg-type]
    m.learn_one([1, 0, 1, 0], "a")
    m.learn_one([0, 1, 0, 1], "b")
    assert m.lambdas_[0] == m.lambdas_[1]
    return m.learn_one([1, 0, 0, 1]).winner


def test_random_ties_draw_among_the_tied_clusters() -> None:
    assert {_tie_winner("first", s) for s in range(10)} == {0}
    assert {_tie_winner("random", s) for s in range(30)} == {0, 1}
    assert _tie_winner("random", 3) == _tie_winner("random", 3)


def test_maxcat_caps_unsupervised_recruits() -> None:
    X = np.array([[1, 0, 1, 0, 1, 0, 1, 0], [0, 1, 0, 1, 0, 1, 0, 1], [1, 0, 0, 1, 1, 0, 0, 1]])
    capped = Sustain(SustainParams(tau=0.9), dims=[2, 2, 2, 2], maxcat=2)
    free = Sustain(SustainParams(tau=0.9), dims=[2, 2, 2, 2])
    capped.learn_many(X, shuffle=False)
    free.learn_many(X, shuffle=False)
    assert (capped.n_clusters_, free.n_clusters_) == (2, 3)


# --------------------------------------------------------------------------- the interface


def test_options_are_checked() -> None:
    for kw, name in (
        ({"rule": "R"}, "rule"),
        ({"ties": "last"}, "ties"),
        ({"maxcat": -1}, "maxcat"),
    ):
        with pytest.raises(ValidationError, match=f"'{name}' parameter of Sustain"):
            Sustain(dims=[2], **kw)  # type: ignore[arg-type]


def test_options_survive_the_state_round_trip() -> None:
    m = Sustain(dims=[2, 2], labels=["a", "b"], rule="catlearn", ties="random", maxcat=3, seed=1)
    m.learn_one([1, 0, 0, 1], "a")
    back = Sustain.from_state(json.loads(json.dumps(m.get_state())))
    assert (back.rule, back.ties, back.maxcat) == ("catlearn", "random", 3)
    assert "rule='catlearn'" in repr(back) and "maxcat=3" in repr(back)
    assert "rule" not in repr(Sustain(dims=[2]))
    state: dict[str, Any] = m.get_state()
    state["options"] = {"colour": "red"}
    with pytest.raises(ValidationError, match="options.*must be a dict of rule, ties and maxcat"):
        Sustain.from_state(state)


def test_recognition_and_endorsement() -> None:
    m = Sustain(dims=[2, 2], labels=["a", "b"])
    first = m.learn_one([1, 0, 1, 0], "a")
    assert (first.output, first.recognition) == (1.0, 1.0)
    assert first.endorsement() == pytest.approx(1 / 1.19)
    second = m.learn_one([0, 1, 0, 1], "b")
    assert 0 < second.output <= second.recognition <= 1
    assert second.endorsement(0.5) == pytest.approx(second.recognition / (second.recognition + 0.5))
    with pytest.raises(ValidationError, match="'k' parameter of LearnResult.endorsement"):
        second.endorsement(0)


def test_an_initial_state_is_the_state_restored() -> None:
    kw: dict[str, Any] = {
        "centroids": [[1, 0, 1, 0], [0, 1, 0, 1]],
        "weights": [[0.3, 0.0], [0.0, 0.3]],
        "lambdas": [1.5, 0.5],
        "cluster_labels": ["a", "b"],
    }
    m = Sustain(dims=[2, 2], labels=["a", "b"], **kw)
    assert m.n_clusters_ == 2 and m.cluster_labels_ == ("a", "b")
    np.testing.assert_array_equal(m.lambdas_, [1.5, 0.5])
    back = Sustain.from_state(m.get_state())
    assert back.predict_proba_one([1, 0, 0, 1]) == m.predict_proba_one([1, 0, 0, 1])
    plain = Sustain(dims=[2, 2], labels=["a", "b"], centroids=kw["centroids"])
    np.testing.assert_array_equal(plain.weights_, np.zeros((2, 2)))
    assert plain.cluster_labels_ == (None, None)


@pytest.mark.parametrize(
    ("kw", "message"),
    [
        ({"centroids": [[1, 0, 1]]}, "'centroids' parameter of Sustain must be an array of shape"),
        (
            {"weights": [[1, 2]]},
            "'weights' parameter of Sustain must be an array of shape \\(0, 2\\)",
        ),
        ({"lambdas": [1, -1]}, "'lambdas' parameter of Sustain must be positive"),
        ({"centroids": [[1, 0, 1, 0]], "cluster_labels": ["c"]}, "None or declared labels"),
        ({"cluster_labels": ["a"]}, "'cluster_labels' parameter of Sustain must be of length 0"),
    ],
)
def test_a_bad_initial_state_is_refused(kw: dict[str, Any], message: str) -> None:
    with pytest.raises(ValidationError, match=message):
        Sustain(dims=[2, 2], labels=["a", "b"], **kw)
