"""The paper's product reasoner: what its report holds, in which order, and why."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given

from ctxmem.encoding import Vocabulary
from ctxmem.exceptions import EmptyMemoryError, NotFittedError, ValidationError
from ctxmem.ltcm import LongTermMemory
from ctxmem.predict import Reasoner, window_missing
from ctxmem.reasoning import REASONERS, ProductReasoner, make_reasoner
from ctxmem.reasoning.product import seen_in
from ctxmem.stcm import Observation, ShortTermMemory
from strategies import patrol_views

ITEMS = ["milk", "apple", "cereal", "book", "mouse", "rice"]


def memory() -> LongTermMemory:
    """The kitchen holds milk, apple and cereal; the office book and mouse, the book in half
    of its views; the pantry (storage) rice."""
    m = LongTermMemory(Vocabulary(ITEMS), storage=("pantry",))
    for v in range(4):
        m.teach("kitchen", [1, 1, 1, 0, 0, 0])
        m.teach("home_office", [0, 0, 0, v % 2, 1, 0])
        m.teach("pantry", [0, 0, 0, 0, 0, 1])
    m.learn()
    return m


LTCM = memory()


def bound(min_strength: float = 0.0) -> ProductReasoner:
    r = ProductReasoner(min_strength)
    r.bind(LTCM)
    return r


def window(*views: tuple[str, list[float], int]) -> ShortTermMemory:
    stcm = ShortTermMemory(days=2)
    stcm.extend([Observation(np.array(lv, dtype=float), ctx, day) for ctx, lv, day in views])
    return stcm


def test_the_report_holds_what_no_view_of_the_window_shows_strongest_first() -> None:
    stcm = window(("kitchen", [1, 0, 0, 0, 0, 0], 1), ("home_office", [0, 0, 0, 0, 1, 0], 2))
    report = bound().report(stcm, 2)
    centroids, lambdas, _ = LTCM.patrolled_model()
    missing, strength = window_missing(stcm.lvs(2, size=6), centroids, lambdas)
    names = [ITEMS[j] for j in np.flatnonzero(missing)]
    assert sorted(report.missing) == sorted(names) == ["apple", "book", "cereal"]
    assert [i.strength for i in report.items] == sorted(
        (float(strength[j]) for j in np.flatnonzero(missing)), reverse=True
    )
    # the book, held in half the office's views, is under a lower attention: the strongest;
    # apple and cereal tie, in name order
    assert report.missing == ("book", "apple", "cereal")
    assert report.items[0].strength > report.items[-1].strength
    assert (report.day, report.reasoner) == (2, "product")


def test_items_of_equal_strength_are_in_name_order() -> None:
    report = bound().report(window(("home_office", [0, 0, 0, 1, 1, 0], 1)), 2)
    assert report.missing == ("apple", "cereal", "milk")  # equally strong: by name
    assert len({i.strength for i in report.items}) == 1


def test_each_item_says_where_it_was_expected_and_how_often_that_was_visited() -> None:
    stcm = window(
        ("kitchen", [1, 0, 1, 0, 0, 0], 1),
        ("home_office", [0, 0, 0, 0, 1, 0], 1),
        ("kitchen", [1, 0, 1, 0, 0, 0], 2),
    )
    report = bound().report(stcm, 2)
    apple = report.item("apple")
    book = report.item("book")
    assert apple is not None and book is not None
    assert apple.explanation == {
        "expected_in": ["kitchen"],
        "window": [1, 2],
        "observations": 3,
        "visits_to_expected": 2,
    }
    assert book.explanation["expected_in"] == ["home_office"]
    assert book.explanation["visits_to_expected"] == 1
    assert apple.probability is None and not apple.in_storage


def test_the_window_is_the_one_that_ends_on_the_day() -> None:
    stcm = window(("kitchen", [0, 0, 0, 0, 0, 0], 1), ("kitchen", [1, 1, 1, 0, 0, 0], 3))
    stcm.flush(1)  # day 1 was processed: the day-3 window starts on day 2
    report = bound().report(stcm, 3)
    assert "milk" not in report.missing and set(report.missing) == {"book", "mouse"}
    assert report.items[0].explanation["window"] == [2, 3]


def test_a_window_with_no_view_reports_nothing() -> None:
    empty = bound().report(ShortTermMemory(), 4)
    assert empty.items == () and empty.day == 4


def test_only_items_stronger_than_the_minimum_are_reported() -> None:
    stcm = window(("kitchen", [1, 0, 0, 0, 0, 0], 1), ("home_office", [0, 0, 0, 0, 1, 0], 2))
    everything = bound().report(stcm, 2)
    weakest = everything.items[-1].strength  # apple and cereal
    assert bound(weakest).report(stcm, 2).missing == ("book",)
    assert bound(np.nextafter(weakest, 0.0)).report(stcm, 2).missing == everything.missing


def test_storage_holds_a_spare_where_its_view_detects_it() -> None:
    r = bound()
    views = {"pantry": np.array([0.0, 1.0, 0.0, 0.0, 0.0, 1.0]), "cellar": np.array([1.0])}
    assert r.spares(views, ["rice", "apple", "milk", "honey"]) == {
        "rice": "pantry",
        "apple": "pantry",
        "milk": "cellar",
    }


def test_the_first_storage_view_that_shows_an_item_is_where_it_is() -> None:
    labels = ["milk", "rice"]
    views = {"pantry": np.array([0.0, 2.0]), "cellar": np.array([1.0, 1.0])}
    assert seen_in(views, ["rice", "milk"], labels) == {"rice": "pantry", "milk": "cellar"}
    assert seen_in(views, ["rice"], ["milk", "honey", "rice"]) == {}  # past the view's end
    assert seen_in({}, ["rice"], labels) == {}


@given(patrol_views(2, 5))
def test_an_item_seen_in_the_window_is_never_reported(
    days: list[list[tuple[int, tuple[bool, ...]]]],
) -> None:
    contexts = ("kitchen", "home_office")
    stcm = ShortTermMemory(days=len(days))
    seen: set[str] = set()
    for day, views in enumerate(days, start=1):
        for ctx, flags in views:
            stcm.add(Observation(np.array([*flags, 0.0], dtype=float), contexts[ctx], day))
            seen |= {ITEMS[j] for j, f in enumerate(flags) if f}
    report = bound().report(stcm, len(days))
    assert not set(report.missing) & seen
    if len(stcm):
        assert set(report.missing) == {"milk", "apple", "cereal", "book", "mouse"} - seen


def test_the_reasoner_needs_a_learned_memory() -> None:
    r = ProductReasoner()
    with pytest.raises(NotFittedError, match="ProductReasoner.report needs bind"):
        r.report(ShortTermMemory(), 1)
    with pytest.raises(NotFittedError, match="ProductReasoner needs bind"):
        r.spares({}, ["milk"])
    with pytest.raises(NotFittedError, match="ProductReasoner.bind"):
        r.bind(LongTermMemory(Vocabulary(ITEMS)))
    storage_only = LongTermMemory(Vocabulary(["rice"]), storage=("pantry",))
    storage_only.teach("pantry", [1.0])
    storage_only.learn()
    r.bind(storage_only)
    with pytest.raises(EmptyMemoryError):
        r.report(window(("pantry", [1.0], 1)), 1)


def test_the_reasoner_keeps_nothing_between_reports() -> None:
    r = bound()
    stcm = window(("kitchen", [1, 1, 1, 0, 0, 0], 1))
    before = r.report(stcm, 1)
    r.observe(Observation(np.zeros(6), "kitchen", 1))
    r.end_day(1)
    r.reset()
    assert r.report(stcm, 1) == before
    with pytest.raises(ValidationError, match="'day' parameter of ProductReasoner.report"):
        r.report(stcm, -1)


@pytest.mark.parametrize("bad", [-0.1, 1.0, 2.0])
def test_the_minimum_strength_is_below_one(bad: float) -> None:
    with pytest.raises(ValidationError, match="'min_strength' parameter of ProductReasoner"):
        ProductReasoner(bad)


def test_reasoners_are_made_by_name() -> None:
    assert isinstance(make_reasoner("product"), ProductReasoner)
    assert make_reasoner("probabilistic").name == "probabilistic"
    mine = ProductReasoner(0.5)
    assert make_reasoner(mine) is mine and isinstance(mine, Reasoner)
    assert sorted(REASONERS) == ["probabilistic", "product"]
    assert ProductReasoner().min_strength == 0.0
    with pytest.raises(ValidationError, match="one of \\['probabilistic', 'product'\\]"):
        make_reasoner("oracle")
    with pytest.raises(ValidationError, match="a registered name or a Reasoner"):
        make_reasoner(object())  # type: ignore[arg-type]


def test_views_taken_before_the_vocabulary_grew_are_read_padded() -> None:
    v = Vocabulary(["milk", "apple"])
    m = LongTermMemory(v, storage=())
    m.teach("kitchen", [1.0, 1.0])
    stcm = window(("kitchen", [1.0, 0.0], 0))  # day 0 is a day like any other
    v.add("rice")
    m.teach("kitchen", [1.0, 1.0, 1.0])
    m.learn()
    r = ProductReasoner()
    r.bind(m)
    assert sorted(r.report(stcm, 0).missing) == ["apple", "rice"]


def test_an_empty_report_still_names_its_reasoner() -> None:
    empty = bound().report(ShortTermMemory(), 3)
    assert (empty.day, empty.reasoner, empty.items) == (3, "product", ())
