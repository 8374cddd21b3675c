"""The GroceryReminder runtime end to end, noise-free, on the paper's household."""

from __future__ import annotations

import pytest

from ctxmem.encoding import Detection
from ctxmem.exceptions import NotFittedError, UnknownContextError, ValidationError
from ctxmem.runtime import GroceryReminder

HOUSE = {
    "home_office": ["book", "mouse", "keyboard", "stapler"],
    "kitchen": ["milk", "apple", "banana", "cereal", "orange", "honey"],
    "dining_area": [],
}
STORAGE = {"storage_space": ["cereal", "stapler", "honey"]}


def dets(names: list[str]) -> list[Detection]:
    return [Detection(n) for n in names]


def taught_reminder(**kwargs: object) -> GroceryReminder:
    """A taught, learned reminder; the paper's product rule unless ``reasoner`` is given
    (these tests pin its arithmetic)."""
    kwargs.setdefault("reasoner", "product")
    kwargs.setdefault("check_within", 0)  # every reported item to buy, as the paper has it
    r = GroceryReminder(**kwargs)  # type: ignore[arg-type]
    for _ in range(5):
        for context, items in {**HOUSE, **STORAGE}.items():
            r.teach(context, dets(items), allow_empty=True)
    r.learn_contexts()
    return r


def test_missing_moved_and_storage() -> None:
    r = taught_reminder()
    assert r.patrolled_contexts == ("home_office", "kitchen", "dining_area")
    assert r.storage_contexts == ("storage_space",)
    kitchen = [i for i in HOUSE["kitchen"] if i not in ("milk", "cereal", "honey")]
    r.observe(dets(HOUSE["home_office"]), "home_office", 1)
    r.observe(dets(kitchen), "kitchen", 1)
    assert r.end_day(1) is None
    r.observe(dets(["honey"]), "dining_area", 2)  # moved, not gone
    report = r.end_day(2, look=lambda ctx: dets(STORAGE[ctx]))
    assert report is not None and report.day == 2
    assert report.missing == ("milk",)
    assert report.in_storage == ("cereal",)
    assert report.item("cereal").explanation["spare_in"] == "storage_space"  # type: ignore[union-attr]
    assert r.grocery_list.missing == ("milk",)
    assert r.compare(["bread"]) == ("milk",)
    r.reset()
    assert r.grocery_list.missing == () and len(r.stcm) == 0


def test_an_unvisited_context_is_unchecked_not_missing_with_the_product_rule() -> None:
    """The product rule reports every item of a place not visited in the window (the paper's
    false alarms); the runtime keeps them apart as unchecked, unless check_within=0."""
    for within, listed in ((None, "unchecked"), (0, "missing")):
        r = taught_reminder(storage=(), check_within=within)
        r.observe(dets(HOUSE["kitchen"]), "kitchen", 1)
        report = r.end_day(2)
        assert report is not None
        assert set(getattr(report, listed)) >= set(HOUSE["home_office"]), within
        other = "missing" if listed == "unchecked" else "unchecked"
        assert not set(getattr(report, other)) & set(HOUSE["home_office"])


def test_labels_never_taught_are_ignored_on_patrol() -> None:
    r = taught_reminder()
    r.observe(dets(["unicorn", *HOUSE["kitchen"], *HOUSE["home_office"]]), "kitchen", 1)
    assert "unicorn" not in r.vocabulary
    assert r.end_day(2).missing == ()  # type: ignore[union-attr]


def test_bad_calls_raise_and_change_nothing() -> None:
    r = GroceryReminder()
    with pytest.raises(NotFittedError):
        r.observe(dets(["milk"]), "kitchen", 1)
    with pytest.raises(ValidationError, match="'context' parameter of GroceryReminder.teach"):
        r.teach("", dets(["milk"]))
    assert len(r.vocabulary) == 0
    r = taught_reminder()
    with pytest.raises(UnknownContextError, match="'garage'"):
        r.observe(dets(["milk"]), "garage", 1)
    r.observe(dets(["milk"]), "kitchen", 3)
    with pytest.raises(ValidationError, match="day 3 or later"):
        r.observe(dets(["milk"]), "kitchen", 2)
    with pytest.raises(ValidationError, match="last observed day 3"):
        r.end_day(2)
    assert len(r.stcm) == 1
    r.end_day(4)
    with pytest.raises(ValidationError, match="after day 4"):
        r.observe(dets(["milk"]), "kitchen", 4)
    with pytest.raises(ValidationError, match="'look'"):
        r.end_day(6, look="storage")  # type: ignore[arg-type]


def test_a_failing_storage_visit_can_be_retried() -> None:
    r = taught_reminder()
    r.observe(dets(HOUSE["home_office"]), "home_office", 1)

    def broken(context: str) -> list[Detection]:
        raise RuntimeError("navigation failed")

    with pytest.raises(RuntimeError):
        r.end_day(2, look=broken)
    assert r.grocery_list.report is None and len(r.stcm) == 1  # nothing half-done
    report = r.end_day(2, look=lambda ctx: dets(STORAGE[ctx]))
    assert report is not None and "cereal" in report.in_storage
