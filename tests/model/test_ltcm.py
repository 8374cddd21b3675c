from __future__ import annotations

import numpy as np
import pytest

from ctxmem.encoding import Vocabulary
from ctxmem.exceptions import EmptyMemoryError, NotFittedError, UnknownContextError, ValidationError
from ctxmem.ltcm import LongTermMemory

ITEMS = ["book", "mouse", "milk", "apple", "cereal"]


def taught(seed: int = 0) -> LongTermMemory:
    m = LongTermMemory(Vocabulary(ITEMS), seed=seed)
    for _ in range(4):
        m.teach("home_office", [1, 1, 0, 0, 0])
        m.teach("kitchen", [0, 0, 1, 1, 1])
        m.teach("storage_space", [0, 0, 0, 0, 1])
    return m


def test_learns_one_context_per_category_and_its_items() -> None:
    m = taught()
    m.learn()
    assert set(m.cluster_contexts_) == {"home_office", "kitchen", "storage_space"}
    assert m.items_of("kitchen") == ("milk", "apple", "cereal")
    assert m.items_of("home_office") == ("book", "mouse")
    assert m.centroids_.shape == (m.model_.n_clusters_, 5)
    assert m.lambdas_.shape == (5,) and (m.lambdas_ > 0).all()
    assert m.predict_context([0, 0, 1, 1, 0]) == "kitchen"


def test_storage_is_special() -> None:
    m = taught()
    m.learn()
    assert m.storage_contexts == ("storage_space",)
    assert m.patrolled_contexts == ("home_office", "kitchen")
    assert m.is_storage("storage_space") and not m.is_storage("kitchen")
    _, _, contexts = m.patrolled_model()
    assert "storage_space" not in contexts


def test_seeded_learning_is_reproducible() -> None:
    a, b = taught(seed=3), taught(seed=3)
    a.learn()
    b.learn()
    np.testing.assert_array_equal(a.centroids_, b.centroids_)
    np.testing.assert_array_equal(a.lambdas_, b.lambdas_)


def test_vocabulary_growth_after_teaching_pads() -> None:
    v = Vocabulary(["milk"])
    m = LongTermMemory(v, storage=())
    m.teach("kitchen", [1.0])
    v.add("book")
    m.teach("office", [0.0, 1.0])
    m.learn()
    assert m.items_of("kitchen") == ("milk",)
    v.add("honey")  # taught after learning: held by no cluster until the next learn
    c, lam, _ = m.patrolled_model()
    assert c.shape == (m.model_.n_clusters_, 3) and (c[:, 2] == 0).all() and lam.shape == (3,)


def test_errors() -> None:
    m = LongTermMemory(Vocabulary(ITEMS))
    with pytest.raises(EmptyMemoryError):
        m.learn()
    with pytest.raises(NotFittedError):
        m.items_of("kitchen")
    with pytest.raises(ValidationError, match="'lv' parameter of LongTermMemory.teach"):
        m.teach("kitchen", [1, 0, 0, 0, 0, 0, 0])
    with pytest.raises(ValidationError, match="non-negative"):
        m.teach("kitchen", [-1, 0, 0, 0, 0])
    with pytest.raises(ValidationError, match="'context'"):
        m.teach("", [1, 0, 0, 0, 0])
    assert m.contexts == ()
    m.teach("kitchen", [1, 0, 0, 0, 0])
    with pytest.raises(UnknownContextError, match="'garage'"):
        m.examples("garage")
    with pytest.raises(ValidationError, match="'epochs'"):
        LongTermMemory(epochs=0)
    empty = LongTermMemory(Vocabulary())
    empty.teach("kitchen", np.zeros(0))
    with pytest.raises(EmptyMemoryError, match="vocabulary is empty"):
        empty.learn()


def test_failed_learn_keeps_previous_model() -> None:
    m = taught()
    m.learn()
    before = m.centroids_.copy()
    m.forget("home_office")
    m.forget("kitchen")
    m.forget("storage_space")
    with pytest.raises(EmptyMemoryError):
        m.learn()
    np.testing.assert_array_equal(m.centroids_, before)


def test_a_learned_state_can_be_put_back() -> None:
    m = LongTermMemory(Vocabulary(["milk", "book"]), storage=())
    empty = m.learned_state()
    assert empty == {}
    m.teach("kitchen", [1.0, 0.0])
    m.learn()
    state = m.learned_state()
    assert set(state) >= {"model_", "centroids_", "lambdas_", "cluster_contexts_"}
    m.teach("office", [0.0, 1.0])
    m.learn()
    assert "office" in m.cluster_contexts_
    m.restore_learned(state)
    assert m.cluster_contexts_ == ("kitchen",) and m.centroids_ is state["centroids_"]
    m.restore_learned(empty)
    assert not m.is_learned()
