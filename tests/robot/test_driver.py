"""One driver per robot database: a second ``patrol``, ``run`` or ``replay`` is refused at
once, naming the first; readers stay free; a killed driver leaves no stale lock."""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
from collections.abc import Iterator
from datetime import UTC, datetime, timedelta
from pathlib import Path

import pytest
from tests.robot import fake_robot
from tests.robot.fake_robot import HOUSE, WORLD

from ctxmem.cli import main
from ctxmem.encoding import Detection
from ctxmem.exceptions import DiskFullError, DriverBusyError, ValidationError
from ctxmem.robot import DriverLock, driver, driver_lock_path
from ctxmem.runtime import GroceryReminder

ROOT = Path(__file__).resolve().parents[2]
PERCEIVER = "tests.robot.fake_robot:perceive"
ROBOT = ["--robot", fake_robot.NAME, "--perceiver", PERCEIVER]
#: The same robot, named so that a process of its own finds it.
FACTORY = ["--robot", "tests.robot.fake_robot:factory", "--perceiver", PERCEIVER]
POSES = {c: {"x": float(i), "y": 0.0, "yaw": 0.0} for i, c in enumerate(HOUSE)}


@pytest.fixture(autouse=True)
def world() -> Iterator[None]:
    fake_robot.reset()
    yield
    fake_robot.reset()


@pytest.fixture
def house(tmp_path: Path) -> tuple[Path, Path]:
    """A taught, learned database of the fake house, and its poses file."""
    db = tmp_path / "home.db"
    with GroceryReminder.open(db, reasoner="probabilistic") as r:
        for _ in range(3):
            for context, items in HOUSE.items():
                r.teach(context, [Detection(i) for i in items])
        r.learn_contexts()
    poses = tmp_path / "poses.json"
    poses.write_text(json.dumps(POSES), encoding="utf-8")
    return db, poses


def patrol(db: Path, poses: Path) -> list[str]:
    return ["patrol", "--db", str(db), "--poses", str(poses), "--settle", "0", *ROBOT]


def error_line(capsys: pytest.CaptureFixture[str]) -> str:
    out, err = capsys.readouterr()
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    return lines[0]


def start_service(db: Path, poses: Path) -> subprocess.Popen[str]:
    """``ctxmem run`` in a process of its own, once it patrols (its lock taken)."""
    later = (datetime.now(UTC) + timedelta(hours=12)).strftime("%H:%M")
    argv = ["run", "--db", str(db), "--poses", str(poses), "--times", later, "--settle", "0"]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT / "src"), str(ROOT)])}
    proc = subprocess.Popen(
        [sys.executable, "-m", "ctxmem", *argv, *FACTORY, "--log-level", "info"],
        cwd=ROOT,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert proc.stderr is not None
    seen = []
    for line in proc.stderr:
        seen.append(line)
        if "patrolling" in line:
            return proc
    proc.wait(timeout=60)
    raise AssertionError("ctxmem run ended: " + "".join(seen))


def test_a_second_driver_is_refused_at_once_and_a_killed_one_leaves_no_lock(
    house: tuple[Path, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    db, poses = house
    service = start_service(db, poses)
    try:
        assert main(patrol(db, poses)) == 2
        line = error_line(capsys)
        assert line.startswith("ctxmem patrol: error: ")
        assert f"is already driven by ctxmem run (pid {service.pid} on " in line
        assert WORLD["connections"] == []  # refused before the robot was reached
        with pytest.raises(DriverBusyError) as info:
            DriverLock(db).acquire()
        assert info.value.pid == service.pid and info.value.since is not None
        assert main(["status", "--db", str(db)]) == 0  # readers stay free
        assert main(["history", "--db", str(db)]) == 0
        capsys.readouterr()
    finally:
        service.send_signal(signal.SIGKILL)  # no clean exit: the system releases the lock
        service.communicate(timeout=60)
    assert driver_lock_path(db).exists()  # the file stays, the lock does not
    assert main(patrol(db, poses)) == 0
    assert "round" in capsys.readouterr().out
    assert not driver_lock_path(db).exists()  # a driver that ends removes it


def test_a_replay_is_refused_while_another_program_drives(
    house: tuple[Path, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    db, _ = house
    argv = ["replay", str(db.with_name("day.bag")), "--db", str(db), "--context-topic", "/c"]
    with DriverLock(db, command="my patrol loop"):
        assert main([*argv, "--perceiver", PERCEIVER]) == 2
    line = error_line(capsys)
    assert f"already driven by my patrol loop (pid {os.getpid()} on " in line
    assert main([*argv, "--perceiver", PERCEIVER]) == 2  # free again: on to the missing bag
    assert "my patrol loop" not in error_line(capsys)


def test_the_lock_in_python(tmp_path: Path) -> None:
    db = tmp_path / "robot.db"
    lock = DriverLock(db, command="mine")
    assert not lock.held and "not held" in repr(lock)
    with lock:
        assert lock.held
        holder = json.loads(driver_lock_path(db).read_text())
        assert holder["pid"] == os.getpid() and holder["command"] == "mine"
        with pytest.raises(DriverBusyError, match="already driven by mine"):
            DriverLock(tmp_path / "." / "robot.db").acquire()  # another spelling, one lock
        assert lock.acquire() is lock  # holding it already
    assert not lock.held and list(tmp_path.iterdir()) == []
    lock.release()  # again: nothing
    driver_lock_path(db).write_text("left by a crash")  # a stale file is taken over
    with DriverLock(db):
        assert json.loads(driver_lock_path(db).read_text())["command"] == "ctxmem"
    with pytest.raises(ValidationError, match="'command' parameter of DriverLock"):
        DriverLock(db, command=" ")
    with pytest.raises(ValidationError, match="'database' parameter of DriverLock"):
        DriverLock("")


def test_a_full_disk_when_taking_the_lock_is_reported_and_keeps_no_lock(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def no_space(*args: object) -> int:
        raise OSError(errno.ENOSPC, "No space left on device")

    db = tmp_path / "robot.db"
    with monkeypatch.context() as patched:
        patched.setattr(driver.os, "pwrite", no_space)
        with pytest.raises(DiskFullError, match="cannot be written: the disk is full"):
            DriverLock(db).acquire()
    with DriverLock(db) as lock:  # nothing was kept
        assert lock.held
