"""The ROS 1 binding against a real ROS master, a fake camera and a fake move_base.

Each node is its own process (a process has one ROS node): a master on a free loopback port,
the fake head camera and the fake ``move_base`` of ``nodes/``, and the robot's side
(``nodes/patrol_household.py``), which teaches a household and patrols two days.
"""

from __future__ import annotations

import importlib.util
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from ctxmem.robot.ros1 import APT_COMMAND

pytestmark = pytest.mark.skipif(
    importlib.util.find_spec("rospy") is None or shutil.which("rosmaster") is None,
    reason=(
        "ROS 1 is not installed here (rospy is not importable, or rosmaster is not on PATH). "
        f"CI installs it: {APT_COMMAND}, and a .pth file naming /usr/lib/python3/dist-packages."
    ),
)

NODES = Path(__file__).parent / "nodes"
TOPIC = "/head_camera/rgb/image_raw"
POSES = {
    "kitchen": {"x": 1.5, "y": -0.2, "yaw": 3.14},
    "home_office": {"x": 4.0, "y": 2.0, "yaw": 1.57},
    "dining_area": {"x": 2.5, "y": 5.0, "yaw": 0.0},
    "storage_space": {"x": 0.3, "y": 3.1, "yaw": -1.0, "frame": "map"},
}
UNREACHABLE = "dining_area"


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _stop(proc: subprocess.Popen[bytes]) -> None:
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)


@pytest.fixture(scope="module")
def ros_env(tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict[str, str]]:
    """A ROS master on a free loopback port, and the environment naming it."""
    home = tmp_path_factory.mktemp("ros_home")
    port = _free_port()
    env = {
        **os.environ,
        "ROS_MASTER_URI": f"http://127.0.0.1:{port}",
        "ROS_HOSTNAME": "127.0.0.1",
        "ROS_LOG_DIR": str(home / "log"),
        "ROS_HOME": str(home),
        "PYTHONUNBUFFERED": "1",
    }
    env.pop("ROS_IP", None)
    master = subprocess.Popen(
        ["rosmaster", "--core", "-p", str(port)],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    from ctxmem.exceptions import RobotError
    from ctxmem.robot.ros1 import probe_master

    deadline = time.monotonic() + 20.0
    try:
        while True:
            try:
                probe_master(env["ROS_MASTER_URI"], timeout=1.0)
                break
            except RobotError:
                if master.poll() is not None or time.monotonic() > deadline:
                    raise
                time.sleep(0.1)
        env["_MASTER_PID"] = str(master.pid)
        yield env
    finally:
        _stop(master)


@pytest.fixture(scope="module")
def robot(ros_env: dict[str, str], tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    """The fake camera and the fake move_base running; the poses file."""
    poses = tmp_path_factory.mktemp("poses") / "poses.json"
    poses.write_text(json.dumps(POSES), encoding="utf-8")
    log = poses.parent
    procs = []
    try:
        for name, args in (
            ("fake_camera", [TOPIC]),
            ("fake_move_base", [str(poses), UNREACHABLE]),
        ):
            with open(log / f"{name}.log", "wb") as out:
                procs.append(
                    subprocess.Popen(
                        [sys.executable, str(NODES / f"{name}.py"), *args],
                        env=ros_env,
                        stdout=out,
                        stderr=subprocess.STDOUT,
                    )
                )
        yield poses
    finally:
        for proc in procs:
            _stop(proc)


def test_probe_master_answers_with_the_master_pid(ros_env: dict[str, str]) -> None:
    from ctxmem.robot.ros1 import probe_master

    assert probe_master(ros_env["ROS_MASTER_URI"]) == int(ros_env["_MASTER_PID"])


def test_connect_refuses_a_master_that_does_not_answer() -> None:
    from ctxmem.exceptions import RobotError
    from ctxmem.robot.ros1 import connect

    uri = f"http://127.0.0.1:{_free_port()}"  # nothing listens there
    with pytest.raises(RobotError, match=f"No ROS master answers at {uri}"):
        connect(uri, timeout=0.5)


def test_a_taught_household_patrols_two_days_over_ros(ros_env: dict[str, str], robot: Path) -> None:
    proc = subprocess.run(
        [sys.executable, str(NODES / "patrol_household.py"), str(robot), TOPIC],
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=90,
    )
    assert proc.returncode == 0, proc.stderr[-4000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])

    assert out["node"] == "/ctxmem_test"
    assert out["connect_again"] == "/ctxmem_test"  # one node per process, asked twice
    assert out["first_frame_shape"] == [2, 6, 3]  # bgr8 with padded rows, read as RGB
    assert out["taught"] == dict.fromkeys(POSES, 5)

    day1, day2 = out["days"]
    for record, day in ((day1, 1), (day2, 2)):
        assert record["day"] == day
        assert record["closed"] is True
        assert record["visited"] == ["kitchen", "home_office"]  # the dining area is unreachable
        assert record["failures"] == {"navigation_failed": 1}
    assert day1["missing"] is None  # the report comes every second day
    assert day2["missing"] == ["milk"]
    assert day2["in_storage"] == ["cereal"]  # the spare box was seen in storage
    assert day2["storage_seen"] == ["storage_space"]

    goals = out["goals"]
    tours = ["kitchen", "home_office", "dining_area"]
    assert [g[0] for g in goals] == [*tours, *tours, "storage_space"]
    for context, x, y, yaw, frame in goals:
        pose = POSES[context]
        assert (x, y, frame) == (pose["x"], pose["y"], "map")
        assert yaw == pytest.approx(pose["yaw"], abs=1e-9)

    assert out["timeout_result"] is False  # the goal ran past its time limit and was cancelled
    assert out["stop_result"] == [False]  # stop() preempted the goal in flight
    assert out["cmd_vel"] == [0.25, -0.5]
    assert out["cmd_vel_after_stop"] == [0.0, 0.0]
