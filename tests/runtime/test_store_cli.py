"""``ctxmem status``, ``ctxmem history`` and ``ctxmem learn`` on a database built here."""

from __future__ import annotations

import hashlib
import json
import sqlite3
from pathlib import Path
from typing import Any

import pytest

from ctxmem.cli import main
from ctxmem.cli.store import EVENT_KINDS
from ctxmem.encoding import Detection as D
from ctxmem.exceptions import StoreError
from ctxmem.runtime import HISTORY_FORMAT, KINDS, STATUS_FORMAT, GroceryReminder

HOUSEHOLD = {
    "kitchen": ["milk", "apple", "cereal"],
    "home_office": ["book", "mouse"],
    "storage_space": ["cereal"],
}


def teach(r: GroceryReminder) -> None:
    for _ in range(3):
        for context, items in HOUSEHOLD.items():
            r.teach(context, [D(i) for i in items])


def patrol(r: GroceryReminder) -> None:
    """Four days; milk is seen on day 1 only (events 11 to 22)."""
    for day in range(1, 5):
        r.observe([D("apple"), D("Milk", 0.8)] if day == 1 else [D("apple")], "kitchen", day)
        r.observe([D("book"), D("mouse")], "home_office", day)
        r.end_day(day, look=lambda c: [D("cereal")])


@pytest.fixture(params=["product", "probabilistic"])
def db(request: pytest.FixtureRequest, tmp_path: Path) -> Path:
    path = tmp_path / "robot.db"
    with GroceryReminder.open(path, reasoner=request.param) as r:
        teach(r)
        r.learn_contexts()
        patrol(r)
    return path


def digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_the_kinds_are_the_stores() -> None:
    assert EVENT_KINDS == KINDS


# -- status ---------------------------------------------------------------------------------


def test_status_shows_the_list_and_why(db: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with GroceryReminder.open(db, read_only=True) as r:
        report = r.report
    assert report is not None and "milk" in report.missing
    before = digest(db)
    code, out, err = run(capsys, "status", "--db", str(db))
    assert (code, err) == (0, "")
    assert digest(db) == before
    lines = out.splitlines()
    assert all(len(line) <= 100 for line in lines)
    assert "patrolled: kitchen, home_office · storage: storage_space" in out
    assert "last closed day: 4" in out
    milk = next(line for line in lines if line.startswith("milk "))
    assert "buy" in milk
    assert "day 1 in kitchen" in milk  # last seen (the log, or the reasoner's own record)
    assert "kitchen" in milk.split("|")[-1]  # expected in


def test_status_json_is_the_documented_document(
    db: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    before = digest(db)
    code, out, _ = run(capsys, "status", "--db", str(db), "--json")
    assert code == 0 and digest(db) == before
    doc = json.loads(out)
    assert doc["format"] == STATUS_FORMAT
    assert set(doc) == {
        "format",
        "database",
        "events",
        "reasoner",
        "learned",
        "contexts",
        "last_closed_day",
        "last_day",
        "report_day",
        "missing",
        "to_buy",
        "in_storage",
        "unchecked",
        "items",
    }
    assert doc["learned"] is True
    assert doc["contexts"] == {
        "patrolled": ["kitchen", "home_office"],
        "storage": ["storage_space"],
    }
    assert (doc["last_closed_day"], doc["last_day"], doc["report_day"]) == (4, 4, 4)
    with GroceryReminder.open(db, read_only=True) as r:
        assert r.report is not None
        assert doc["missing"] == doc["to_buy"] == list(r.report.missing)
        assert doc["in_storage"] == list(r.report.in_storage)
        assert doc["unchecked"] == list(r.report.unchecked)
        assert doc["events"] == r.last_seq
    milk = next(i for i in doc["items"] if i["name"] == "milk")
    assert milk["to_do"] == "buy" and milk["in_storage"] is False
    assert milk["last_seen"] == {"day": 1, "context": "kitchen"}
    assert "kitchen" in milk["expected_in"]
    assert (milk["probability"] is None) == (doc["reasoner"] == "product")
    for item in doc["items"]:
        assert (item["to_do"] == "check") == (item["name"] in doc["unchecked"])
        assert (item["last_checked"] is None) or item["to_do"] == "check"
        if item["in_storage"]:
            assert item["spare_in"] == "storage_space" and item["to_do"] == "fetch"


def test_status_of_a_database_not_learned_yet(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "new.db"
    with GroceryReminder.open(path) as r:
        teach(r)
    code, out, _ = run(capsys, "status", "--db", str(path), "--json")
    doc = json.loads(out)
    assert code == 0 and doc["learned"] is False and doc["items"] == []
    assert doc["report_day"] is None and doc["last_closed_day"] is None
    code, out, _ = run(capsys, "status", "--db", str(path))
    assert code == 0 and "not learned" in out and "list: empty" in out


# -- history --------------------------------------------------------------------------------


def test_history_lists_every_event_day_by_day(db: Path, capsys: pytest.CaptureFixture[str]) -> None:
    before = digest(db)
    code, out, err = run(capsys, "history", "--db", str(db))
    assert (code, err) == (0, "") and digest(db) == before
    lines = out.splitlines()
    assert all(len(line) <= 100 for line in lines)
    assert lines.index("day 1") < lines.index("day 2")
    assert lines.index("day 3") < lines.index("day 4") and "(no day)" in lines
    assert "  #1 teach kitchen: milk, apple, cereal" in lines
    assert "  #10 learn" in lines
    assert "  #11 observe kitchen: apple, Milk (0.80)" in lines
    assert "  #13 end_day: no report" in lines
    assert (
        "  #22 end_day: report · to buy milk · in storage cereal · looked into storage_space"
        in (lines)
    )


def test_history_json_filters_by_kind_and_day(db: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(
        capsys, "history", "--db", str(db), "--kind", "observe", "--day", "2", "--json"
    )
    doc = json.loads(out)
    assert code == 0 and doc["format"] == HISTORY_FORMAT
    assert [(e["kind"], e["day"], e["payload"]["context"]) for e in doc["events"]] == [
        ("observe", 2, "kitchen"),
        ("observe", 2, "home_office"),
    ]
    assert set(doc["events"][0]) == {"seq", "kind", "day", "time", "payload"}


@pytest.mark.parametrize("spelling", ["milk", " MILK ", "Milk"])
def test_history_of_an_item(db: Path, capsys: pytest.CaptureFixture[str], spelling: str) -> None:
    before = digest(db)
    code, out, _ = run(capsys, "history", "--db", str(db), "--item", spelling, "--json")
    assert code == 0 and digest(db) == before
    doc = json.loads(out)
    assert doc["item"] == "milk"
    got = [(e["seq"], e["kind"], e.get("saw_item")) for e in doc["events"]]
    with GroceryReminder.open(db, read_only=True) as r:
        naming = [
            (e.seq, "end_day", None)
            for e in r.history(kind="end_day")
            if e.payload["report"] and "milk" in e.payload["report"]["missing"]
        ]
    assert 22 in [seq for seq, _, _ in naming]
    # The kitchen views (milk is expected there), seen or not, and the reports naming it;
    # never the office's views.
    views = [(11, "observe", True)] + [(s, "observe", False) for s in (14, 17, 20)]
    assert got == sorted(views + naming)
    code, out, _ = run(capsys, "history", "--db", str(db), "--item", spelling)
    assert code == 0
    assert "[saw milk]" in out and "[did not see milk]" in out and "home_office" not in out


def test_history_of_an_unknown_item_names_close_ones(
    db: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, err = run(capsys, "history", "--db", str(db), "--item", "mlik")
    assert code == 2 and out == ""
    assert len(err.splitlines()) == 1 and "'milk'" in err and "'mlik'" in err
    code, _, err = run(capsys, "history", "--db", str(db), "--item", "zzzzzz")
    assert code == 2 and "does not know" in err and len(err.splitlines()) == 1


# -- learn ----------------------------------------------------------------------------------


def test_learn_records_the_learning(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "taught.db"
    with GroceryReminder.open(path) as r:
        teach(r)
    code, out, err = run(capsys, "learn", "--db", str(path))
    assert (code, err) == (0, "")
    assert out.startswith("learned 3 contexts,")
    assert "kitchen (patrolled): 3 views" in out and "storage_space (storage)" in out
    with GroceryReminder.open(path, read_only=True) as r:
        assert r.ltcm.is_learned()
        assert r.history()[-1].kind == "learn"
    with GroceryReminder.open(path) as r:
        r.observe([D("apple")], "kitchen", 1)  # learned, as recorded


def test_learn_with_nothing_taught_writes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "empty.db"
    GroceryReminder.open(path).close()
    before = digest(path)
    code, out, err = run(capsys, "learn", "--db", str(path))
    assert code == 2 and out == "" and len(err.splitlines()) == 1
    assert digest(path) == before
    with GroceryReminder.open(path, read_only=True) as r:
        assert r.history() == ()


# -- bad input ------------------------------------------------------------------------------


def _foreign(tmp_path: Path) -> Path:
    path = tmp_path / "other.db"
    conn = sqlite3.connect(path)
    conn.execute("CREATE TABLE t (x)")
    conn.commit()
    conn.close()
    return path


def _text(tmp_path: Path) -> Path:
    path = tmp_path / "notes.db"
    path.write_text("not a database at all, just a long enough line of text\n" * 4)
    return path


def _empty(tmp_path: Path) -> Path:
    path = tmp_path / "empty.db"
    path.touch()
    return path


@pytest.mark.parametrize("command", ["status", "history", "learn"])
@pytest.mark.parametrize("make", [_foreign, _text, _empty])
def test_a_file_that_is_no_ctxmem_database_is_refused_unchanged(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], command: str, make: Any
) -> None:
    path = make(tmp_path)
    before = digest(path)
    code, out, err = run(capsys, command, "--db", str(path))
    assert code == 2 and out == "" and len(err.splitlines()) == 1
    assert err.startswith(f"ctxmem {command}: error:")
    assert digest(path) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == [path.name]


@pytest.mark.parametrize("command", ["status", "history", "learn"])
def test_a_missing_file_is_refused_and_not_created(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], command: str
) -> None:
    path = tmp_path / "absent.db"
    code, out, err = run(capsys, command, "--db", str(path))
    assert code == 2 and out == "" and "does not exist" in err and len(err.splitlines()) == 1
    assert not path.exists() and list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    "argv",
    [
        ["history", "--item", ""],
        ["history", "--item", "   "],
        ["history", "--kind", "patrol"],
        ["history", "--day", "-1"],
        ["status", "--db", ""],
    ],
)
def test_bad_options_are_one_line(
    db: Path, capsys: pytest.CaptureFixture[str], argv: list[str]
) -> None:
    before = digest(db)
    if "--db" not in argv:
        argv = [argv[0], "--db", str(db), *argv[1:]]
    code, out, err = run(capsys, *argv)
    assert code == 2 and out == ""
    assert len(err.splitlines()) == 1 and "must be" in err
    assert digest(db) == before


def test_a_read_only_reminder_records_nothing(db: Path) -> None:
    before = digest(db)
    with GroceryReminder.open(db, read_only=True) as r:
        n = r.last_seq
        with pytest.raises(StoreError, match="read-only"):
            r.observe([D("apple")], "kitchen", 3)
        with pytest.raises(StoreError, match="read-only"):
            r.reset()
        assert r.last_seq == n and r.report is not None
    assert digest(db) == before


def test_a_closed_pipe_is_quiet(
    db: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    class Closed:
        def write(self, text: str) -> int:
            raise BrokenPipeError

        def flush(self) -> None:
            raise BrokenPipeError

    monkeypatch.setattr("sys.stdout", Closed())
    code = main(["history", "--db", str(db)])
    monkeypatch.undo()
    assert code == 141
    assert capsys.readouterr().err == ""


@pytest.mark.parametrize(
    ("teach", "says"),
    [
        ([], "holds no taught place"),
        ([("storage_space", ["milk"])], "holds only storage places (storage_space)"),
    ],
)
def test_learn_with_nothing_to_learn_says_what_to_teach(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    teach: list[tuple[str, list[str]]],
    says: str,
) -> None:
    db = tmp_path / "home.db"
    with GroceryReminder.open(db) as r:
        for place, items in teach:
            r.teach(place, [D(i) for i in items])
        n = len(r.history())
    assert main(["learn", "--db", str(db)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and says in err[0] and "ctxmem teach --db" in err[0], err
    assert "GroceryReminder" not in err[0]
    with GroceryReminder.open(db, read_only=True) as r:
        assert len(r.history()) == n
