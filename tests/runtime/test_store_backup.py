"""``ctxmem backup`` and ``GroceryReminder.backup``: whole copies, even of a database in use."""

from __future__ import annotations

import errno
import hashlib
import re
import shutil
from collections.abc import Callable
from pathlib import Path

import pytest

from ctxmem.cli import main
from ctxmem.encoding import Detection as D
from ctxmem.exceptions import DiskFullError, StoreError, ValidationError
from ctxmem.runtime import GroceryReminder, backup, backup_database, check_database
from runtime._workers import HOUSEHOLD

WORKER = Path(__file__).with_name("_workers.py")


def names(folder: Path) -> set[str]:
    return {p.name for p in folder.iterdir()}


def digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def teach(r: GroceryReminder) -> None:
    for _ in range(3):
        for context, items in HOUSEHOLD.items():
            r.teach(context, [D(i) for i in items])
    r.learn_contexts()


@pytest.fixture
def db(tmp_path: Path) -> Path:
    """A taught and learned household with a day of patrol, closed."""
    path = tmp_path / "robot.db"
    with GroceryReminder.open(path, reasoner="product") as r:
        teach(r)
        r.observe([D("apple")], "kitchen", 1)
        r.end_day(1, look=lambda c: [D("cereal")])
    return path


def test_a_backup_of_a_database_in_use_holds_every_committed_event(
    db: Path, holder: Callable[[int], int], capsys: pytest.CaptureFixture[str]
) -> None:
    seq = holder(30)  # 30 views committed, most of them still in robot.db-wal
    plain, copy = db.with_name("plain.db"), db.with_name("copy.db")
    shutil.copy(db, plain)
    assert main(["backup", "--db", str(db), str(copy)]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"backed up {db} to {copy}: {seq} events (last day 2)")
    assert check_database(copy).events == seq
    assert names(db.parent) >= {"copy.db"} and "copy.db-wal" not in names(db.parent)
    with GroceryReminder.open(copy, read_only=True) as again:
        assert again.last_seq == seq
    with pytest.raises(StoreError, match="plain.db-wal is not beside it"):
        check_database(plain)  # what a plain copy would have given


def test_an_existing_copy_is_kept_unless_forced(
    db: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    copy = db.with_name("copy.db")
    copy.write_text("my notes\n")
    assert main(["backup", "--db", str(db), str(copy)]) == 2
    err = capsys.readouterr().err
    assert "'COPY' argument" in err and "'--force'" in err and len(err.splitlines()) == 1
    assert copy.read_text() == "my notes\n"
    with pytest.raises(StoreError, match="exists already"):
        backup_database(db, copy)
    assert main(["backup", "--db", str(db), str(copy), "--force"]) == 0
    assert check_database(copy).events == check_database(db).events
    assert names(db.parent) == {"robot.db", "copy.db"}  # no temporary file is left


@pytest.mark.parametrize(
    ("copy", "message"),
    [
        ("robot.db", "another file than '--db'"),
        (".", "must be a file path"),
        ("nowhere/copy.db", "the folder .*nowhere does not exist"),
    ],
)
def test_a_copy_that_cannot_be_written_is_refused(
    db: Path, copy: str, message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    before = digest(db)
    assert main(["backup", "--db", str(db), str(db.parent / copy)]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1
    assert re.search(message, err)
    assert digest(db) == before and names(db.parent) == {"robot.db"}


def test_a_copy_in_use_is_never_replaced(db: Path, holder: Callable[[int], int]) -> None:
    holder(2)  # robot.db is open in another process: restoring onto it is refused
    elsewhere = db.with_name("elsewhere.db")
    backup_database(db, elsewhere)
    before = check_database(elsewhere).events
    with pytest.raises(StoreError, match="robot.db-wal is beside it"):
        backup_database(elsewhere, db, overwrite=True)
    with pytest.raises(ValidationError, match="'copy' parameter of backup_database"):
        backup_database(db, ":memory:")
    assert check_database(elsewhere).events == before


def test_restoring_a_backup_gives_the_reminder_it_held(db: Path) -> None:
    saved = db.with_name("saved.db")
    with GroceryReminder.open(db) as r:
        done = r.backup(saved)
        report = r.report
        r.observe([D("milk")], "kitchen", 2)
        r.end_day(2, look=lambda c: [])
    assert done.events == check_database(saved).events < check_database(db).events
    assert main(["backup", "--db", str(saved), str(db), "--force"]) == 0  # the restore
    with GroceryReminder.open(db) as restored:
        assert restored.last_seq == done.events
        assert restored.report == report


def test_an_in_memory_reminder_can_be_saved_to_a_file(tmp_path: Path) -> None:
    with GroceryReminder.open(":memory:", reasoner="product") as r:
        teach(r)
        done = r.backup(tmp_path / "saved.db")
    assert (done.database, done.events, done.last_day) == (":memory:", 10, None)
    assert done.size == (tmp_path / "saved.db").stat().st_size
    with GroceryReminder.open(tmp_path / "saved.db") as again:
        assert again.ltcm.is_learned()
    with pytest.raises(StoreError, match="keeps no database"):
        GroceryReminder().backup(tmp_path / "other.db")


def test_a_full_disk_during_a_backup_is_reported_and_leaves_nothing(
    db: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def no_space(*args: object) -> None:
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(backup.os, "link", no_space)
    with pytest.raises(DiskFullError, match="copy.db: the copy was not made: the disk is full"):
        backup_database(db, db.with_name("copy.db"))
    assert names(db.parent) == {"robot.db"}
