"""What the ROS 1 tests share: a master on a free loopback port, the fake camera and move_base.

Each fixture lives for one test module: a module gets its own master and its own fakes, so
the world one module sets in ROS parameters never leaks into another.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

NODES = Path(__file__).parent / "nodes"
TOPIC = "/head_camera/rgb/image_raw"
POSES = {
    "kitchen": {"x": 1.5, "y": -0.2, "yaw": 3.14},
    "home_office": {"x": 4.0, "y": 2.0, "yaw": 1.57},
    "dining_area": {"x": 2.5, "y": 5.0, "yaw": 0.0},
    "storage_space": {"x": 0.3, "y": 3.1, "yaw": -1.0, "frame": "map"},
}
UNREACHABLE = "dining_area"


def free_port() -> int:
    """A loopback TCP port nothing listens on (now)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def stop(proc: subprocess.Popen[bytes]) -> None:
    """SIGINT ``proc`` (how ROS nodes end), then kill it if it lingers."""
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
    port = free_port()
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
        stop(master)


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
            stop(proc)
