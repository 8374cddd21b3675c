"""A fake household robot for the robot commands' tests, registered as ``--robot test-house``.

The world is the module's ``WORLD``: where the robot stands, what each context holds, and
whether the camera is dark (gives no frame). Frames carry the context they were taken in
(``Frame.data``) and the real UTC time; ``perceive`` names the objects of that context.
A navigator reaches every context but ``UNREACHABLE``; after ``WORLD["stop_after"]`` goals
it sends this process SIGINT (what a user's Ctrl-C does to ``ctxmem run``).
"""

from __future__ import annotations

import os
import signal
from datetime import UTC, datetime, timedelta
from typing import Any

import numpy as np

from ctxmem.encoding import Detection
from ctxmem.robot import Frame
from ctxmem.robot.runtime import RobotConnection, register_robot

NAME = "test-house"
UNREACHABLE = "dining_area"
HOUSE = {
    "kitchen": ["milk", "apple", "cereal"],
    "home_office": ["book", "stapler"],
    "dining_area": ["plate"],
    "storage_space": ["cereal"],
}
WORLD: dict[str, Any] = {}
IMAGE = np.zeros((2, 3, 3), dtype=np.uint8)


def reset() -> None:
    WORLD.clear()
    WORLD.update(
        at=None, objects={k: list(v) for k, v in HOUSE.items()}, dark=False, stop_after=None
    )
    WORLD["goals"] = []
    WORLD["connections"] = []


class Camera:
    def __init__(self) -> None:
        self.last = datetime.now(UTC)

    def frame(self, timeout: float) -> Frame | None:
        if WORLD["dark"]:
            return None
        self.last = max(datetime.now(UTC), self.last + timedelta(microseconds=1))
        image = WORLD.get("images", {}).get(WORLD["at"], IMAGE)  # pictures, when a test sets them
        return Frame(image, self.last, WORLD["at"])


class Navigator:
    def go_to(self, context: str) -> bool:
        WORLD["goals"].append(context)
        stop_after = WORLD["stop_after"]
        if stop_after is not None and len(WORLD["goals"]) >= stop_after:
            os.kill(os.getpid(), signal.SIGINT)
        if context == UNREACHABLE:
            return False
        WORLD["at"] = context
        return True


def perceive(frame: Frame) -> list[Detection]:
    return [Detection(name, 0.9) for name in WORLD["objects"].get(frame.data, [])]


def factory(poses: Any, **options: Any) -> RobotConnection:
    WORLD["connections"].append((None if poses is None else sorted(poses), options))
    return RobotConnection(Camera(), None if poses is None else Navigator())


def wrong_factory(poses: Any, **options: Any) -> Any:
    return Camera()  # not a RobotConnection


reset()
register_robot(NAME, factory, replace=True)
