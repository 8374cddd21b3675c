"""The database's files: whole when closed, no side files from readers, copies without their
write-ahead log noticed, truncated files and full disks reported as what they are."""

from __future__ import annotations

import errno
import shutil
import sqlite3
from collections.abc import Callable
from pathlib import Path

import pytest

from ctxmem.cli import main
from ctxmem.encoding import Detection as D
from ctxmem.exceptions import DiskFullError, StoreError
from ctxmem.runtime import GroceryReminder, check_database, log
from runtime._workers import HOUSEHOLD

WORKER = Path(__file__).with_name("_workers.py")


def names(folder: Path) -> set[str]:
    return {p.name for p in folder.iterdir()}


@pytest.fixture
def db(tmp_path: Path) -> Path:
    """A taught and learned household with two days of patrol, closed."""
    path = tmp_path / "robot.db"
    with GroceryReminder.open(path, reasoner="product") as r:
        for _ in range(3):
            for context, items in HOUSEHOLD.items():
                r.teach(context, [D(i) for i in items])
        r.learn_contexts()
        for day in (1, 2):
            r.observe([D("apple")], "kitchen", day)
            r.end_day(day, look=lambda c: [D("cereal")])
    return path


def events_in(path: Path) -> int:
    """The events the file ``path`` holds by itself (read as immutable: no side file is made)."""
    conn = sqlite3.connect(f"{path.resolve().as_uri()}?immutable=1", uri=True)
    try:
        return int(conn.execute("SELECT count(*) FROM events").fetchone()[0])
    finally:
        conn.close()


def as_left_by_an_older_ctxmem(path: Path) -> None:
    """What a ctxmem that did not fold its write-ahead log left: the header in WAL mode, no
    ``-wal`` beside it, and no note that the file is left whole."""
    conn = sqlite3.connect(path, isolation_level=None)
    conn.execute("DELETE FROM meta WHERE key = ?", (log.WHOLE_WHEN_CLOSED[0],))
    assert conn.execute("PRAGMA journal_mode = WAL").fetchone()[0] == "wal"
    conn.close()
    assert names(path.parent) == {path.name}


# -- a database nobody has open is one whole file ---------------------------------------------


def test_a_database_is_in_wal_mode_while_written_and_one_whole_file_when_closed(
    db: Path,
) -> None:
    r = GroceryReminder.open(db)
    r.observe([D("milk")], "kitchen", 3)  # committed into the file, which then enters WAL mode
    r.observe([D("milk")], "kitchen", 3)
    assert {f"{db.name}-wal", f"{db.name}-shm"} <= names(db.parent)
    r.close()
    assert names(db.parent) == {db.name}
    conn = sqlite3.connect(db)
    assert conn.execute("PRAGMA journal_mode").fetchone()[0] == "delete"
    conn.close()
    copy = db.with_name("copy.db")
    shutil.copyfile(db, copy)  # a plain copy of a closed database is whole
    assert check_database(copy).events == check_database(db).events


def read_status(path: Path) -> None:
    assert main(["status", "--db", str(path)]) == 0


def read_history(path: Path) -> None:
    assert main(["history", "--db", str(path), "--item", "milk"]) == 0


def read_check(path: Path) -> None:
    assert main(["check", "--db", str(path)]) == 0


def read_only_reminder(path: Path) -> None:
    with GroceryReminder.open(path, read_only=True) as r:  # what the GUI's reads use
        assert r.history()


def read_gui_page(path: Path) -> None:
    from ctxmem.gui.database import DatabaseBackend

    with DatabaseBackend(path) as gui:  # what the GUI's page reads
        assert gui.status()["database"] == str(path)


READERS = {
    "status": read_status,
    "history": read_history,
    "check": read_check,
    "read-only reminder": read_only_reminder,
    "GUI": read_gui_page,
}


@pytest.mark.parametrize("older", [False, True], ids=["closed", "left in WAL mode"])
@pytest.mark.parametrize("reader", list(READERS))
def test_readers_leave_no_side_files_beside_a_database_that_had_none(
    db: Path, reader: str, older: bool, capsys: pytest.CaptureFixture[str]
) -> None:
    if older:
        as_left_by_an_older_ctxmem(db)
    READERS[reader](db)
    assert names(db.parent) == {db.name}


def test_a_reader_while_the_robot_writes_leaves_the_files_to_the_writer(
    db: Path, holder: Callable[[int], int]
) -> None:
    seq = holder(5)
    with GroceryReminder.open(db, read_only=True) as r:
        assert r.last_seq == seq
    assert f"{db.name}-wal" in names(db.parent)  # the writer still has it open


# -- a copy without its write-ahead log ------------------------------------------------------


def test_check_refuses_a_copy_made_without_the_wal_of_a_database_in_use(
    db: Path, holder: Callable[[int], int], capsys: pytest.CaptureFixture[str]
) -> None:
    before = check_database(db).events
    seq = holder(30)
    assert seq == before + 30
    copy = db.with_name("copy.db")
    shutil.copy(db, copy)  # the main file only: the 30 views are in robot.db-wal
    assert events_in(copy) < seq
    assert main(["check", "--db", str(copy)]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1
    assert "copy.db-wal is not beside it" in err and "ctxmem backup" in err
    assert "copy.db-wal" not in names(db.parent)  # check made no -wal for the copy


def test_check_warns_when_the_file_cannot_tell_a_copy_from_an_older_close(
    db: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    as_left_by_an_older_ctxmem(db)
    assert main(["check", "--db", str(db)]) == 0
    out, err = capsys.readouterr()
    assert out.startswith("OK ")
    assert "warning:" in err and "cannot tell which" in err
    assert check_database(db).warnings
    GroceryReminder.open(db).close()  # opened for writing by this ctxmem: folded, and noted
    assert check_database(db).warnings == ()


# -- a truncated file ------------------------------------------------------------------------


COMMANDS = [["check"], ["status"], ["history"], ["learn"], ["backup", "copy.db"]]


@pytest.mark.parametrize("command", COMMANDS, ids=lambda c: c[0])
def test_a_truncated_database_is_reported_as_cut_short_with_what_to_do(
    db: Path,
    command: list[str],
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.chdir(db.parent)  # where the backup's copy.db would go
    data = db.read_bytes()
    db.write_bytes(data[: len(data) // 2])
    assert main([*command, "--db", str(db)]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1
    assert "cut short" in err and f"{len(data) // 2:,} of the {len(data):,} bytes" in err
    assert "restore it from a backup" in err and "ctxmem backup" in err
    assert "run 'ctxmem check" not in err
    assert names(db.parent) == {db.name}


def test_a_damaged_database_says_to_restore_it_not_to_check_it(db: Path) -> None:
    data = bytearray(db.read_bytes())
    data[4096 + 8 : 4096 + 400] = bytes(392)  # page 2: the log's root
    db.write_bytes(bytes(data))
    for open_it in (check_database, GroceryReminder.open):
        with pytest.raises(StoreError, match="is corrupt") as info:
            open_it(db)
        assert "restore it from a backup" in str(info.value)
        assert "run 'ctxmem check" not in str(info.value)


# -- a full disk -----------------------------------------------------------------------------


def fill_up(r: GroceryReminder) -> None:
    """Make the reminder's connection see a full disk: SQLite's page limit gives the same
    SQLITE_FULL as a disk without room (a fault injected below the public API)."""
    conn = r._journal.log._conn  # type: ignore[union-attr]
    pages = conn.execute("PRAGMA page_count").fetchone()[0]
    conn.execute(f"PRAGMA max_page_count = {pages}")


def test_a_full_disk_is_reported_as_a_full_disk_and_loses_nothing(db: Path) -> None:
    with GroceryReminder.open(db) as r:
        seq, report = r.last_seq, r.report
        fill_up(r)
        with pytest.raises(DiskFullError, match="the observe was not saved: the disk is full"):
            for _ in range(50):  # the page left free takes a few views
                r.observe([D(i) for i in HOUSEHOLD["kitchen"]] * 20, "kitchen", 3)
        saved = r.last_seq
        assert saved >= seq and r.report == report
        with pytest.raises(DiskFullError, match="'clock' was not saved: the disk is full") as info:
            r.record_setting("clock", {"zone": "UTC" * 2000})
        assert "rollback" not in str(info.value) and "corrupt" not in str(info.value)
    with GroceryReminder.open(db) as again:
        assert again.last_seq == saved
    assert check_database(db).events == saved


def test_a_full_disk_when_creating_a_database_is_reported_as_a_full_disk(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def no_space(*args: object, **kwargs: object) -> None:
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(log.tempfile, "mkstemp", no_space)
    with pytest.raises(DiskFullError, match="new.db: it cannot be created: the disk is full"):
        GroceryReminder.open(tmp_path / "new.db")
    assert names(tmp_path) == set()
