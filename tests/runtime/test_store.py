"""The durable reminder: what it records, how it reopens, and every way it refuses."""

from __future__ import annotations

import hashlib
import inspect
import pickle
import sqlite3
from collections.abc import Iterator
from datetime import UTC
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from ctxmem.cli import main
from ctxmem.encoding import Detection as D
from ctxmem.exceptions import (
    NotFittedError,
    StoreError,
    UnknownContextError,
    ValidationError,
)
from ctxmem.reasoning import ProductReasoner
from ctxmem.runtime import (
    APPLICATION_ID,
    KINDS,
    SCHEMA_VERSION,
    GroceryReminder,
    check_database,
    journal,
    log,
)
from runtime._workers import HOUSEHOLD, apply, fingerprint, script

LOOK = {"storage_space": [D("cereal")]}


def look(context: str) -> list[D]:
    return LOOK.get(context, [])


def taught(r: GroceryReminder) -> GroceryReminder:
    for _ in range(3):
        for context, items in HOUSEHOLD.items():
            r.teach(context, [D(i) for i in items])
    r.learn_contexts()
    return r


def two_days(r: GroceryReminder) -> Any:
    r.observe([D("apple"), D("bread", 0.7)], "kitchen", 1)
    r.observe([D("book"), D("mouse"), D("pen")], "home_office", 1)
    r.end_day(1, look=look)
    r.observe([D("apple")], "kitchen", 2)
    return r.end_day(2, look=look)


def digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture
def db(tmp_path: Path) -> Path:
    return tmp_path / "robot.db"


@pytest.fixture
def memory_reminder() -> Iterator[GroceryReminder]:
    r = GroceryReminder.open(":memory:")
    yield r
    r.close()


# -- what is recorded ----------------------------------------------------------------------


def test_every_call_is_an_event_and_reopening_gives_the_same_reminder(db: Path) -> None:
    with GroceryReminder.open(db, reasoner="probabilistic") as r:
        report = two_days(taught(r))
        assert report is not None and report.missing
        assert r.compare(["bread"]) == tuple(i for i in report.missing if i != "bread")
        r.reset()
        before = fingerprint(r)
        kinds = [e.kind for e in r.history()]
    assert kinds == ["teach"] * 9 + ["learn"] + ["observe", "observe", "end_day"] + [
        "observe",
        "end_day",
        "user_list",
        "reset",
    ]
    with GroceryReminder.open(db) as again:
        assert fingerprint(again) == before
        assert again.report is None  # reset
        assert again.grocery_list.history[-1].to_dict() == report.to_dict()


def test_history_holds_kinds_days_utc_times_and_payloads(db: Path) -> None:
    with GroceryReminder.open(db) as r:
        taught(r)
        r.observe([D("apple", 0.75, (1.0, 2.0, 30.0, 40.0))], "kitchen", 1)
        r.end_day(1)
        report = r.end_day(2, look=look)
        r.compare(["Milk"])
        r.reset()
        events = r.history()
    assert [e.seq for e in events] == list(range(1, len(events) + 1))
    assert [e.kind for e in events[-6:]] == [
        "learn",
        "observe",
        "end_day",
        "end_day",
        "user_list",
        "reset",
    ]
    assert {e.kind for e in events} <= set(KINDS)
    assert all(
        e.time.tzinfo is not None and e.time.utcoffset() == UTC.utcoffset(None) for e in events
    )
    teach = events[0]
    assert teach.day is None and teach.payload["context"] == "kitchen"
    observe = events[-5]
    assert observe.day == 1
    assert observe.payload == {
        "context": "kitchen",
        "detections": [{"label": "apple", "confidence": 0.75, "box": [1.0, 2.0, 30.0, 40.0]}],
    }
    quiet, reported = events[-4], events[-3]
    assert quiet.payload == {"looks": None, "report": None}
    assert reported.day == 2
    assert report is not None
    assert reported.payload["report"] == report.to_dict()
    # what the robot saw in storage is recorded, so replay never asks the robot again
    assert reported.payload["looks"] == {
        "storage_space": [{"label": "cereal", "confidence": 1.0, "box": None}]
    }
    to_buy = [i for i in report.missing if i.casefold() != "milk"]
    assert events[-2].payload == {"user_list": ["Milk"], "result": to_buy}
    assert events[-1].payload == {}


def test_history_filters_by_kind_and_day(memory_reminder: GroceryReminder) -> None:
    r = memory_reminder
    two_days(taught(r))
    assert [e.kind for e in r.history(kind="end_day")] == ["end_day", "end_day"]
    assert {e.kind for e in r.history(kind=["observe", "learn"])} == {"observe", "learn"}
    assert [e.kind for e in r.history(day=1)] == ["observe", "observe", "end_day"]
    assert [e.day for e in r.history(kind="observe", day=2)] == [2]
    with pytest.raises(ValidationError, match="'kind' parameter of GroceryReminder.history"):
        r.history(kind="nap")
    with pytest.raises(ValidationError, match="'day' parameter"):
        r.history(day="1")  # type: ignore[arg-type]


def test_generators_numpy_days_and_float32_confidences_are_recorded_as_given(db: Path) -> None:
    with GroceryReminder.open(db, encoding="confidence") as r:
        taught(r)
        r.observe((d for d in [D("apple", np.float32(0.6))]), "kitchen", np.int64(1))  # type: ignore[arg-type]
        r.end_day(np.int64(1))  # type: ignore[arg-type]
        r.observe([D("apple", 0.9)], "kitchen", 2)
        report = r.end_day(2)
        event = r.history(kind="observe")[0]
        assert event.day == 1 and event.payload["detections"][0]["confidence"] == pytest.approx(0.6)
    with GroceryReminder.open(db) as again:
        assert again.report == report


def test_grocery_reminder_open_gives_a_durable_reminder(db: Path) -> None:
    with GroceryReminder.open(db, stcm_days=3) as r:
        assert isinstance(r, GroceryReminder) and r.durable
        assert r.params["stcm_days"] == 3 and r.path == str(db)
        taught(r)
    with GroceryReminder.open(db) as again:
        assert again.stcm.days == 3 and again.last_seq == 10


def test_memory_database_works_and_keeps_nothing() -> None:
    with GroceryReminder.open(":memory:") as r:
        assert two_days(taught(r)) is not None
        assert len(r.history()) == 15
    with GroceryReminder.open(":memory:") as fresh:
        assert fresh.history() == ()


# -- parameters ----------------------------------------------------------------------------


def test_reopening_without_parameters_uses_the_stored_ones(db: Path) -> None:
    GroceryReminder.open(
        db, stcm_days=3, reasoner="probabilistic", storage=["storage_space"]
    ).close()
    with GroceryReminder.open(db) as r:
        assert r.params["stcm_days"] == 3
        assert r.params["reasoner"] == "probabilistic"
        assert r.reasoner.name == "probabilistic"
        assert r.params["storage"] == ("storage_space",)
    # the same values, however spelled, are accepted
    GroceryReminder.open(db, stcm_days=3, storage=("storage_space",)).close()


def test_reopening_with_another_parameter_names_it_and_both_values(db: Path) -> None:
    GroceryReminder.open(db, stcm_days=3).close()
    before = digest(db)
    with pytest.raises(
        StoreError, match=r"created with stcm_days=3; it was opened with stcm_days=2"
    ):
        GroceryReminder.open(db, stcm_days=2)
    with pytest.raises(StoreError, match="reasoner='probabilistic'.*reasoner='product'"):
        GroceryReminder.open(db, reasoner="product")
    assert digest(db) == before


def test_a_database_keeps_the_reasoner_it_was_made_with(db: Path) -> None:
    """The default is the probabilistic reasoner; a database made with the paper's rule
    keeps it when reopened without parameters, as one made before the default changed."""
    with GroceryReminder.open(db) as r:
        assert r.params["reasoner"] == "probabilistic"
        assert r.reasoner.name == "probabilistic"
    other = db.with_name("paper.db")
    GroceryReminder.open(other, reasoner="product").close()
    with GroceryReminder.open(other) as r:
        assert r.params["reasoner"] == "product"
        assert r.reasoner.name == "product"


def test_a_reasoner_object_cannot_be_stored(db: Path) -> None:
    with pytest.raises(ValidationError, match="registered reasoner name.*cannot be stored"):
        GroceryReminder.open(db, reasoner=ProductReasoner())
    assert not db.exists()


def test_bad_parameters_create_no_file(db: Path) -> None:
    with pytest.raises(ValidationError, match="'stcm_days'"):
        GroceryReminder.open(db, stcm_days=0)
    with pytest.raises(ValidationError, match="parameters of GroceryReminder.*'colour'"):
        GroceryReminder.open(db, colour="red")
    with pytest.raises(ValidationError, match="'busy_timeout'"):
        GroceryReminder.open(db, busy_timeout=-1)
    with pytest.raises(ValidationError, match="'path' parameter"):
        GroceryReminder.open(42)  # type: ignore[arg-type]
    assert list(db.parent.iterdir()) == []


# -- a call that raised --------------------------------------------------------------------


def test_a_call_that_raises_commits_nothing_and_changes_nothing(db: Path) -> None:
    with GroceryReminder.open(db) as r:
        with pytest.raises(NotFittedError):
            r.observe([D("apple")], "kitchen", 1)
        taught(r)
        r.observe([D("apple")], "kitchen", 1)
        n, state = len(r.history()), fingerprint(r)
        with pytest.raises(UnknownContextError):
            r.observe([D("apple")], "garage", 1)
        with pytest.raises(ValidationError):
            r.teach("", [D("apple")])
        with pytest.raises(ValidationError):
            r.observe("apple", "kitchen", 1)  # type: ignore[arg-type]
        with pytest.raises(ValidationError):
            r.compare("milk")
        assert len(r.history()) == n and fingerprint(r) == state


def test_a_robot_failing_in_storage_commits_nothing_and_the_day_can_be_retried(db: Path) -> None:
    def broken(context: str) -> list[D]:
        raise RuntimeError("the arm is stuck")

    with GroceryReminder.open(db) as r:
        taught(r)
        r.observe([D("apple")], "kitchen", 1)
        r.end_day(1)
        n, state = len(r.history()), fingerprint(r)
        with pytest.raises(RuntimeError, match="arm is stuck"):
            r.end_day(2, look=broken)
        assert len(r.history()) == n and fingerprint(r) == state
        report = r.end_day(2, look=look)
    with GroceryReminder.open(db) as again:
        assert again.report == report
        assert again.report is not None and again.report.in_storage == ("cereal",)


def test_observers_survive_a_failed_call_and_are_not_recorded(db: Path) -> None:
    seen: list[str] = []
    with GroceryReminder.open(db) as r:
        taught(r)
        r.add_observer(lambda obs: seen.append(obs.context))
        r.observe([D("apple")], "kitchen", 1)
        with pytest.raises(UnknownContextError):
            r.observe([D("apple")], "garage", 1)
        r.observe([D("book")], "home_office", 1)
        callback = r._observers[0]
        r.remove_observer(callback)
        r.observe([D("book")], "home_office", 1)
    assert seen == ["kitchen", "home_office"]


def test_a_failed_commit_is_a_store_error_and_changes_nothing(
    db: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    with GroceryReminder.open(db) as r:
        taught(r)
        n, state = len(r.history()), fingerprint(r)

        def no_json(value: Any) -> str:
            raise TypeError("the disk said no")

        monkeypatch.setattr(journal, "dumps", no_json)
        with pytest.raises(StoreError, match="observe cannot be recorded"):
            r.observe([D("apple")], "kitchen", 1)
        monkeypatch.undo()
        assert len(r.history()) == n and fingerprint(r) == state


def test_every_public_method_of_the_reminder_is_recorded_or_reads_only() -> None:
    """A method added to GroceryReminder must be recorded here or declared a read."""
    reads = {"add_observer", "remove_observer", "open", "place_name", "taught_views"}
    database = {
        "refresh",
        "history",
        "setting",
        "record_setting",
        "integrity_check",
        "backup",
        "close",
    }
    recorded = {
        "teach",
        "learn_contexts",
        "observe",
        "end_day",
        "reset",
        "compare",
        "rename_context",
        "drop_view",
        "forget_context",
    }
    public = {
        name
        for name, member in inspect.getmembers(GroceryReminder)
        if not name.startswith("_") and callable(member)
    }
    assert public - reads - database == recorded
    kinds = {"learn_contexts": "learn", "compare": "user_list"}
    with GroceryReminder.open(":memory:", storage=()) as r:
        calls = {
            "teach": lambda: r.teach("kitchen", [D("milk")]),
            "learn_contexts": r.learn_contexts,
            "observe": lambda: r.observe([D("milk")], "kitchen", 1),
            "end_day": lambda: r.end_day(1),
            "compare": lambda: r.compare(["milk"]),
            "reset": r.reset,
            "rename_context": lambda: r.rename_context("kitchen", "galley"),
            "drop_view": lambda: r.drop_view("office", 0),
            "forget_context": lambda: r.forget_context("office"),
        }
        for _ in range(2):
            r.teach("office", [D("book")])
        for name in calls:
            calls[name]()
            assert r.history()[-1].kind == kinds.get(name, name), name


# -- closing -------------------------------------------------------------------------------


def test_use_after_close_is_a_clear_error(db: Path) -> None:
    r = taught(GroceryReminder.open(db))
    assert r.durable
    r.close()
    r.close()  # twice is fine
    for call in (
        lambda: r.observe([D("apple")], "kitchen", 1),
        lambda: r.history(),
        lambda: r.refresh(),
        lambda: r.integrity_check(),
        lambda: r.reset(),
    ):
        with pytest.raises(StoreError, match="was closed"):
            call()
    assert r.report is None  # what it holds can still be read
    assert "closed" in repr(r)


def test_the_context_manager_closes(db: Path) -> None:
    with GroceryReminder.open(db) as r:
        pass
    with pytest.raises(StoreError, match="was closed"):
        r.history()


# -- two reminders on one file -------------------------------------------------------------


def test_two_reminders_on_one_file_see_each_others_calls(db: Path) -> None:
    a = taught(GroceryReminder.open(db))
    b = GroceryReminder.open(db)
    try:
        a.observe([D("apple")], "kitchen", 1)
        b.observe([D("book")], "home_office", 1)  # b first applies a's view
        assert len(a.stcm.observations) == 1  # a has not looked yet
        assert a.refresh() == 1 and fingerprint(a) == fingerprint(b)
        report = a.end_day(2)
        assert b.report == report  # reading the report applies a's end of day
    finally:
        a.close()
        b.close()


# -- refusing files ------------------------------------------------------------------------


def tamper(path: Path, sql: str, params: tuple[Any, ...] = ()) -> None:
    """Change the database at ``path`` behind ctxmem's back: one statement, committed."""
    conn = sqlite3.connect(path)
    conn.execute(sql, params)
    conn.commit()
    conn.close()


def sqlite_file(path: Path, app_id: int = 0, user_version: int = 0) -> Path:
    conn = sqlite3.connect(path)
    conn.execute(f"PRAGMA application_id = {app_id}")
    conn.execute(f"PRAGMA user_version = {user_version}")
    conn.execute("CREATE TABLE songs (title TEXT)")
    conn.execute("INSERT INTO songs VALUES ('la')")
    conn.commit()
    conn.close()
    return path


def ctxmem_file(path: Path) -> Path:
    with GroceryReminder.open(path) as r:
        two_days(taught(r))
    return path


def text_file(path: Path) -> Path:
    path.write_text("milk, eggs\n" * 50, encoding="utf-8")
    return path


def short_file(path: Path) -> Path:
    path.write_bytes(b"SQLite format 3\x00" + b"\x00" * 20)
    return path


def newer_file(path: Path) -> Path:
    tamper(ctxmem_file(path), f"PRAGMA user_version = {SCHEMA_VERSION + 1}")
    return path


def truncated_file(path: Path) -> Path:
    data = ctxmem_file(path).read_bytes()
    path.write_bytes(data[: len(data) // 2])
    return path


def corrupt_file(path: Path) -> Path:
    data = bytearray(ctxmem_file(path).read_bytes())
    data[4096 + 8 : 4096 + 400] = np.random.default_rng(0).bytes(392)  # page 2: the log's root
    path.write_bytes(bytes(data))
    return path


FOREIGN: dict[str, tuple[Any, str]] = {
    "text": (text_file, "not an SQLite file"),
    "short": (short_file, "not an SQLite file"),
    "other program": (sqlite_file, "application_id is 0x0"),
    "other id": (lambda path: sqlite_file(path, 7), "application_id is 0x7"),
    "newer": (newer_file, f"newer ctxmem \\(schema version {SCHEMA_VERSION + 1}"),
    "truncated": (truncated_file, "corrupt"),
    "corrupt": (corrupt_file, "corrupt"),
}


@pytest.mark.parametrize("case", list(FOREIGN))
def test_a_file_that_is_not_a_sound_ctxmem_database_is_refused_and_never_modified(
    tmp_path: Path, case: str
) -> None:
    make, message = FOREIGN[case]
    path = make(tmp_path / "file.db")
    siblings = {p.name for p in tmp_path.iterdir()}
    before = digest(path)
    with pytest.raises(StoreError, match=message) as info:
        GroceryReminder.open(path)
    assert str(path) in str(info.value)
    assert digest(path) == before
    if case in ("text", "short", "other program", "other id"):  # not even a -wal beside it
        assert {p.name for p in tmp_path.iterdir()} == siblings
    with pytest.raises(StoreError):
        check_database(path)
    assert digest(path) == before


def test_a_folder_and_a_missing_folder_are_refused(tmp_path: Path) -> None:
    with pytest.raises(StoreError, match="is a folder"):
        GroceryReminder.open(tmp_path)
    with pytest.raises(StoreError, match="does not exist"):
        GroceryReminder.open(tmp_path / "nowhere" / "robot.db")


def test_an_empty_file_becomes_a_database(db: Path) -> None:
    db.write_bytes(b"")
    with GroceryReminder.open(db) as r:
        taught(r)
    with GroceryReminder.open(db) as again:
        assert len(again.history()) == 10
    head = db.read_bytes()[:100]
    assert int.from_bytes(head[68:72], "big") == APPLICATION_ID


def test_a_new_database_is_whole_from_the_start(db: Path) -> None:
    GroceryReminder.open(db).close()
    assert [p.name for p in db.parent.iterdir()] == [db.name]  # no temporary file is left
    conn = sqlite3.connect(db)
    assert conn.execute("PRAGMA user_version").fetchone()[0] == SCHEMA_VERSION
    assert conn.execute("PRAGMA application_id").fetchone()[0] == APPLICATION_ID
    assert conn.execute("PRAGMA journal_mode").fetchone()[0] == "delete"  # nobody has it open
    conn.close()


# -- replay checks itself --------------------------------------------------------------------


def test_a_recorded_report_that_replay_does_not_reproduce_is_refused(db: Path) -> None:
    ctxmem_file(db)
    conn = sqlite3.connect(db)
    seq, payload = conn.execute(
        "SELECT seq, payload FROM events WHERE kind = 'end_day' ORDER BY seq DESC"
    ).fetchone()
    conn.close()
    tamper(
        db,
        "UPDATE events SET payload = ? WHERE seq = ?",
        (payload.replace('"reasoner":"probabilistic"', '"reasoner":"other"'), seq),
    )
    with pytest.raises(
        StoreError, match=f"replaying event {seq} \\(end_day, day 2\\) gave another"
    ):
        GroceryReminder.open(db)
    with pytest.raises(StoreError, match="gave another report"):
        check_database(db)
    assert main(["check", "--db", str(db)]) == 2


def test_a_gap_in_the_log_is_refused(db: Path) -> None:
    ctxmem_file(db)
    tamper(db, "DELETE FROM events WHERE seq = 5")
    with pytest.raises(StoreError, match="jumps from 4 to 6"):
        GroceryReminder.open(db)


def test_a_replay_that_raises_is_reported_as_a_divergence(db: Path) -> None:
    ctxmem_file(db)
    tamper(
        db,
        'UPDATE events SET payload = \'{"context":"garage","detections":[]}\' '
        "WHERE kind = 'observe'",
    )
    with pytest.raises(StoreError, match="raised UnknownContextError"):
        GroceryReminder.open(db)


# -- schema versions and snapshots ---------------------------------------------------------


def test_a_version_1_database_is_migrated(db: Path) -> None:
    """A hand-made file of schema version 1 (no snapshots table) opens and is upgraded."""
    calls = script(40)
    with GroceryReminder.open(":memory:") as model:
        for call in calls:
            apply(model, call)
        rows = [
            (e.seq, e.kind, e.day, e.time.isoformat(), log.dumps(e.payload))
            for e in model.history()
        ]
        params = {k: journal.param_to_json(k, v) for k, v in model.params.items()}
        want = fingerprint(model)
    conn = sqlite3.connect(db)
    conn.execute(f"PRAGMA application_id = {APPLICATION_ID}")
    conn.execute("PRAGMA journal_mode = WAL")
    log._create_v1(conn)
    conn.execute("INSERT INTO meta VALUES ('params', ?)", (log.dumps(params),))
    conn.executemany("INSERT INTO events VALUES (?, ?, ?, ?, ?)", rows)
    conn.execute("PRAGMA user_version = 1")
    conn.commit()
    conn.close()
    with pytest.raises(StoreError, match="schema version 1"):
        check_database(db)
    with GroceryReminder.open(db) as r:
        assert fingerprint(r) == want
        assert r.last_seq == 40
    conn = sqlite3.connect(db)
    assert conn.execute("PRAGMA user_version").fetchone()[0] == SCHEMA_VERSION
    assert conn.execute("SELECT count(*) FROM snapshots").fetchone()[0] == 0
    conn.close()
    assert check_database(db).events == 40


def test_each_migration_step_runs_once_in_order(db: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    ran: list[int] = []
    steps = {
        v: (lambda conn, v=v, step=step: (ran.append(v), step(conn))[1])
        for v, step in log._MIGRATIONS.items()
    }
    monkeypatch.setattr(log, "_MIGRATIONS", steps)
    GroceryReminder.open(db).close()
    GroceryReminder.open(db).close()
    assert ran == list(range(SCHEMA_VERSION))


def count_replays(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    replayed: list[int] = []
    real = GroceryReminder._replay

    def counting(reminder: GroceryReminder, event: log.Event, where: str) -> None:
        replayed.append(event.seq)
        real(reminder, event, where)

    monkeypatch.setattr(GroceryReminder, "_replay", counting)
    return replayed


EVERY = 16  # snapshots this often in these tests, to keep them short


def long_life(db: Path, monkeypatch: pytest.MonkeyPatch) -> str:
    monkeypatch.setattr(journal, "SNAPSHOT_EVERY", EVERY)
    n = 2 * EVERY + 10
    with GroceryReminder.open(db, reasoner="probabilistic") as r:
        for call in script(n):
            apply(r, call)
        return fingerprint(r)


def test_reopening_starts_from_the_latest_snapshot(
    db: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    want = long_life(db, monkeypatch)
    replayed = count_replays(monkeypatch)
    with GroceryReminder.open(db) as r:
        assert fingerprint(r) == want
        assert replayed == list(range(2 * EVERY + 1, r.last_seq + 1))
    conn = sqlite3.connect(db)
    assert conn.execute("SELECT seq FROM snapshots").fetchall() == [(2 * EVERY,)]
    conn.close()


def test_a_snapshot_of_other_code_or_a_damaged_one_is_ignored(
    db: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    want = long_life(db, monkeypatch)
    tamper(db, "UPDATE snapshots SET state = x'00ff00'")
    replayed = count_replays(monkeypatch)
    with GroceryReminder.open(db) as r:
        assert fingerprint(r) == want
        assert replayed[0] == 1  # the whole log, every report checked
    # that open saved a new snapshot; code that differs does not use it
    monkeypatch.setattr(log, "_CODE_VERSION", "another version")
    replayed.clear()
    with GroceryReminder.open(db) as r:
        assert fingerprint(r) == want
        assert replayed[0] == 1


class _Planted:
    """Unpickling this touches a file: proof that a planted snapshot was loaded."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def __reduce__(self) -> tuple[Any, ...]:
        return (Path.touch, (self.path,))


def test_a_planted_snapshot_is_never_unpickled(
    db: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    want = long_life(db, monkeypatch)
    proof = tmp_path / "the planted pickle ran"
    planted = pickle.dumps(_Planted(proof))
    (seq,) = sqlite3.connect(db).execute("SELECT seq FROM snapshots").fetchone()
    for blob in (planted, log._SNAPSHOT_MAGIC + bytes(32) + planted):
        tamper(db, "UPDATE snapshots SET state = ?, seq = ?", (blob, seq))
        replayed = count_replays(monkeypatch)
        with GroceryReminder.open(db, read_only=True) as r:
            assert fingerprint(r) == want
        assert replayed[0] == 1  # the whole log instead
        assert not proof.exists()


def test_a_snapshot_signed_by_another_key_is_ignored(
    db: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    want = long_life(db, monkeypatch)  # signed with the session's key
    monkeypatch.setenv(log.SNAPSHOT_KEY_ENV, str(tmp_path / "someone else.key"))
    replayed = count_replays(monkeypatch)
    with GroceryReminder.open(db) as r:  # another user opens it: the whole log, then its own
        assert fingerprint(r) == want
    assert replayed[0] == 1
    replayed.clear()
    with GroceryReminder.open(db) as r:
        assert fingerprint(r) == want
    assert replayed == []  # that user's own snapshot, of the last event
    key = tmp_path / "someone else.key"
    assert key.stat().st_mode & 0o777 == 0o600 and len(key.read_bytes()) == 32


def test_the_snapshot_key_lives_in_the_users_state_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.delenv(log.SNAPSHOT_KEY_ENV)
    monkeypatch.setenv("XDG_STATE_HOME", str(tmp_path / "state"))
    assert log.snapshot_key_path() == tmp_path / "state" / "ctxmem" / "snapshot.key"
    monkeypatch.delenv("XDG_STATE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert log.snapshot_key_path() == tmp_path / "home" / ".local/state/ctxmem/snapshot.key"


def test_without_a_key_no_snapshot_is_saved_and_reopening_replays(
    db: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    blocked = tmp_path / "a file"
    blocked.write_text("")
    monkeypatch.setenv(log.SNAPSHOT_KEY_ENV, str(blocked / "snapshot.key"))  # cannot exist
    want = long_life(db, monkeypatch)
    assert sqlite3.connect(db).execute("SELECT count(*) FROM snapshots").fetchone() == (0,)
    with GroceryReminder.open(db) as r:
        assert fingerprint(r) == want


# -- ctxmem check --------------------------------------------------------------------------


def test_check_prints_ok_and_the_counts(db: Path, capsys: pytest.CaptureFixture[str]) -> None:
    ctxmem_file(db)
    before = digest(db)
    assert main(["check", "--db", str(db)]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"OK {db}: schema version {SCHEMA_VERSION}, 15 events")
    assert "9 teach, 1 learn, 3 observe, 2 end_day" in out and "1 report reproduced" in out
    assert digest(db) == before
    result = check_database(db)
    assert result.counts["observe"] == 3 and result.last_day == 2 and result.reports == 1


def test_check_refuses_in_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = sqlite_file(tmp_path / "music.db")
    assert main(["check", "--db", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "another program" in err and "application_id" in err
    assert main(["check", "--db", str(tmp_path / "absent.db")]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert not (tmp_path / "absent.db").exists()
    for bad in ("", " ", ":memory:"):
        assert main(["check", "--db", bad]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "The '--db' option must be a database file" in err


def test_integrity_check_of_a_sound_database_finds_nothing(db: Path) -> None:
    with GroceryReminder.open(db) as r:
        two_days(taught(r))
        assert r.integrity_check() == ()


def test_stored_parameters_this_ctxmem_refuses_are_a_store_error(db: Path) -> None:
    GroceryReminder.open(db).close()
    tamper(db, "UPDATE meta SET value = '{\"stcm_days\": 0}' WHERE key = 'params'")
    with pytest.raises(StoreError, match="refuses the parameters the database was created with"):
        GroceryReminder.open(db)


def test_a_write_that_waits_too_long_for_another_process_changes_nothing(db: Path) -> None:
    with GroceryReminder.open(db, busy_timeout=0.05) as r:
        taught(r)
        n, state = r.last_seq, fingerprint(r)
        other = sqlite3.connect(db, isolation_level=None)
        other.execute("BEGIN IMMEDIATE")  # another process holds the write lock
        try:
            with pytest.raises(StoreError, match="cannot start a write.*locked"):
                r.observe([D("apple")], "kitchen", 1)
        finally:
            other.execute("ROLLBACK")
            other.close()
        assert (r.last_seq, fingerprint(r)) == (n, state)
        r.observe([D("apple")], "kitchen", 1)
        assert r.last_seq == n + 1
