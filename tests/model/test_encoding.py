from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from ctxmem.encoding import (
    Detection,
    Encoder,
    Vocabulary,
    display_name,
    normalize_name,
    pad_lv,
)
from ctxmem.exceptions import ShapeError, UnknownLabelError, ValidationError
from strategies import spelling_variants

LABELS = st.lists(st.sampled_from(["milk", "apple", "book", "mouse", "honey"]), max_size=12)


def test_vocabulary_is_stable_and_grows() -> None:
    v = Vocabulary(["milk", "apple", "milk"])
    assert v.labels == ("milk", "apple")
    assert v.add("book") == 2
    assert v.add("milk") == 0
    assert v.index("apple") == 1
    assert list(v) == ["milk", "apple", "book"]


def test_vocabulary_rejects_unknown_and_bad_labels() -> None:
    v = Vocabulary(["milk"])
    with pytest.raises(UnknownLabelError, match="'bread'"):
        v.index("bread")
    with pytest.raises(ValidationError, match="'label' parameter"):
        v.add("")
    with pytest.raises(ValidationError):
        v.extend(["ok", 3])  # type: ignore[list-item]
    assert v.labels == ("milk",)  # nothing added by the failed extend


@pytest.mark.parametrize(
    ("mode", "expected"),
    [("presence", [1.0, 1.0, 0.0]), ("count", [2.0, 1.0, 0.0]), ("confidence", [0.9, 0.5, 0.0])],
)
def test_encode_modes(mode: str, expected: list[float]) -> None:
    enc = Encoder(Vocabulary(["milk", "apple", "book"]), mode=mode)  # type: ignore[arg-type]
    dets = [Detection("milk", 0.9), Detection("apple", 0.5), Detection("milk", 0.3)]
    np.testing.assert_allclose(enc.encode(dets), expected)


def test_encode_unknown_label_raises_and_changes_nothing() -> None:
    v = Vocabulary(["milk"])
    enc = Encoder(v)
    with pytest.raises(UnknownLabelError, match="bread"):
        enc.encode([Detection("milk"), Detection("bread")])
    assert v.labels == ("milk",)
    np.testing.assert_array_equal(enc.encode([Detection("bread")], ignore_unknown=True), [0.0])


def test_grow_adds_after_validation_only() -> None:
    v = Vocabulary()
    enc = Encoder(v)
    with pytest.raises(ValidationError):
        enc.encode([Detection("milk"), Detection("apple", confidence=1.5)], grow=True)
    assert len(v) == 0
    np.testing.assert_array_equal(enc.encode([Detection("apple")], grow=True), [1.0])


def test_min_confidence_drops_weak_detections() -> None:
    enc = Encoder(Vocabulary(["milk"]), min_confidence=0.5)
    np.testing.assert_array_equal(enc.encode([Detection("milk", 0.4)]), [0.0])


def test_old_lvs_pad_and_decode() -> None:
    v = Vocabulary(["milk"])
    enc = Encoder(v)
    old = enc.encode([Detection("milk")])
    v.add("apple")
    assert enc.decode(old) == ["milk"]
    np.testing.assert_array_equal(enc.pad(old), [1.0, 0.0])
    with pytest.raises(ShapeError):
        pad_lv([1.0, 0.0, 1.0], 2)
    with pytest.raises(ValidationError, match="non-negative"):
        enc.decode([-1.0, 0.0])


def test_bad_arguments() -> None:
    with pytest.raises(ValidationError, match="'mode' parameter of Encoder"):
        Encoder(Vocabulary(), mode="bag")  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="'detections'"):
        Encoder(Vocabulary(["milk"])).encode("milk")  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="'vocabulary'"):
        Encoder(["milk"])  # type: ignore[arg-type]


@given(LABELS)
def test_presence_round_trip(labels: list[str]) -> None:
    enc = Encoder(Vocabulary())
    lv = enc.encode([Detection(label) for label in labels], grow=True)
    assert set(enc.decode(lv)) == set(labels)
    assert ((lv == 0) | (lv == 1)).all()


@given(LABELS)
def test_count_sums_to_detections(labels: list[str]) -> None:
    enc = Encoder(Vocabulary(), mode="count")
    lv = enc.encode([Detection(label) for label in labels], grow=True)
    assert lv.sum() == len(labels)
    assert enc.decode(lv, threshold=1.0) == [x for x in enc.vocabulary if x in labels]


@given(spelling_variants())
def test_spellings_of_one_name_are_one_category(names: tuple[str, str]) -> None:
    first, other = names
    assert normalize_name(first) == normalize_name(other)
    v = Vocabulary([first])
    assert v.add(other) == 0 and len(v) == 1 and other in v
    assert v.labels == (display_name(first),)  # shown as first taught
    enc = Encoder(v, mode="count")
    np.testing.assert_array_equal(enc.encode([Detection(first), Detection(other)]), [2.0])


def test_the_display_keeps_the_first_spelling() -> None:
    v = Vocabulary(["  Orange Juice ", "orange  juice", "ORANGE JUICE"])
    assert v.labels == ("Orange Juice",)
    assert v.index("orange juice") == 0
    assert "Cafe\u0301" in Vocabulary(["caf\u00e9"])  # decomposed and composed é
    assert normalize_name("Straße") == normalize_name("STRASSE")


@pytest.mark.parametrize("blank", ["", " ", "\t\n", "\u3000"])
def test_blank_names_are_refused(blank: str) -> None:
    v = Vocabulary(["milk"])
    with pytest.raises(ValidationError, match="non-blank"):
        v.add(blank)
    with pytest.raises(ValidationError, match="'detections' parameter of Encoder.encode"):
        Encoder(v).encode([Detection("milk"), Detection(blank)], grow=True)
    assert v.labels == ("milk",)


def test_normalized_names_are_remembered_within_a_bound(monkeypatch: pytest.MonkeyPatch) -> None:
    import ctxmem.encoding as enc

    monkeypatch.setattr(enc, "_NORMALIZED", {})
    monkeypatch.setattr(enc, "_NORMALIZED_MAX", 5)
    names = [f"  Item\t{i} " for i in range(20)]
    assert [enc.normalize_name(n) for n in names] == [f"item {i}" for i in range(20)]
    assert [enc.normalize_name(n) for n in names] == [f"item {i}" for i in range(20)]
    assert len(enc._NORMALIZED) == 5


CONFIDENT = st.lists(
    st.tuples(st.sampled_from(["milk", "apple", "book"]), st.sampled_from([0.1, 0.5, 0.9, 1.0])),
    max_size=8,
)


@given(CONFIDENT, st.sampled_from(["presence", "count", "confidence"]))
def test_a_weak_detection_drops_itself_only(dets: list[tuple[str, float]], mode: str) -> None:
    """Encoding with ``min_confidence`` is encoding the detections that reach it."""
    vocab = Vocabulary(["milk", "apple", "book"])
    strict = Encoder(vocab, mode=mode, min_confidence=0.5)  # type: ignore[arg-type]
    plain = Encoder(vocab, mode=mode)  # type: ignore[arg-type]
    detections = [Detection(label, c) for label, c in dets]
    np.testing.assert_array_equal(
        strict.encode(detections), plain.encode([d for d in detections if d.confidence >= 0.5])
    )


def test_detections_after_a_weak_one_are_kept() -> None:
    enc = Encoder(Vocabulary(["milk", "apple"]), min_confidence=0.5)
    np.testing.assert_array_equal(enc.encode([Detection("milk", 0.2), Detection("apple")]), [0, 1])
    # a weak detection of an unknown label is dropped before it could raise
    np.testing.assert_array_equal(enc.encode([Detection("bread", 0.2), Detection("milk")]), [1, 0])
    grown = Encoder(Vocabulary(), min_confidence=0.5)
    np.testing.assert_array_equal(grown.encode([Detection("bread", 0.2)], grow=True), [])
    assert grown.vocabulary.labels == ()  # nothing learnt from a detection below the cut


def test_decode_takes_one_lv() -> None:
    enc = Encoder(Vocabulary(["milk", "apple"]))
    with pytest.raises(ShapeError, match="'lv' parameter of Encoder.decode must be a 1-D array"):
        enc.decode([[1.0, 0.0]])
    with pytest.raises(ValidationError, match="'lv' parameter of Encoder.decode must be non-neg"):
        enc.decode([0.0, -1.0])
    with pytest.raises(ValidationError, match="'threshold' parameter of Encoder.decode"):
        enc.decode([1.0, 0.0], threshold=float("nan"))
    assert enc.decode([0.2, 0.7], threshold=0.2) == ["milk", "apple"]
    assert enc.decode([0.2, 0.7]) == ["apple"]


def test_vocabularies_compare_by_their_labels_in_order() -> None:
    v = Vocabulary(["milk", "apple"])
    assert v == Vocabulary(["milk", "apple", " Milk"])
    assert v != Vocabulary(["apple", "milk"])
    assert v != Vocabulary(["milk"])
    assert v != ["milk", "apple"]
    with pytest.raises(TypeError):
        hash(v)
    assert repr(v) == "Vocabulary(['milk', 'apple'])"


def test_a_copy_of_a_vocabulary_grows_on_its_own() -> None:
    v = Vocabulary(["milk", "Apple"])
    c = v.copy()
    assert c == v and c is not v
    c.add("book")
    assert v.labels == ("milk", "Apple") and c.labels == ("milk", "Apple", "book")


def test_indices_of_several_labels() -> None:
    v = Vocabulary(["milk", "apple", "book"])
    assert v.indices(["book", " MILK", "book"]) == [2, 0, 2]
    assert v.indices([]) == []
    with pytest.raises(UnknownLabelError, match="one of the 3 known categories"):
        v.indices(["milk", "bread"])
    with pytest.raises(UnknownLabelError):
        v.index(3)  # type: ignore[arg-type]
    assert 3 not in v and "bread" not in v


def test_pad_lv_extends_one_lv_or_a_stack_with_zeros() -> None:
    np.testing.assert_array_equal(pad_lv([1.0, 2.0], 4), [1.0, 2.0, 0.0, 0.0])
    np.testing.assert_array_equal(pad_lv([[1.0], [2.0]], 3), [[1.0, 0.0, 0.0], [2.0, 0.0, 0.0]])
    np.testing.assert_array_equal(pad_lv([[1.0, 3.0]], 2), [[1.0, 3.0]])
    assert pad_lv(np.zeros((0, 2)), 5).shape == (0, 5)
    assert pad_lv([], 2).tolist() == [0.0, 0.0]
    with pytest.raises(ShapeError, match="'lv' parameter of pad_lv must be a 1-D or 2-D array"):
        pad_lv(np.zeros((1, 1, 1)), 2)
    with pytest.raises(ShapeError, match="'lv' parameter of pad_lv must be at most 1 dimensions"):
        pad_lv([[1.0, 0.0]], 1)
    with pytest.raises(ValidationError, match="'lv' parameter of pad_lv must be non-negative"):
        pad_lv([-1.0], 2)
