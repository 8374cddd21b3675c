from __future__ import annotations

import numpy as np
import pytest

from ctxmem.encoding import Vocabulary
from ctxmem.exceptions import (
    EmptyMemoryError,
    NotFittedError,
    ShapeError,
    UnknownContextError,
    ValidationError,
)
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


def test_a_storage_context_named_alone_is_one_context() -> None:
    m = LongTermMemory(Vocabulary(ITEMS), storage="pantry")
    assert m.storage == ("pantry",)
    m.teach("pantry", [0, 0, 0, 0, 1])
    m.teach("kitchen", [0, 0, 1, 1, 0])
    m.teach("p", [1, 0, 0, 0, 0])  # a letter of "pantry" is no storage context
    assert m.storage_contexts == ("pantry",) and m.patrolled_contexts == ("kitchen", "p")
    assert m.is_storage("pantry") and not m.is_storage("p")
    assert LongTermMemory(storage=["pantry", "cellar"]).storage == ("pantry", "cellar")
    assert LongTermMemory(storage=iter(["cellar"])).storage == ("cellar",)
    assert LongTermMemory().storage == ("storage_space",)
    with pytest.raises(ValidationError, match="'storage' parameter of LongTermMemory"):
        LongTermMemory(storage=["pantry", ""])
    with pytest.raises(ValidationError, match="'storage' parameter of LongTermMemory"):
        LongTermMemory(storage=[3])  # type: ignore[list-item]


def test_the_patrolled_model_is_the_learned_one_without_storage() -> None:
    m = taught()
    for _ in range(4):  # milk in half the kitchen's views: its centroid lies between 0 and 1
        m.teach("kitchen", [0, 0, 0, 1, 1])
    m.learn()
    centroids, lambdas, contexts = m.patrolled_model()
    keep = [i for i, c in enumerate(m.cluster_contexts_) if c != "storage_space"]
    assert contexts == tuple(m.cluster_contexts_[i] for i in keep)
    np.testing.assert_array_equal(centroids, m.centroids_[keep])
    assert ((centroids > 0) & (centroids < 1)).any()  # partial memberships are kept as learned
    np.testing.assert_array_equal(lambdas, m.lambdas_)


def test_the_patrolled_model_clips_negative_centroids_to_zero() -> None:
    m = LongTermMemory(Vocabulary(["milk", "book"]), storage=())
    m.teach("kitchen", [1.0, 0.0])
    m.learn()
    state = m.learned_state()
    state["centroids_"] = np.array([[0.7, -1e-9]])
    m.restore_learned(state)
    np.testing.assert_array_equal(m.patrolled_model()[0], [[0.7, 0.0]])


def test_a_model_of_storage_alone_has_nothing_to_patrol() -> None:
    m = LongTermMemory(Vocabulary(["milk"]))
    m.teach("storage_space", [1.0])
    m.learn()
    with pytest.raises(EmptyMemoryError, match="storage context"):
        m.patrolled_model()
    with pytest.raises(NotFittedError, match="LongTermMemory.patrolled_model"):
        LongTermMemory().patrolled_model()


def test_taught_views_are_kept_as_taught_and_padded_when_read() -> None:
    v = Vocabulary(["milk"])
    m = LongTermMemory(v, storage=())
    lv = np.array([1.0])
    m.teach("kitchen", lv)
    lv[0] = 5.0  # the caller's array is not the memory's
    v.add("book")
    m.teach("kitchen", [0.0, 1.0])
    m.teach("office", [0.0, 1.0])
    np.testing.assert_array_equal(m.examples("kitchen"), [[1.0, 0.0], [0.0, 1.0]])
    assert m.n_examples() == {"kitchen": 2, "office": 1}
    assert m.contexts == ("kitchen", "office")
    m.forget("kitchen")
    assert m.contexts == ("office",) and m.n_examples() == {"office": 1}
    with pytest.raises(UnknownContextError, match="a taught context \\(office\\). Got 'kitchen'"):
        m.forget("kitchen")
    with pytest.raises(UnknownContextError, match="a taught context \\(none\\)"):
        LongTermMemory().is_storage("kitchen")


def test_items_of_a_context_reach_the_threshold() -> None:
    m = taught()
    for _ in range(4):
        m.teach("kitchen", [0, 0, 0, 1, 1])  # milk in half the kitchen's views
    m.learn()
    milk = m.vocabulary.index("milk")
    held = max(m.centroids_[i, milk] for i, c in enumerate(m.cluster_contexts_) if c == "kitchen")
    assert 0 < held < 1
    assert "milk" in m.items_of("kitchen", threshold=held)
    assert "milk" not in m.items_of("kitchen", threshold=np.nextafter(held, 2.0))
    assert m.items_of("kitchen", threshold=1e-9) == ("milk", "apple", "cereal")
    with pytest.raises(ValidationError, match="'threshold' parameter of LongTermMemory.items_of"):
        m.items_of("kitchen", threshold=0.0)
    with pytest.raises(UnknownContextError):
        m.items_of("garage")


def test_a_context_taught_after_learning_holds_nothing_yet() -> None:
    m = taught()
    m.learn()
    m.teach("garage", [1, 0, 0, 0, 0])
    assert m.items_of("garage") == ()


def test_views_of_an_older_vocabulary_are_assigned_a_context() -> None:
    v = Vocabulary(["milk", "book"])
    m = LongTermMemory(v, storage=())
    for _ in range(3):
        m.teach("kitchen", [1.0, 0.0])
        m.teach("office", [0.0, 1.0])
    m.learn()
    v.add("honey")  # after learning: the model knows two dimensions
    assert m.predict_context([0.0, 1.0]) == "office"
    assert m.predict_context([1.0, 0.0, 1.0]) == "kitchen"
    assert m.predict_context(np.array([1.0])) == "kitchen"
    with pytest.raises(NotFittedError, match="LongTermMemory.predict_context"):
        LongTermMemory(v).predict_context([1.0])
    with pytest.raises(ValidationError, match="'lv' parameter of LongTermMemory.predict_context"):
        m.predict_context([-1.0])


def test_learning_follows_the_parameters() -> None:
    from ctxmem.sustain import SustainParams

    params = SustainParams(r=2.0, beta=3.0, d=4.0, eta=0.3, tau=0.0)
    a = LongTermMemory(Vocabulary(ITEMS), params=params, epochs=1, seed=5)
    assert (a.params, a.epochs, a.seed) == (params, 1, 5)
    b = LongTermMemory(Vocabulary(ITEMS), params=params, epochs=3, seed=5)
    for m in (a, b):
        for x in ([1, 1, 0, 0, 0], [0, 0, 1, 1, 1], [1, 0, 0, 0, 1]):
            m.teach("home_office" if x[0] else "kitchen", x)
    a.learn()
    b.learn()
    assert a.model_.params == params
    assert not np.array_equal(a.lambdas_, b.lambdas_)  # more epochs, more learning
    default = LongTermMemory()
    assert (default.epochs, default.seed, default.params) == (10, 0, SustainParams())
    with pytest.raises(ValidationError, match="'params' parameter of LongTermMemory"):
        LongTermMemory(params={"r": 2.0})  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="'vocabulary' parameter of LongTermMemory"):
        LongTermMemory(vocabulary=["milk"])  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="'seed' parameter of LongTermMemory"):
        LongTermMemory(seed=-1)


def test_a_learned_model_knows_the_size_it_was_learned_at() -> None:
    v = Vocabulary(["milk"])
    m = LongTermMemory(v, storage=())
    m.teach("kitchen", [1.0])
    model = m.learn()
    assert model is m.model_ and m.size_ == 1 and m.is_learned()
    v.add("book")
    m.check_learned("test")  # no error once learned
    with pytest.raises(NotFittedError, match="^caller: the long-term memory has not learned"):
        LongTermMemory().check_learned("caller")


def test_a_context_is_predicted_for_one_view_at_a_time() -> None:
    m = taught()
    m.learn()
    with pytest.raises(ShapeError, match="'lv' parameter of LongTermMemory.predict_context"):
        m.predict_context([[0, 0, 1, 1, 1]])


def test_a_category_taught_after_learning_gets_a_neutral_attention() -> None:
    v = Vocabulary(["milk", "book"])
    m = LongTermMemory(v, storage=())
    m.teach("kitchen", [1.0, 0.0])
    m.teach("office", [0.0, 1.0])
    m.learn()
    v.add("honey")
    v.add("rice")
    centroids, lambdas, contexts = m.patrolled_model()
    np.testing.assert_array_equal(lambdas, [*m.lambdas_, 1.0, 1.0])
    np.testing.assert_array_equal(centroids[:, :2], m.centroids_)
    assert (centroids[:, 2:] == 0).all() and contexts == m.cluster_contexts_
