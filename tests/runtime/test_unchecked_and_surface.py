"""A holiday is not a shopping list (``unchecked``), and the reminder's Python surface: the
top-level names, its repr and notebook table, and a comparison that shows as a table."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from ctxmem.encoding import Detection as D
from ctxmem.runtime import GroceryReminder, ListComparison, status_document

HOUSE = {"kitchen": ["milk", "apple", "cereal"], "office": ["book", "mouse"]}


def taught(r: GroceryReminder) -> GroceryReminder:
    for _ in range(5):
        for context, items in HOUSE.items():
            r.teach(context, [D(i) for i in items])
    r.learn_contexts()
    return r


def before_the_holiday(r: GroceryReminder) -> None:
    """Four days of patrol: everything there, but the milk, gone after day 1."""
    for day in (1, 2, 3, 4):
        milk = [D("milk")] if day == 1 else []
        r.observe([D("apple"), D("cereal"), *milk], "kitchen", day)
        r.observe([D("book"), D("mouse")], "office", day)
        r.end_day(day)


@pytest.mark.parametrize("days", [14, 365])
def test_a_holiday_leaves_the_unseen_items_unchecked_not_on_the_list(days: int) -> None:
    r = taught(GroceryReminder(storage=()))
    before_the_holiday(r)
    report = None
    for day in range(5, 5 + days):
        report = r.end_day(day) or report
    assert report is not None and report.day >= 4 + days - 1
    assert report.missing == ("milk",)  # seen gone before the break: still to buy
    assert set(report.unchecked) == {"apple", "cereal", "book", "mouse"}
    assert not set(report.unchecked) & set(report.missing + report.in_storage)
    assert all(i.last_checked == 4 for i in report.items if i.unchecked)
    assert "not checked since day 4" in repr(report)
    assert "not checked since day 4" in report._repr_html_()
    assert r.grocery_list.missing == ("milk",)
    assert r.compare([]) == ("milk",)


def test_checking_again_ends_unchecked() -> None:
    r = taught(GroceryReminder(storage=()))
    before_the_holiday(r)
    for day in range(5, 19):
        r.end_day(day)
    r.observe([D("apple"), D("cereal")], "kitchen", 19)
    r.observe([D("book"), D("mouse")], "office", 19)
    r.end_day(19)
    r.observe([D("apple"), D("cereal")], "kitchen", 20)
    r.observe([D("book"), D("mouse")], "office", 20)
    report = r.end_day(20)
    assert report is not None and report.unchecked == () and report.missing == ("milk",)


def test_an_unchecked_item_is_not_looked_for_in_storage() -> None:
    r = taught(GroceryReminder(storage=("pantry",)))
    r.teach("pantry", [D("cereal")])
    before_the_holiday(r)
    looked: list[str] = []

    def look(place: str) -> list[D]:
        looked.append(place)
        return [D("cereal")]

    for day in range(5, 19):
        report = r.end_day(day, look=look)
    assert report is not None and "cereal" in report.unchecked and report.in_storage == ()
    assert looked  # the milk, to buy, was looked for


def test_check_within_zero_is_the_papers_list_and_is_validated() -> None:
    r = taught(GroceryReminder(storage=(), check_within=0))
    before_the_holiday(r)
    for day in range(5, 19):
        report = r.end_day(day) or None
    assert report is not None and report.unchecked == ()
    with pytest.raises(Exception, match="check_within"):
        GroceryReminder(check_within=-1)


def test_unchecked_survives_reopening_and_reaches_the_status(tmp_path: Path) -> None:
    db = tmp_path / "home.db"
    with GroceryReminder.open(db, storage=()) as r:
        taught(r)
        before_the_holiday(r)
        for day in range(5, 19):
            r.end_day(day)
        expected = r.report
    with GroceryReminder.open(db, read_only=True) as again:
        assert again.report == expected
        doc = status_document(again)
    assert set(doc["unchecked"]) == {"apple", "cereal", "book", "mouse"}
    assert doc["missing"] == ["milk"]
    by_name = {i["name"]: i for i in doc["items"]}
    assert by_name["apple"]["to_do"] == "check" and by_name["apple"]["last_checked"] == 4
    out = subprocess.run(
        [sys.executable, "-m", "ctxmem", "status", "--db", str(db)],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    assert "not checked recently" in out and "not checked since day 4" in out


def test_a_database_written_before_unchecked_keeps_its_list(tmp_path: Path) -> None:
    """A database that stores no check_within replays its recorded reports as they were."""
    import sqlite3

    db = tmp_path / "old.db"
    with GroceryReminder.open(db, storage=(), check_within=0) as r:
        taught(r)
        before_the_holiday(r)
        for day in range(5, 19):
            r.end_day(day)
        old = r.report
    with sqlite3.connect(db) as conn:  # as an older ctxmem wrote it: no such parameter
        row = conn.execute("SELECT value FROM meta WHERE key = 'params'").fetchone()
        assert row is not None and '"check_within"' in row[0]
        import json

        params = json.loads(row[0])
        del params["check_within"]
        conn.execute("UPDATE meta SET value = ? WHERE key = 'params'", (json.dumps(params),))
    with GroceryReminder.open(db) as r:
        assert r.params["check_within"] == 0
        assert r.report == old and r.report is not None and r.report.unchecked == ()


# -- the Python surface ------------------------------------------------------------------------
def test_the_top_level_names() -> None:
    out = subprocess.run(
        [
            sys.executable,
            "-c",
            "import sys, ctxmem; assert 'numpy' not in sys.modules; "
            "from ctxmem import Detection, GroceryReminder, MissingReport; "
            "import ctxmem.runtime, ctxmem.encoding; "
            "assert GroceryReminder is ctxmem.runtime.GroceryReminder; "
            "assert Detection is ctxmem.encoding.Detection; print('ok')",
        ],
        capture_output=True,
        text=True,
        check=True,
    )
    assert out.stdout.strip() == "ok"
    import ctxmem

    assert {"Detection", "GroceryReminder", "MissingReport"} <= set(dir(ctxmem))
    with pytest.raises(AttributeError, match="no attribute 'Nope'"):
        ctxmem.Nope  # noqa: B018


def test_the_repr_and_the_notebook_table_say_what_it_is(tmp_path: Path) -> None:
    r = GroceryReminder(storage=())
    assert repr(r).splitlines()[0] == "GroceryReminder()" and "not learned yet" in repr(r)
    taught(r)
    before_the_holiday(r)
    text = repr(r)
    assert "probabilistic (learned)" in text and "kitchen, office" in text
    assert "to buy (day 4)" in text and "milk" in text
    html = r._repr_html_()
    assert html.startswith('<table class="ctxmem">') and "in memory" in html
    weird = GroceryReminder(storage=())
    weird.teach("<b>hall</b>", [D("milk")])
    assert "<b>" not in weird._repr_html_() and "&lt;b&gt;" in weird._repr_html_()
    with GroceryReminder.open(tmp_path / "home.db") as durable:
        assert repr(durable).startswith("GroceryReminder.open(")


def test_compare_is_a_tuple_that_shows_as_a_table() -> None:
    r = taught(GroceryReminder(storage=()))
    before_the_holiday(r)
    c = r.compare(["Bread", "apple"])
    assert isinstance(c, ListComparison) and c == ("milk",)
    lines = str(c).splitlines()
    assert lines[0].split(" | ")[0].strip() == "item" and len(lines) == 2 + 3
    assert any(line.startswith("milk") and "add it to your list" in line for line in lines)
    assert "<table" in c._repr_html_() and "Bread" in c._repr_html_()


def test_a_comparison_pickles_and_copies_whole() -> None:
    import copy
    import pickle

    c = ListComparison(("milk",), robot=("milk", "eggs"), user=("eggs",))
    for again in (pickle.loads(pickle.dumps(c)), copy.deepcopy(c), copy.copy(c)):
        assert again == c and (again.robot, again.user) == (c.robot, c.user)
        assert str(again) == str(c)
