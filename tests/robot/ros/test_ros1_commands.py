"""``ctxmem teach``, ``learn``, ``patrol`` and ``run`` from the shell, against a real ROS master.

Every command runs as its own process (``python -m ctxmem ...``), as a user types it, with the
fake camera and the fake ``move_base`` of ``nodes/`` (fixtures of ``conftest.py``), in which
the dining area cannot be reached. The test sets the world in ROS parameters over the master's
XML-RPC interface: what each place holds (``/fake_world/objects``) and where the robot stands
(``/fake_robot/at``: the user walks the robot there before ``ctxmem teach``). Perception is
``nodes/fake_world.py``'s ``perceive`` (``--perceiver fake_world:perceive``).
"""

from __future__ import annotations

import importlib.util
import json
import os
import queue
import shutil
import signal
import sqlite3
import subprocess
import sys
import threading
import time
import xmlrpc.client
from collections.abc import Iterator
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta
from pathlib import Path
from typing import IO, Any

import pytest
from tests.robot import LOG_LINE
from tests.robot.ros.conftest import NODES, POSES, UNREACHABLE, free_port

from ctxmem.robot.ros1 import APT_COMMAND

pytestmark = pytest.mark.skipif(
    importlib.util.find_spec("rospy") is None or shutil.which("rosmaster") is None,
    reason=(
        "ROS 1 is not installed here (rospy is not importable, or rosmaster is not on PATH). "
        f"CI installs it: {APT_COMMAND}, and links its modules into the venv (docs/robot.md)."
    ),
)

sys.path.insert(0, str(NODES))
from fake_world import HOUSE, VOCABULARY  # noqa: E402  (nodes/ is no package)

del sys.path[0]

PERCEIVER = ["--perceiver", "fake_world:perceive"]
TOUR = ["kitchen", "home_office", "dining_area"]
SCHEDULE = ["--schedule", ",".join(TOUR), "--settle", "0.2"]
REACHED = [c for c in TOUR if c != UNREACHABLE]
# The milk is finished and the cereal box is empty; a spare box stays in storage.
EMPTIED = {**HOUSE, "kitchen": ["apple"]}
DAY_ONE = "2026-03-01"
TIMEOUT = 60.0  # seconds any one command may take before the test fails


# -- running commands ------------------------------------------------------------------------
@pytest.fixture(scope="module")
def env(ros_env: dict[str, str], robot: Path) -> dict[str, str]:
    """The environment of a ``ctxmem`` command: the master, and ``nodes/`` importable."""
    paths = [str(NODES), *filter(None, [ros_env.get("PYTHONPATH")])]
    return {**ros_env, "PYTHONPATH": os.pathsep.join(paths)}


def ctxmem(env: dict[str, str], *args: str | Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "ctxmem", *map(str, args)],
        env=env,
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
    )


def ok(proc: subprocess.CompletedProcess[str]) -> str:
    """The output of a command that must have succeeded."""
    assert proc.returncode == 0, f"exit {proc.returncode}: {proc.stderr[-3000:]}"
    return proc.stdout


def refused(proc: subprocess.CompletedProcess[str], *words: str) -> str:
    """The one error line of a command that must have been refused as bad input (status 2)."""
    assert proc.returncode == 2, f"exit {proc.returncode}: {proc.stdout}{proc.stderr[-3000:]}"
    assert proc.stdout == ""
    lines = [line for line in proc.stderr.strip().splitlines() if not LOG_LINE.match(line)]
    assert len(lines) == 1, proc.stderr
    for word in words:
        assert word in lines[0]
    return lines[0]


def master(env: dict[str, str]) -> Any:
    return xmlrpc.client.ServerProxy(env["ROS_MASTER_URI"])


def set_param(env: dict[str, str], name: str, value: Any) -> None:
    code, message, _ = master(env).setParam("/ctxmem_test", name, value)
    assert code == 1, message


def get_param(env: dict[str, str], name: str) -> Any:
    code, message, value = master(env).getParam("/ctxmem_test", name)
    assert code == 1, message
    return value


def set_world(env: dict[str, str], objects: dict[str, list[str]]) -> None:
    set_param(env, "/fake_world/vocabulary", VOCABULARY)
    set_param(env, "/fake_world/objects", objects)


def events(db: Path) -> list[Any]:
    from ctxmem.runtime import GroceryReminder

    with GroceryReminder.open(db, read_only=True) as r:
        return list(r.history())


def kept_clock(db: Path) -> Any:
    from ctxmem.robot.runtime import CLOCK_SETTING
    from ctxmem.runtime import GroceryReminder

    with GroceryReminder.open(db, read_only=True) as r:
        return r.setting(CLOCK_SETTING)


def observed(db: Path, day: int) -> list[str]:
    return [e.payload["context"] for e in events(db) if e.kind == "observe" and e.day == day]


# -- the household, taught once for the module -----------------------------------------------
@dataclass
class Taught:
    db: Path
    teach: dict[str, subprocess.CompletedProcess[str]]
    learn: subprocess.CompletedProcess[str]


@pytest.fixture(scope="module")
def taught(env: dict[str, str], tmp_path_factory: pytest.TempPathFactory) -> Taught:
    """The household taught and learned with ``ctxmem teach`` and ``ctxmem learn``."""
    db = tmp_path_factory.mktemp("taught") / "home.db"
    set_world(env, HOUSE)
    teach = {}
    for i, context in enumerate(HOUSE):
        set_param(env, "/fake_robot/at", context)  # the user walks the robot there
        first = ["--reasoner", "probabilistic"] if i == 0 else []
        teach[context] = ctxmem(
            env, "teach", "--db", db, "--context", context, "--views", "3", *first, *PERCEIVER
        )
    return Taught(db, teach, ctxmem(env, "learn", "--db", db))


@pytest.fixture
def home(taught: Taught, tmp_path: Path) -> Path:
    """A copy of the taught household's database, for one test to patrol."""
    assert taught.learn.returncode == 0, taught.learn.stderr
    db = tmp_path / "home.db"
    for suffix in ("", "-wal"):  # a write-ahead log not checkpointed yet goes along
        if Path(f"{taught.db}{suffix}").exists():
            shutil.copyfile(f"{taught.db}{suffix}", f"{db}{suffix}")
    return db


def test_each_context_is_taught_from_the_shell_then_learned(taught: Taught) -> None:
    for context, proc in taught.teach.items():
        first, second = ok(proc).splitlines()
        seen = ", ".join(sorted(HOUSE[context]))
        assert first == f"taught 3 of 3 views of {context!r} (seen: {seen})"
        assert second.startswith("contexts taught: ")
    assert "contexts taught: kitchen, home_office, dining_area, storage_space" in second
    lines = ok(taught.learn).splitlines()
    assert lines[0].startswith("learned 4 contexts")
    assert lines[1:] == [
        "  kitchen (patrolled): 3 views, 1 cluster, items apple, cereal, milk",
        "  home_office (patrolled): 3 views, 1 cluster, items book, stapler",
        "  dining_area (patrolled): 3 views, 1 cluster, items plate",
        "  storage_space (storage): 3 views, 1 cluster, items cereal",
    ]
    teach = [e for e in events(taught.db) if e.kind == "teach"]
    assert [e.payload["context"] for e in teach] == [c for c in HOUSE for _ in range(3)]
    assert kept_clock(taught.db) is None  # teaching counts no days


# -- patrols, days and reports ---------------------------------------------------------------
def patrol(env: dict[str, str], db: Path, poses: Path, now: str, *extra: str) -> Any:
    out = ok(
        ctxmem(
            env,
            "patrol",
            "--db",
            db,
            "--poses",
            poses,
            "--visits",
            "3",
            *SCHEDULE,
            *PERCEIVER,
            "--now",
            now,
            "--json",
            *extra,
        )
    )
    return json.loads(out)


def day_closed(day: int, report: dict[str, list[str]] | None, storage: list[str]) -> Any:
    return {
        "event": "day",
        "day": day,
        "closed": True,
        "visits_planned": 0,  # the days are closed by the next command, which patrols no more
        "visits_done": 0,
        "visited": [],
        "frames": len(storage),
        "failures": {},
        "stopped": False,
        "storage_seen": storage,
        "report": report,
    }


def check_round(doc: Any, day: int, at: str) -> None:
    assert doc == {
        "event": "round",
        "day": day,
        "at": at,
        "visits_planned": 3,
        "visits_done": 2,
        "visited": REACHED,  # the dining area is unreachable
        "failures": {"navigation_failed": 1},
        "stopped": False,
    }


def test_patrols_close_each_day_and_report_every_second_day(
    env: dict[str, str], robot: Path, home: Path
) -> None:
    set_world(env, HOUSE)
    clock = ["--start", DAY_ONE, "--timezone", "UTC"]
    day1 = patrol(env, home, robot, "2026-03-01T09:00Z", *clock)
    assert day1["days_closed"] == []
    check_round(day1["round"], 1, "2026-03-01T09:00:00+00:00")
    assert kept_clock(home) == {"start": DAY_ONE, "timezone": "UTC", "day_change": "04:00"}

    set_world(env, EMPTIED)
    day2 = patrol(env, home, robot, "2026-03-02T09:00+00:00", "--timezone", "UTC")
    # Day 1 is closed first, with no report: the short-term memory holds two days.
    assert day2["days_closed"] == [day_closed(1, None, [])]
    check_round(day2["round"], 2, "2026-03-02T09:00:00+00:00")

    day3 = patrol(env, home, robot, "2026-03-03T10:00+01:00")  # the kept clock counts
    # Day 2 ends the first two days: the milk and the cereal, seen on day 1, were not in the
    # kitchen on day 2; a box of cereal is in storage, so only the milk is to buy. The
    # dining area was never seen, which is no evidence that its plate is gone.
    report = {"missing": ["milk"], "in_storage": ["cereal"]}
    assert day3["days_closed"] == [day_closed(2, report, ["storage_space"])]
    check_round(day3["round"], 3, "2026-03-03T09:00:00+00:00")

    # The robot was off on days 4 and 5: each is closed in order, the report of day 4
    # (days 3 and 4) looking into storage, once.
    day6 = patrol(env, home, robot, "2026-03-06T09:00Z")
    assert day6["days_closed"] == [
        day_closed(3, None, []),
        day_closed(4, report, ["storage_space"]),
        day_closed(5, None, []),
    ]
    check_round(day6["round"], 6, "2026-03-06T09:00:00+00:00")

    for day in (1, 2, 3, 6):
        assert observed(home, day) == REACHED


def test_the_robots_log_reaches_stderr_under_ros(
    env: dict[str, str], robot: Path, home: Path
) -> None:
    set_world(env, HOUSE)
    clock = ["--start", DAY_ONE, "--timezone", "UTC"]
    for level in ("warning", "info"):
        proc = ctxmem(
            env,
            "patrol",
            "--db",
            home,
            "--poses",
            robot,
            "--visits",
            "3",
            *SCHEDULE,
            *PERCEIVER,
            *clock,
            "--now",
            f"2026-03-0{1 if level == 'warning' else 2}T09:00Z",
            "--log-level",
            level,
        )
        ok(proc)
        log = proc.stderr.splitlines()
        # rospy.init_node takes over Python's logging: ctxmem's own lines still reach stderr
        failed = f"ctxmem.robot WARNING: going to {UNREACHABLE!r} ended aborted"
        assert any(failed in line for line in log), proc.stderr
        infos = [line for line in log if " ctxmem.robot INFO: " in line]
        if level == "warning":
            assert infos == [], proc.stderr
            continue
        assert any("ROS node /ctxmem started" in line for line in infos), proc.stderr
        for context in REACHED:  # each step of each visit
            for step in ("going to", "arrived at", "frame of", "perceived at", "observed"):
                assert any(f"{step} {context!r}" in line for line in infos), (step, proc.stderr)
        clock = []


def test_status_and_history_tell_the_same_days(
    env: dict[str, str], robot: Path, home: Path
) -> None:
    set_world(env, HOUSE)
    patrol(env, home, robot, "2026-03-01T09:00Z", "--start", DAY_ONE, "--timezone", "UTC")
    set_world(env, EMPTIED)
    patrol(env, home, robot, "2026-03-02T09:00Z")
    patrol(env, home, robot, "2026-03-03T09:00Z")

    status = json.loads(ok(ctxmem(env, "status", "--db", home, "--json")))
    history = json.loads(ok(ctxmem(env, "history", "--db", home, "--json")))["events"]
    ends = [e for e in history if e["kind"] == "end_day"]
    assert [(e["day"], e["payload"]["report"] is None) for e in ends] == [(1, True), (2, False)]
    reported = ends[-1]["payload"]["report"]
    assert (reported["missing"], reported["in_storage"]) == (["milk"], ["cereal"])
    assert status["events"] == len(history) == history[-1]["seq"]
    assert status["last_closed_day"] == 2
    assert status["last_day"] == 3
    assert status["report_day"] == 2
    assert (status["missing"], status["in_storage"]) == (["milk"], ["cereal"])
    milk, cereal = (next(i for i in status["items"] if i["name"] == n) for n in ("milk", "cereal"))
    assert (milk["to_do"], milk["last_seen"]) == ("buy", {"day": 1, "context": "kitchen"})
    assert (cereal["to_do"], cereal["spare_in"]) == ("fetch", "storage_space")

    text = ok(ctxmem(env, "history", "--db", home)).splitlines()
    assert text[0] == f"{home}: {len(history)} events"
    assert f"  #{ends[0]['seq']} end_day: no report" in text
    assert (
        f"  #{ends[1]['seq']} end_day: report · to buy milk · in storage cereal · "
        "looked into storage_space"
    ) in text
    day3 = [e["seq"] for e in history if e["day"] == 3]
    assert text[text.index("day 3") + 1 :] == [
        f"  #{day3[0]} observe kitchen: apple (0.90)",
        f"  #{day3[1]} observe home_office: book (0.90), stapler (0.90)",
    ]


def test_the_clock_the_first_patrol_kept_cannot_be_changed(
    env: dict[str, str], robot: Path, home: Path
) -> None:
    set_world(env, HOUSE)
    patrol(env, home, robot, "2026-03-01T09:00Z", "--start", DAY_ONE, "--timezone", "UTC")
    before, clock = events(home), kept_clock(home)
    for flag, value in (
        ("--timezone", "Europe/Paris"),
        ("--start", "2026-02-28"),
        ("--day-change", "05:00"),
    ):
        proc = ctxmem(
            env,
            "patrol",
            "--db",
            home,
            "--poses",
            robot,
            *PERCEIVER,
            flag,
            value,
            "--now",
            "2026-03-02T09:00Z",
        )
        refused(proc, f"'{flag}'", repr(value), repr(clock[flag[2:].replace("-", "_")]))
    assert events(home) == before
    assert kept_clock(home) == clock


# -- bad input: refused in one line, nothing written -------------------------------------------
def poses_file(folder: Path, poses: Any) -> Path:
    path = folder / "poses.json"
    path.write_text(json.dumps(poses), encoding="utf-8")
    return path


@pytest.mark.parametrize(
    ("poses", "words"),
    [
        ({**POSES, "garage": {"x": 9.0, "y": 9.0, "yaw": 0.0}}, ["'garage'", "kitchen"]),
        ({**POSES, "kitchen": {"x": "left", "y": 0.0, "yaw": 0.0}}, ["'kitchen.x'", "'left'"]),
        ({**POSES, "kitchen": {"x": 1.0, "y": 0.0}}, ["'kitchen.yaw'"]),
        ({**POSES, "kitchen": [1.0, 0.0, 0.0]}, ["'kitchen'", "[1.0, 0.0, 0.0]"]),
    ],
    ids=["unknown-context", "x-not-a-number", "no-yaw", "pose-not-an-object"],
)
@pytest.mark.parametrize("command", ["patrol", "run"])
def test_a_bad_poses_file_is_refused_and_nothing_is_written(
    env: dict[str, str], home: Path, tmp_path: Path, command: str, poses: Any, words: list[str]
) -> None:
    path = poses_file(tmp_path, poses)
    before = events(home)
    proc = ctxmem(env, command, "--db", home, "--poses", path, *PERCEIVER, "--timezone", "UTC")
    refused(proc, str(path), *words)
    assert events(home) == before
    assert kept_clock(home) is None


def test_a_poses_file_that_does_not_exist_is_named_with_its_flag(
    env: dict[str, str], home: Path, tmp_path: Path
) -> None:
    missing = tmp_path / "nowhere.json"
    refused(
        ctxmem(env, "patrol", "--db", home, "--poses", missing, *PERCEIVER),
        "'--poses'",
        str(missing),
    )
    assert kept_clock(home) is None


def test_a_moment_before_a_day_the_database_used_is_refused(
    env: dict[str, str], robot: Path, home: Path
) -> None:
    set_world(env, HOUSE)
    patrol(env, home, robot, "2026-03-03T09:00Z", "--start", DAY_ONE, "--timezone", "UTC")
    before = events(home)
    for now in ("2026-03-02T09:00Z", "2026-02-27T09:00Z"):
        proc = ctxmem(env, "patrol", "--db", home, "--poses", robot, *PERCEIVER, "--now", now)
        refused(proc, "'--now'", repr(now))
    assert events(home) == before


def test_a_database_of_another_program_is_refused_and_left_as_it_was(
    env: dict[str, str], robot: Path, tmp_path: Path
) -> None:
    db = tmp_path / "recipes.db"
    with sqlite3.connect(db) as conn:
        conn.execute("CREATE TABLE recipes (name TEXT)")
        conn.execute("INSERT INTO recipes VALUES ('soup')")
    conn.close()
    content = db.read_bytes()
    for args in (
        ["teach", "--context", "kitchen", "--views", "1"],
        ["patrol", "--poses", robot],
        ["run", "--poses", robot],
        ["learn"],
    ):
        refused(
            ctxmem(env, *args, "--db", db, *(PERCEIVER if args[0] != "learn" else [])),
            str(db),
            "not a ctxmem database",
        )
        assert db.read_bytes() == content
        assert sorted(p.name for p in tmp_path.iterdir()) == ["recipes.db"]


def test_teach_without_a_master_says_so_and_creates_nothing(
    env: dict[str, str], home: Path, robot: Path, tmp_path: Path
) -> None:
    nobody = {**env, "ROS_MASTER_URI": f"http://127.0.0.1:{free_port()}"}
    db = tmp_path / "new.db"
    proc = ctxmem(nobody, "teach", "--db", db, "--context", "kitchen", "--views", "1", *PERCEIVER)
    refused(proc, "No ROS master answers", nobody["ROS_MASTER_URI"])
    assert not db.exists()
    before = events(home)
    refused(
        ctxmem(nobody, "patrol", "--db", home, "--poses", robot, *PERCEIVER, "--timezone", "UTC"),
        "No ROS master answers",
    )
    assert events(home) == before
    assert kept_clock(home) is None


def test_teach_from_a_camera_that_sends_nothing_writes_nothing(
    env: dict[str, str], home: Path, tmp_path: Path
) -> None:
    silent = ["--camera-topic", "/nothing", "--frame-timeout", "0.5", *PERCEIVER]
    db = tmp_path / "new.db"
    proc = ctxmem(env, "teach", "--db", db, "--context", "kitchen", "--views", "2", *silent)
    refused(proc, "'kitchen'", "/nothing", "Nothing was written")
    assert not db.exists()
    before = events(home)
    refused(ctxmem(env, "teach", "--db", home, "--context", "kitchen", *silent), "/nothing")
    assert events(home) == before


# -- the service ---------------------------------------------------------------------------------
class Lines:
    """The lines a process prints, read by a thread, each awaited with a deadline."""

    def __init__(self, stream: IO[str]) -> None:
        self.queue: queue.Queue[str | None] = queue.Queue()
        self.thread = threading.Thread(target=self._read, args=(stream,), daemon=True)
        self.thread.start()

    def _read(self, stream: IO[str]) -> None:
        for line in stream:
            self.queue.put(line)
        self.queue.put(None)

    def next(self, timeout: float = TIMEOUT) -> Any:
        try:
            line = self.queue.get(timeout=timeout)
        except queue.Empty:
            pytest.fail(f"no line within {timeout} s")
        assert line is not None, "the service ended before printing the next line"
        return json.loads(line)

    def rest(self) -> list[Any]:
        """What was printed after the last line read (call once the process ended)."""
        self.thread.join(TIMEOUT)
        out = []
        while (line := self.queue.get_nowait()) is not None:
            out.append(json.loads(line))
        return out


@dataclass
class Service:
    proc: subprocess.Popen[str]
    lines: Lines


@pytest.fixture
def service(env: dict[str, str], robot: Path) -> Iterator[Any]:
    """Start ``ctxmem run --json`` on a database; stopped at the end whatever happened."""
    procs: list[subprocess.Popen[str]] = []

    def start(db: Path, *args: str) -> Service:
        proc = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "ctxmem",
                "run",
                "--db",
                str(db),
                "--poses",
                str(robot),
                *args,
                *PERCEIVER,
                "--json",
            ],
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        procs.append(proc)
        threading.Thread(target=proc.stderr.read, daemon=True).start()  # type: ignore[union-attr]
        return Service(proc, Lines(proc.stdout))  # type: ignore[arg-type]

    yield start
    for proc in procs:
        if proc.poll() is None:
            proc.kill()
        proc.wait(TIMEOUT)


def now_far_from_the_day_change() -> tuple[datetime, str, str]:
    """Now, a day change 12 hours from now (HH:MM, UTC), and the date of now's logical day."""
    t = datetime.now(UTC)
    change = (t + timedelta(hours=12)).replace(second=0, microsecond=0)
    today = (t - timedelta(hours=change.hour, minutes=change.minute)).date()
    return t, change.strftime("%H:%M"), today.isoformat()


def test_the_service_closes_yesterday_patrols_at_its_times_and_stops_on_sigterm(
    env: dict[str, str], robot: Path, home: Path, service: Any
) -> None:
    set_world(env, HOUSE)
    t, change, today = now_far_from_the_day_change()
    yesterday = (datetime.fromisoformat(today) - timedelta(days=1)).date().isoformat()
    clock = ["--start", yesterday, "--timezone", "UTC", "--day-change", change]
    patrol(env, home, robot, (t - timedelta(days=1)).isoformat(), *clock)  # day 1: yesterday

    first = datetime.now(UTC).replace(microsecond=0) + timedelta(seconds=6)
    times = [first, first + timedelta(seconds=3)]
    run = service(
        home,
        "--times",
        ",".join(m.strftime("%H:%M:%S") for m in times),
        "--visits",
        "1",
        *SCHEDULE,
        "--timezone",
        "UTC",
    )
    day = run.lines.next()
    assert day == day_closed(1, None, [])
    rounds = [run.lines.next(), run.lines.next()]
    assert rounds == [
        {
            "event": "round",
            "day": 2,
            "at": m.isoformat(),
            "visits_planned": 1,
            "visits_done": 1,
            "visited": [context],
            "failures": {},
            "stopped": False,
        }
        for m, context in zip(times, REACHED, strict=True)
    ]
    run.proc.send_signal(signal.SIGTERM)
    assert run.proc.wait(TIMEOUT) == 0
    assert run.lines.rest() == []
    assert observed(home, 2) == [c for r in rounds for c in r["visited"]]
    assert [e.day for e in events(home) if e.kind == "end_day"] == [1]


def test_sigint_in_the_middle_of_a_round_stops_the_service_cleanly(
    env: dict[str, str], robot: Path, home: Path, service: Any
) -> None:
    set_world(env, HOUSE)
    t, change, today = now_far_from_the_day_change()
    at = (t + timedelta(seconds=4)).strftime("%H:%M:%S")
    # A long settle: the stop comes while the robot waits to look at the kitchen.
    run = service(
        home,
        "--times",
        at,
        "--visits",
        "1",
        "--schedule",
        "kitchen",
        "--settle",
        "600",
        "--start",
        today,
        "--timezone",
        "UTC",
        "--day-change",
        change,
    )
    goals = len(get_param(env, "/fake_robot/goals"))
    deadline = time.monotonic() + TIMEOUT
    while len(get_param(env, "/fake_robot/goals")) == goals:
        assert run.proc.poll() is None, "the service ended before its round"
        assert time.monotonic() < deadline, "the round never began"
        time.sleep(0.05)
    run.proc.send_signal(signal.SIGINT)
    assert run.proc.wait(TIMEOUT) == 0
    (round_,) = run.lines.rest()
    assert (round_["event"], round_["day"], round_["visits_planned"]) == ("round", 1, 1)
    assert (round_["visits_done"], round_["visited"]) == (0, [])  # cut short: nothing seen
    assert round_["stopped"] is True
    assert [e.kind for e in events(home) if e.day is not None] == []
    assert kept_clock(home) == {"start": today, "timezone": "UTC", "day_change": change}
