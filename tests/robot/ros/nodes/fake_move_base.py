"""A fake move_base action server over a poses file, with one unreachable context.

A goal at a context's pose takes a short drive, during which ``/fake_robot/at`` is ``""``
(moving), and then succeeds with ``/fake_robot/at`` set to the context. A goal at the
unreachable context is aborted; a goal at any other place drives until it is preempted.
A goal outside the ``map`` frame is aborted. Each goal is appended to ``/fake_robot/goals``
as ``[context or "", x, y, yaw, frame]``; the last ``/cmd_vel`` is kept in
``/fake_robot/cmd_vel`` as ``[linear.x, angular.z]``.

Usage: python fake_move_base.py POSES_JSON UNREACHABLE_CONTEXT
"""

from __future__ import annotations

import json
import math
import sys

import actionlib
import rospy
from geometry_msgs.msg import Twist
from move_base_msgs.msg import MoveBaseAction

DRIVE = 0.3  # seconds a reachable goal takes


def main() -> None:
    with open(sys.argv[1], encoding="utf-8") as f:
        poses = json.load(f)
    unreachable = sys.argv[2]
    rospy.init_node("fake_move_base")
    rospy.set_param("/fake_robot/goals", [])

    def on_cmd_vel(msg: Twist) -> None:
        rospy.set_param("/fake_robot/cmd_vel", [msg.linear.x, msg.angular.z])

    rospy.Subscriber("/cmd_vel", Twist, on_cmd_vel, queue_size=10)

    def execute(goal: object) -> None:
        target = goal.target_pose  # type: ignore[attr-defined]
        x, y = target.pose.position.x, target.pose.position.y
        q = target.pose.orientation
        yaw = 2.0 * math.atan2(q.z, q.w)
        frame = target.header.frame_id
        context = next(
            (
                name
                for name, p in poses.items()
                if math.isclose(p["x"], x, abs_tol=1e-6) and math.isclose(p["y"], y, abs_tol=1e-6)
            ),
            "",
        )
        rospy.set_param(
            "/fake_robot/goals",
            [*rospy.get_param("/fake_robot/goals"), [context, x, y, yaw, frame]],
        )
        rospy.set_param("/fake_robot/at", "")  # moving
        if frame != "map":
            server.set_aborted(text=f"unknown frame {frame!r}")
            return
        if context == unreachable:
            rospy.sleep(0.05)
            server.set_aborted(text=f"no path to {context}")
            return
        end = rospy.Time.now() + rospy.Duration.from_sec(DRIVE if context else 3600.0)
        while rospy.Time.now() < end:
            if server.is_preempt_requested() or rospy.is_shutdown():
                server.set_preempted(text="cancelled")
                return
            rospy.sleep(0.02)
        rospy.set_param("/fake_robot/at", context)
        server.set_succeeded()

    server = actionlib.SimpleActionServer("move_base", MoveBaseAction, execute, auto_start=False)
    server.start()
    rospy.spin()


if __name__ == "__main__":
    main()
