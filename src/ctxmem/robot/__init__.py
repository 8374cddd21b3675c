"""The robot runtime: logical days from the wall clock, and the patrol loop on a real robot.

Nothing here imports a middleware: ROS and other bindings attach through small
protocols (a camera, a navigator, a perceiver), so this package imports with
numpy alone.
"""

from __future__ import annotations

from ctxmem.robot.clock import DEFAULT_DAY_CHANGE, Clock, catch_up, system_timezone
from ctxmem.robot.fetch_adapter import (
    DEFAULT_CAMERA_TOPIC,
    FAILURE_KINDS,
    Camera,
    DayRecord,
    Frame,
    HeadControl,
    ManualControl,
    Navigator,
    PatrolLoop,
    Perceiver,
    Pose,
    as_perceiver,
    install_stop_handlers,
    load_poses,
    merge_views,
    teach_context,
)
from ctxmem.robot.runtime import (
    PatrolSchedule,
    PatrolService,
    RobotConnection,
    RoundRecord,
    available_robots,
    connect_robot,
    database_clock,
    keep_clock,
    patrol_now,
    register_robot,
)

__all__: list[str] = [
    "DEFAULT_CAMERA_TOPIC",
    "DEFAULT_DAY_CHANGE",
    "FAILURE_KINDS",
    "Camera",
    "Clock",
    "DayRecord",
    "Frame",
    "HeadControl",
    "ManualControl",
    "Navigator",
    "PatrolLoop",
    "PatrolSchedule",
    "PatrolService",
    "Perceiver",
    "Pose",
    "RobotConnection",
    "RoundRecord",
    "as_perceiver",
    "available_robots",
    "catch_up",
    "connect_robot",
    "database_clock",
    "install_stop_handlers",
    "keep_clock",
    "load_poses",
    "merge_views",
    "patrol_now",
    "register_robot",
    "system_timezone",
    "teach_context",
]
