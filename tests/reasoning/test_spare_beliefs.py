"""The probabilistic reasoner's beliefs about spares in storage: Bayes' rule look by look,
the decay between looks, and which storage context a spare is fetched from."""

from __future__ import annotations

import numpy as np
import pytest

from ctxmem.encoding import Detection
from ctxmem.reasoning import BeliefParams, ProbabilisticReasoner
from ctxmem.runtime import GroceryReminder
from ctxmem.stcm import Observation

ITEMS = ("milk", "cereal", "rice", "book")


def reasoner(**params: object) -> tuple[ProbabilisticReasoner, tuple[str, ...]]:
    """Bound to a home whose pantry holds cereal and whose cellar holds rice."""
    r = GroceryReminder(
        reasoner=ProbabilisticReasoner(BeliefParams(**params)),  # type: ignore[arg-type]
        storage=("pantry", "cellar"),
    )
    for _ in range(4):
        r.teach("kitchen", [Detection(i) for i in ("milk", "cereal", "rice")])
        r.teach("home_office", [Detection("book")])
        r.teach("pantry", [Detection("cereal")])
        r.teach("cellar", [Detection("rice")])
    r.learn_contexts()
    assert isinstance(r.reasoner, ProbabilisticReasoner)
    return r.reasoner, r.vocabulary.labels


def view(labels: tuple[str, ...], *seen: str) -> np.ndarray:
    return np.array([float(x in seen) for x in labels])


def odds(p: ProbabilisticReasoner, item: str, k: int) -> float:
    return float(p.spare_log_odds_[p.labels_.index(item), k])


def test_spares_are_believed_where_they_were_taught() -> None:
    p, _ = reasoner()
    assert p.storage_contexts_ == ("pantry", "cellar")
    cereal, rice, milk = (p.labels_.index(i) for i in ("cereal", "rice", "milk"))
    np.testing.assert_allclose(p.spare_prior_[cereal], [0.9, 0.02])
    np.testing.assert_allclose(p.spare_prior_[rice], [0.02, 0.9])
    np.testing.assert_allclose(p.spare_prior_[milk], [0.02, 0.02])
    # no look yet: each spare is fetched from where it is believed
    assert p.spares({}, ["rice", "cereal", "milk"]) == {"rice": "cellar", "cereal": "pantry"}


def test_each_look_is_bayes_rule_with_the_detection_rates() -> None:
    p, labels = reasoner()
    c = p.labels_.index("cereal")
    hit, miss = p.p_item_[c], p.p_false_[c]
    before = odds(p, "cereal", 0)
    p.spares({"pantry": view(labels)}, ["cereal"])  # missed
    assert odds(p, "cereal", 0) == pytest.approx(
        before + np.log1p(-hit) - np.log1p(-miss), rel=1e-12
    )
    missed = odds(p, "cereal", 0)
    p.spares({"pantry": view(labels, "cereal")}, ["cereal"])  # seen
    assert odds(p, "cereal", 0) == pytest.approx(missed + np.log(hit) - np.log(miss), rel=1e-12)
    assert odds(p, "cereal", 1) == pytest.approx(np.log(0.02 / 0.98))  # the cellar: no look


def test_a_look_into_one_storage_context_leaves_the_others() -> None:
    p, labels = reasoner()
    before = p.spare_log_odds_.copy()
    # the cellar's view comes alone: the pantry was not looked into
    for _ in range(4):
        found = p.spares({"cellar": view(labels)}, ["rice", "cereal"])
    np.testing.assert_array_equal(p.spare_log_odds_[:, 0], before[:, 0])
    assert (p.spare_log_odds_[:, 1] < before[:, 1]).all()
    assert found == {"cereal": "pantry"}  # rice was looked for four times in vain


def test_a_spare_is_fetched_from_the_storage_context_most_believed() -> None:
    p, labels = reasoner()
    for _ in range(3):  # the rice turns up in the pantry, the cereal in the cellar
        p.spares({"pantry": view(labels, "rice"), "cellar": view(labels, "cereal")}, [])
    cereal = p.labels_.index("cereal")
    assert p.spare_log_odds_[cereal, 0] < 0 < p.spare_log_odds_[cereal, 1]
    assert p.spares({}, ["cereal", "rice"]) == {"cereal": "cellar", "rice": "pantry"}


def test_names_that_are_not_items_are_passed_over() -> None:
    p, _ = reasoner()
    assert p.spares({}, ["bread", "cereal", "", "rice"]) == {"cereal": "pantry", "rice": "cellar"}


def test_a_spare_as_likely_there_as_not_is_fetched() -> None:
    p, _ = reasoner(spare_prior=0.5)
    assert odds(p, "cereal", 0) == 0.0
    assert p.spares({}, ["cereal"]) == {"cereal": "pantry"}


def test_a_view_is_read_against_the_items_the_reasoner_knows() -> None:
    """A shorter view (an older vocabulary) did not see the items it lacks; a longer one's
    extra dimensions are of items taught since, which the reasoner does not track."""
    labels = reasoner()[1]
    full = view(labels, "milk", "rice")
    padded, short, long = reasoner()[0], reasoner()[0], reasoner()[0]
    padded.spares({"pantry": np.where(np.arange(len(labels)) < 1, full, 0.0)}, [])
    short.spares({"pantry": full[:1]}, [])
    np.testing.assert_array_equal(short.spare_log_odds_, padded.spare_log_odds_)
    reference = reasoner()[0]
    reference.spares({"pantry": full}, [])
    long.spares({"pantry": np.concatenate([full, [1.0, 1.0]])}, [])
    np.testing.assert_array_equal(long.spare_log_odds_, reference.spare_log_odds_)
    counts = reasoner()[0]
    counts.spares({"pantry": 3 * full}, [])  # a count is a detection like any other
    np.testing.assert_array_equal(counts.spare_log_odds_, reference.spare_log_odds_)


def test_the_belief_decays_by_the_days_since_the_last_look() -> None:
    p, labels = reasoner(spare_run_out=0.25)
    kitchen = np.zeros(len(labels))
    p.observe(Observation(kitchen, "kitchen", 1))
    p.spares({}, [])  # day 1: the belief stands at the prior
    prior = 1 / (1 + np.exp(-odds(p, "cereal", 0)))
    assert prior == pytest.approx(0.9)
    p.observe(Observation(kitchen, "kitchen", 4))
    p.spares({}, [])  # three days later
    assert 1 / (1 + np.exp(-odds(p, "cereal", 0))) == pytest.approx(0.9 * 0.75**3)
    before = p.spare_log_odds_.copy()
    p.spares({}, [])  # the same day again: no further decay, not even by rounding
    np.testing.assert_array_equal(p.spare_log_odds_, before)
