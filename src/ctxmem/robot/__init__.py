"""The robot runtime: logical days from the wall clock, and the patrol loop on a real robot.

Nothing here imports a middleware: ROS and other bindings attach through small
protocols (a camera, a navigator, a perceiver), so this package imports with
numpy alone.
"""

from __future__ import annotations

from ctxmem.robot.clock import DEFAULT_DAY_CHANGE, Clock, catch_up, system_timezone
from ctxmem.robot.fetch_adapter import (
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

__all__: list[str] = [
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
    "Perceiver",
    "Pose",
    "as_perceiver",
    "catch_up",
    "install_stop_handlers",
    "load_poses",
    "merge_views",
    "system_timezone",
    "teach_context",
]
