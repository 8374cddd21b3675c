from __future__ import annotations

import pytest

from ctxmem.exceptions import ValidationError
from ctxmem.predict import MissingItem, MissingReport
from ctxmem.runtime import GroceryList


def report(day: int, *names: str, storage: tuple[str, ...] = ()) -> MissingReport:
    items = tuple(MissingItem(n, 0.5, in_storage=n in storage) for n in names)
    return MissingReport(day, "product", items)


def test_list_follows_the_latest_report_and_keeps_history() -> None:
    g = GroceryList()
    assert g.missing == () and g.report is None
    g.update(report(2, "milk", "apple"))
    g.update(report(4, "milk", "cereal", storage=("cereal",)))
    assert g.missing == ("milk",)
    assert g.in_storage == ("cereal",)
    assert [r.day for r in g.history] == [2, 4]
    assert len(g) == 1


def test_compare_with_user_list() -> None:
    g = GroceryList()
    g.update(report(6, "banana", "milk", "cereal", "mouse"))
    assert g.compare(["banana", " Mouse "]) == ("milk", "cereal")
    assert g.compare([]) == ("banana", "milk", "cereal", "mouse")
    with pytest.raises(ValidationError, match="'user_list'"):
        g.compare("banana")
    with pytest.raises(ValidationError, match="strings"):
        g.compare(["banana", 3])  # type: ignore[list-item]


def test_reset_after_shopping() -> None:
    g = GroceryList()
    g.update(report(6, "milk"))
    g.reset()
    assert g.missing == () and g.compare(["x"]) == ()
    assert len(g.history) == 1
    with pytest.raises(ValidationError):
        g.update(["milk"])  # type: ignore[arg-type]


def test_compare_normalises_both_lists_and_keeps_the_robots_spelling() -> None:
    g = GroceryList()
    g.update(report(2, " Milk", "Crème fraîche", "orange juice"))
    assert g.compare(["milk", "CRE\u0300ME FRAI\u0302CHE"]) == ("orange juice",)
    assert g.compare(["Orange  Juice "]) == (" Milk", "Crème fraîche")
    for blank in ("", "  ", "\t"):
        with pytest.raises(ValidationError, match="non-blank"):
            g.compare(["milk", blank])


def test_the_old_name_of_missing_warns_and_answers_the_same() -> None:
    g = GroceryList()
    g.update(MissingReport(2, "product", (MissingItem("milk", 0.4),)))
    with pytest.warns(DeprecationWarning, match="GroceryList.missing"):
        assert g.items == g.missing == ("milk",)
