"""The robot runtime: logical days from the wall clock, and the patrol loop on a real robot.

One program at a time drives a database's robot: :class:`DriverLock` (``ctxmem run``,
``patrol`` and ``replay`` hold it).

Nothing here imports a middleware: ROS and other bindings attach through small
protocols (a camera, a navigator, a perceiver), so this package imports with
numpy alone.
"""

from __future__ import annotations

from ctxmem.robot import fetch_adapter, runtime
from ctxmem.robot.clock import DEFAULT_DAY_CHANGE, Clock, catch_up, system_timezone
from ctxmem.robot.driver import DRIVER_SUFFIX, DriverLock, driver_lock_path
from ctxmem.robot.fetch_adapter import *  # noqa: F403  # the patrol loop and its protocols
from ctxmem.robot.runtime import *  # noqa: F403  # the connection, schedule and service

__all__: list[str] = [
    # logical days from the wall clock
    "DEFAULT_DAY_CHANGE",
    "Clock",
    "catch_up",
    "system_timezone",
    # one driver per database
    "DRIVER_SUFFIX",
    "DriverLock",
    "driver_lock_path",
    # the robot's connection, its schedule and the patrol service
    *runtime.__all__,
    # the patrol loop every robot shares, and what it needs of a robot
    *fetch_adapter.__all__,
]
