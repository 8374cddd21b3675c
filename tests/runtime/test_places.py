"""The taught places over a household's life: one name per place, no empty views by mistake,
forgetting and renaming recorded, and what the reasoner knew kept over a relearn."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ctxmem.encoding import Detection as D
from ctxmem.exceptions import EmptyMemoryError, UnknownContextError, ValidationError
from ctxmem.reasoning.probabilistic import ProbabilisticReasoner
from ctxmem.runtime import GroceryReminder

HOUSE = {"kitchen": ["milk", "apple", "cereal"], "office": ["book", "mouse"]}


def taught(r: GroceryReminder, views: int = 5) -> GroceryReminder:
    for _ in range(views):
        for context, items in HOUSE.items():
            r.teach(context, [D(i) for i in items])
    r.learn_contexts()
    return r


def milk_gone(r: GroceryReminder, days: range) -> None:
    """Patrol both places every day; the milk is never there."""
    for day in days:
        r.observe([D("apple"), D("cereal")], "kitchen", day)
        r.observe([D("book"), D("mouse")], "office", day)
        r.end_day(day)


def p_gone(r: GroceryReminder, item: str) -> float:
    assert isinstance(r.reasoner, ProbabilisticReasoner)
    return r.reasoner.missing_probabilities()[item]


# -- 1. the default reasoner -------------------------------------------------------------------
def test_the_default_reasoner_is_the_probabilistic_one() -> None:
    assert GroceryReminder().reasoner.name == "probabilistic"
    assert GroceryReminder.open(":memory:").reasoner.name == "probabilistic"
    assert GroceryReminder(reasoner="product").reasoner.name == "product"


# -- 2. one name per place ---------------------------------------------------------------------
def test_place_names_match_as_item_names_do() -> None:
    r = GroceryReminder(storage=())
    r.teach("Kitchen ", [D("milk")])
    r.teach("kitchen", [D("milk")])
    r.teach("  KITCHEN\t", [D("apple")])
    r.teach("Küche", [D("bread")])
    r.teach("küche", [D("bread")])
    assert r.contexts == ("Kitchen", "Küche")  # the first spelling, trimmed
    assert r.ltcm.n_examples() == {"Kitchen": 3, "Küche": 2}
    r.learn_contexts()
    r.observe([D("milk")], "kitchen", 1)  # patrol views match the same way
    assert r.stcm.observations[-1].context == "Kitchen"


def test_a_storage_place_is_taught_under_its_given_name() -> None:
    r = GroceryReminder(storage=("storage_space",))
    r.teach("Storage_Space", [D("milk")])
    assert r.contexts == ("storage_space",) and r.storage_contexts == ("storage_space",)


@pytest.mark.parametrize(
    ("slip", "meant"),
    [("kitchn", "kitchen"), ("kicthen", "kitchen"), ("home-office", "home office")],
)
def test_a_near_duplicate_place_is_refused_with_did_you_mean(slip: str, meant: str) -> None:
    r = GroceryReminder(storage=())
    r.teach(meant, [D("milk")])
    with pytest.raises(ValidationError, match=f"did you mean '{meant}'.*new_context=True"):
        r.teach(slip, [D("milk")])
    assert r.contexts == (meant,) and len(r.vocabulary) == 1
    r.teach(slip, [D("milk")], new_context=True)  # on purpose
    assert r.contexts == (meant, slip)


def test_places_whose_numbers_differ_are_not_near_duplicates() -> None:
    r = GroceryReminder(storage=())
    r.teach("bedroom 1", [D("pillow")])
    r.teach("bedroom 2", [D("pillow")])
    assert r.contexts == ("bedroom 1", "bedroom 2")


def test_an_unknown_place_on_patrol_names_the_closest() -> None:
    r = taught(GroceryReminder(storage=()))
    with pytest.raises(UnknownContextError, match="did you mean 'office'"):
        r.observe([D("book")], "offce", 1)


# -- 4. no empty view by mistake ---------------------------------------------------------------
def test_a_view_with_no_object_is_refused_unless_allowed() -> None:
    r = GroceryReminder(storage=(), min_confidence=0.5)
    for dets in ([], [D("milk", 0.2)]):
        with pytest.raises(ValidationError, match="at least one detection.*allow_empty=True"):
            r.teach("kitchen", dets)
    assert r.contexts == () and len(r.vocabulary) == 0
    r.teach("hall", [], allow_empty=True)
    assert r.contexts == ("hall",)


def test_an_empty_view_of_a_durable_reminder_writes_nothing(tmp_path: Path) -> None:
    with GroceryReminder.open(tmp_path / "home.db") as r:
        with pytest.raises(ValidationError, match="allow_empty"):
            r.teach("kitchen", [])
        assert r.history() == ()


# -- 3. undoing a place or a view --------------------------------------------------------------
def test_forgetting_a_place_drops_its_views_and_learns_again() -> None:
    r = taught(GroceryReminder(storage=()))
    r.teach("garage", [D("drill")])
    r.observe([D("drill")], "garage", 1)
    r.observe([D("apple")], "kitchen", 1)
    r.forget_context("Garage")
    assert r.contexts == ("kitchen", "office")
    assert [o.context for o in r.stcm.observations] == ["kitchen"]
    assert "garage" not in r.ltcm.cluster_contexts_  # learned again at once
    assert r.reasoner.contexts_ == ("kitchen", "office")  # type: ignore[attr-defined]
    with pytest.raises(UnknownContextError):
        r.observe([D("drill")], "garage", 1)


def test_forgetting_the_last_patrolled_place_changes_nothing() -> None:
    r = GroceryReminder(storage=())
    for _ in range(3):
        r.teach("kitchen", [D("milk")])
    r.learn_contexts()
    with pytest.raises(EmptyMemoryError, match="no patrolled place would be left"):
        r.forget_context("kitchen")
    assert r.contexts == ("kitchen",) and r.ltcm.n_examples() == {"kitchen": 3}


def test_renaming_keeps_views_patrol_views_beliefs_and_storage() -> None:
    r = taught(GroceryReminder(storage=("pantry",)))
    r.teach("pantry", [D("milk")])
    milk_gone(r, range(1, 7))
    r.observe([D("apple"), D("cereal")], "kitchen", 7)
    before = p_gone(r, "milk")
    r.rename_context("kitchen", "Galley")
    r.rename_context("pantry", "larder")
    assert r.contexts == ("Galley", "office", "larder") and r.storage_contexts == ("larder",)
    assert r.stcm.observations[-1].context == "Galley"
    assert p_gone(r, "milk") == pytest.approx(before, abs=1e-12) and before > 0.99
    r.end_day(7)
    r.observe([D("apple"), D("cereal")], "galley", 8)
    report = r.end_day(8, look=lambda place: [D("milk")] if place == "larder" else [])
    assert report is not None and report.in_storage == ("milk",)
    with pytest.raises(ValidationError, match="a name no other place has"):
        r.rename_context("office", "galley")


def test_dropping_a_view_and_the_last_view(tmp_path: Path) -> None:
    r = GroceryReminder(storage=())
    for items in (["milk"], ["milk", "apple"], ["book"]):
        r.teach("kitchen", [D(i) for i in items])
    r.teach("office", [D("book")])
    assert r.taught_views("kitchen") == (("milk",), ("milk", "apple"), ("book",))
    r.drop_view("kitchen", 2)  # the book photographed in the kitchen by mistake
    assert r.taught_views("kitchen") == (("milk",), ("milk", "apple"))
    with pytest.raises(ValidationError, match=r"index.*\[0, 1\]"):
        r.drop_view("kitchen", 2)
    r.drop_view("office", 0)
    assert r.contexts == ("kitchen",)


def test_the_changes_are_recorded_and_a_reopened_database_keeps_them(tmp_path: Path) -> None:
    db = tmp_path / "home.db"
    with GroceryReminder.open(db, storage=()) as r:
        taught(r, views=3)
        r.teach("garage", [D("drill")])
        r.teach("kitchen", [D("book")])
        r.drop_view("kitchen", 3)
        r.forget_context("garage")
        milk_gone(r, range(1, 3))
        r.rename_context("office", "study")
        kinds = [e.kind for e in r.history()]
        state = (r.contexts, r.taught_views("kitchen"), p_gone(r, "milk"), r.report)
    assert kinds.count("drop_view") == kinds.count("forget_context") == 1
    assert kinds.count("rename_context") == 1
    with GroceryReminder.open(db) as again:
        assert (again.contexts, again.taught_views("kitchen")) == state[:2]
        assert p_gone(again, "milk") == state[2]
        assert again.report == state[3]


def test_a_refused_change_records_nothing(tmp_path: Path) -> None:
    with GroceryReminder.open(tmp_path / "home.db", storage=()) as r:
        taught(r, views=2)
        n = len(r.history())
        for bad in (
            lambda: r.forget_context("attic"),
            lambda: r.rename_context("kitchen", "office"),
            lambda: r.rename_context("kitchen", " "),
            lambda: r.drop_view("kitchen", -1),
            lambda: r.drop_view("kitchen", True),
        ):
            with pytest.raises((UnknownContextError, ValidationError)):
                bad()
        assert len(r.history()) == n


# -- 5. a relearn keeps what the reasoner knew ---------------------------------------------------
def test_one_more_taught_view_keeps_every_belief_that_still_holds() -> None:
    r = taught(GroceryReminder(storage=()))
    milk_gone(r, range(1, 7))
    p = r.reasoner
    assert isinstance(p, ProbabilisticReasoner)
    gone, informative = p_gone(r, "milk"), p._informative[p.labels_.index("milk")]
    assert gone > 0.99 and informative >= 12
    r.teach("kitchen", [D("milk"), D("apple"), D("cereal")])
    r.learn_contexts()
    assert p_gone(r, "milk") == pytest.approx(gone, abs=1e-12)
    assert p._informative[p.labels_.index("milk")] == informative
    milk_gone(r, range(7, 9))
    report = r.report
    assert report is not None and report.day == 8 and "milk" in report.missing


def test_a_new_item_and_an_item_whose_home_moved_start_from_the_prior() -> None:
    r = taught(GroceryReminder(storage=()))
    milk_gone(r, range(1, 5))
    p = r.reasoner
    assert isinstance(p, ProbabilisticReasoner)
    prior = p.params.prior_missing
    for _ in range(10):  # the milk now lives in the office
        r.teach("office", [D("book"), D("mouse"), D("milk")])
    r.teach("office", [D("stapler")])
    r.learn_contexts()
    assert p_gone(r, "stapler") == pytest.approx(prior)
    assert p_gone(r, "milk") == pytest.approx(prior)  # its home moved: fresh
    assert p_gone(r, "book") < 0.5  # still where it was


def test_binding_again_is_the_identity_on_an_unchanged_memory() -> None:
    r = taught(GroceryReminder(storage=()))
    milk_gone(r, range(1, 4))
    p = r.reasoner
    assert isinstance(p, ProbabilisticReasoner)
    before = (p.log_belief_, p.p_detect_.copy(), p._informative.copy(), dict(p._last_seen))
    p.bind(r.ltcm)
    np.testing.assert_array_equal(p.log_belief_, before[0])
    np.testing.assert_array_equal(p.p_detect_, before[1])
    np.testing.assert_array_equal(p._informative, before[2])
    assert p._last_seen == before[3]


# -- a storage place taught exactly like a patrolled one ----------------------------------------
def test_identical_views_of_two_places_are_explained() -> None:
    from ctxmem.exceptions import IndistinguishablePlacesWarning

    r = GroceryReminder()
    for _ in range(3):
        r.teach("kitchen", [D("milk"), D("apple")])
        r.teach("storage_space", [D("milk"), D("apple")])
    with pytest.warns(IndistinguishablePlacesWarning, match=r"'kitchen' and 'storage_space'.*30"):
        r.learn_contexts()
    assert r.ltcm.cluster_contexts_.count("kitchen") == 30  # what the warning explains
    apart = GroceryReminder()
    for _ in range(3):
        apart.teach("kitchen", [D("milk"), D("apple")])
        apart.teach("storage_space", [D("milk"), D("rice")])
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        apart.learn_contexts()
