"""The robot's side of the ROS 1 integration test: teach a household, patrol two days.

Runs in its own process (a process has one ROS node). Teaches each context from the fake
camera, learns, finishes the milk and the cereal box, patrols days 1 and 2 through
``move_base`` with :class:`~ctxmem.robot.PatrolLoop`, then checks a time-out, ``stop()``
and ``drive``. Prints one JSON object on its last line.

Usage: python patrol_household.py POSES_JSON CAMERA_TOPIC
"""

from __future__ import annotations

import json
import sys
import threading
import time
from typing import Any

import rospy
from fake_world import HOUSE, VOCABULARY, perceive  # this folder is the script's path[0]

from ctxmem.reasoning.patrol import ScheduledPatrol
from ctxmem.robot import PatrolLoop, Pose, load_poses, teach_context
from ctxmem.robot.ros1 import MoveBaseNavigator, RosCamera, connect, ros_now
from ctxmem.runtime import GroceryReminder


def main() -> None:
    poses_path, topic = sys.argv[1], sys.argv[2]
    out: dict[str, Any] = {"node": connect(node_name="ctxmem_test")}
    out["connect_again"] = connect(node_name="ctxmem_test")
    rospy.set_param("/fake_world/vocabulary", VOCABULARY)
    rospy.set_param("/fake_world/objects", HOUSE)
    camera = RosCamera(topic)
    navigator = MoveBaseNavigator(poses_path, timeout=10.0)
    first = camera.frame(10.0)
    out["first_frame_shape"] = None if first is None else list(first.image.shape)

    reminder = GroceryReminder(reasoner="probabilistic")
    taught = {}
    for context in HOUSE:  # the user walks the robot to each context
        rospy.set_param("/fake_robot/at", context)
        camera.frame(2.0)  # let a frame of the new place through
        taught[context] = teach_context(reminder, camera, perceive, context, views=5)
    reminder.learn_contexts()
    out["taught"] = taught

    # The milk is finished and the cereal box is empty; a spare box stays in storage.
    rospy.set_param("/fake_world/objects", {**HOUSE, "kitchen": ["apple"]})
    loop = PatrolLoop(
        reminder,
        camera,
        navigator,
        perceive,
        ScheduledPatrol(["kitchen", "home_office", "dining_area"]),
        visits_per_day=3,
        frames=2,
        settle=0.2,
        now=ros_now,
    )
    out["days"] = [
        {
            "day": r.day,
            "visited": r.visited,
            "failures": r.failures,
            "storage_seen": r.storage_seen,
            "closed": r.closed,
            "missing": None if r.report is None else list(r.report.missing),
            "in_storage": None if r.report is None else list(r.report.in_storage),
        }
        for r in loop.run([1, 2])
    ]
    out["goals"] = rospy.get_param("/fake_robot/goals")

    # A place the fake move_base never reaches: the goal times out and is cancelled.
    far = {**load_poses(poses_path), "garage": Pose(9.0, 9.0, 0.5)}
    slow = MoveBaseNavigator(far, timeout=0.5)
    out["timeout_result"] = slow.go_to("garage")
    # stop() from another thread (the GUI's stop button) cancels a goal in flight.
    patient = MoveBaseNavigator(far, timeout=30.0)
    result: list[bool] = []
    sent = len(rospy.get_param("/fake_robot/goals"))
    worker = threading.Thread(target=lambda: result.append(patient.go_to("garage")))
    worker.start()
    deadline = time.monotonic() + 20.0
    while len(rospy.get_param("/fake_robot/goals")) == sent and time.monotonic() < deadline:
        time.sleep(0.05)  # until the fake move_base works on the goal
    patient.stop()
    worker.join(20.0)
    out["stop_result"] = result
    # Manual driving reaches /cmd_vel (a publisher needs a moment to connect).
    deadline = time.monotonic() + 10.0
    seen = None
    while time.monotonic() < deadline and seen != [0.25, -0.5]:
        navigator.drive(0.25, -0.5)
        time.sleep(0.1)
        seen = rospy.get_param("/fake_robot/cmd_vel", None)
    out["cmd_vel"] = seen
    navigator.stop()
    time.sleep(0.3)
    out["cmd_vel_after_stop"] = rospy.get_param("/fake_robot/cmd_vel", None)
    camera.close()
    print(json.dumps(out))
    sys.stdout.flush()
    rospy.signal_shutdown("done")


if __name__ == "__main__":
    main()
