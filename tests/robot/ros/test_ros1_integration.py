"""The ROS 1 binding against a real ROS master, a fake camera and a fake move_base.

Each node is its own process (a process has one ROS node): a master on a free loopback port,
the fake head camera and the fake ``move_base`` of ``nodes/`` (fixtures of ``conftest.py``), and
the robot's side (``nodes/patrol_household.py``), which teaches a household and patrols two days.
"""

from __future__ import annotations

import importlib.util
import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from tests.robot.ros.conftest import NODES, POSES, TOPIC, free_port

from ctxmem.robot.ros1 import APT_COMMAND

pytestmark = pytest.mark.skipif(
    importlib.util.find_spec("rospy") is None or shutil.which("rosmaster") is None,
    reason=(
        "ROS 1 is not installed here (rospy is not importable, or rosmaster is not on PATH). "
        f"CI installs it: {APT_COMMAND}, and links its modules into the venv (docs/robot.md)."
    ),
)


def test_probe_master_answers_with_the_master_pid(ros_env: dict[str, str]) -> None:
    from ctxmem.robot.ros1 import probe_master

    assert probe_master(ros_env["ROS_MASTER_URI"]) == int(ros_env["_MASTER_PID"])


def test_connect_refuses_a_master_that_does_not_answer() -> None:
    from ctxmem.exceptions import RobotError
    from ctxmem.robot.ros1 import connect

    uri = f"http://127.0.0.1:{free_port()}"  # nothing listens there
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
