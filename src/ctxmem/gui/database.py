"""The GUI on a database file: :class:`DatabaseBackend`, with a robot or without.

It serves the database a patrol (``ctxmem run``) may be writing at the same time:
the base's poller applies what other processes recorded every half second, so the
page shows it within a second or two. A robot
(:class:`~ctxmem.robot.runtime.RobotConnection`) is optional: its camera gives the
pictures and teaching views, its navigator moves it, a navigator with ``drive``
and ``stop`` (:class:`~ctxmem.robot.fetch_adapter.ManualControl`) is driven by
hand. Without one, teaching needs an uploaded photo and the robot's buttons are
disabled.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Mapping
from datetime import UTC, datetime
from typing import Any

from ctxmem._validation import check_number, must
from ctxmem.encoding import Detection
from ctxmem.exceptions import RobotError, ValidationError
from ctxmem.gui.base import Backend, BusyError, Shot, no_robot
from ctxmem.robot.fetch_adapter import Frame, ManualControl
from ctxmem.robot.runtime import RobotConnection
from ctxmem.runtime import GroceryReminder

__all__ = ["DatabaseBackend"]

logger = logging.getLogger("ctxmem.gui")


class DatabaseBackend(Backend):
    """The GUI on a database file, with a robot or without.

    Parameters
    ----------
    db : str or os.PathLike
        The database (created if absent, as ``ctxmem teach`` does).
    robot : RobotConnection, optional
        The robot: its camera gives the pictures and teaching views; its
        navigator (when poses were given) moves it; a navigator with ``drive``
        and ``stop`` (:class:`~ctxmem.robot.fetch_adapter.ManualControl`) is
        driven by hand. The backend closes it in :meth:`close`.
    perceiver : callable or PerceptionPipeline, optional
        Frames and photos to detections.
    frame_timeout : float, default 1.0
        Seconds to wait for a camera frame.
    poll_interval : float, default 0.5
    params : mapping, optional
        :class:`~ctxmem.runtime.GroceryReminder`'s parameters for a new database
        (``reasoner``, ``storage``…); an existing one must have been made with
        the same ones.

    Raises
    ------
    StoreError
        The file is not a ctxmem database (nothing is written to it), or was made
        with other ``params``.
    """

    mode = "database"

    def __init__(
        self,
        db: Any,
        *,
        robot: RobotConnection | None = None,
        perceiver: Any = None,
        frame_timeout: float = 1.0,
        poll_interval: float = 0.5,
        params: Mapping[str, Any] | None = None,
    ) -> None:
        owner = "DatabaseBackend"
        if robot is not None and not isinstance(robot, RobotConnection):
            raise ValidationError(must("robot", owner, "a RobotConnection or None", robot))
        self.frame_timeout = check_number(frame_timeout, "frame_timeout", owner, low=0.0)
        reminder = GroceryReminder.open(db, **dict(params or {}))
        try:
            super().__init__(reminder, perceiver=perceiver, poll_interval=poll_interval)
        except BaseException:
            reminder.close()
            raise
        self.robot = robot
        self._robot_lock = threading.Lock()
        self._at: str | None = None
        self._moving = False
        self._driving = False

    def close(self) -> None:
        """As :meth:`Backend.close`, and release the robot."""
        super().close()
        robot, self.robot = self.robot, None
        if robot is not None:
            robot.close()

    # -- the camera -----------------------------------------------------------------------
    def _frame(self) -> Frame:
        if self.robot is None:
            raise no_robot()
        frame = self.robot.camera.frame(self.frame_timeout)
        if not isinstance(frame, Frame):
            raise RobotError(
                f"The robot's camera gave no picture within {self.frame_timeout:g} s; "
                "check that it is switched on, then try again."
            )
        return frame

    def _view_from_camera(self, context: str) -> tuple[list[Detection], Shot]:
        frame = self._frame()
        dets = self._perceive(frame)
        return dets, Shot(frame.image, dets, context, frame.timestamp, "camera")

    def _fresh_shot(self) -> Shot | None:
        shot = self._shot
        if self.robot is None:
            return shot
        now = datetime.now(UTC)
        if shot is not None and (now - shot.time).total_seconds() < 1.0:
            return shot
        try:
            frame = self._frame()
        except RobotError:
            return shot
        dets: list[Detection] = []
        if self.perceiver is not None:
            try:
                dets = self._perceive(frame)
            except Exception:  # a picture without boxes beats no picture
                logger.warning("perception of the camera frame failed", exc_info=True)
        self._shot = Shot(frame.image, dets, self._at, datetime.now(UTC), "camera")
        return self._shot

    # -- the robot ------------------------------------------------------------------------
    def robot_state(self) -> dict[str, Any]:
        robot = self.robot
        navigator = None if robot is None else robot.navigator
        return {
            "connected": robot is not None,
            "can_move": navigator is not None,
            "can_drive": isinstance(navigator, ManualControl),
            "at": self._at,
            "busy": self._moving or self._driving,
        }

    def _navigator(self) -> Any:
        if self.robot is None:
            raise no_robot()
        if self.robot.navigator is None:
            raise RobotError(
                "The robot cannot be moved from here: start 'ctxmem serve' with '--poses FILE' "
                "(where each place is) to use these buttons."
            )
        return self.robot.navigator

    def goto(self, context: str) -> dict[str, Any]:
        navigator = self._navigator()
        context = self._check_goto(context)
        if not self._robot_lock.acquire(blocking=False):
            raise BusyError("The robot is already on its way; wait, or press STOP.")
        try:
            self._moving, self._at = True, None
            self.events.publish("robot", {"at": None, "busy": True, "going_to": context})
            try:
                arrived = bool(navigator.go_to(context))
            except TimeoutError:
                arrived = False
            except Exception as e:
                raise RobotError(f"The robot could not drive to {context!r}: {e}") from e
            finally:
                self._moving = False
            self._at = context if arrived else None
            self._shot = None if arrived else self._shot
        finally:
            self._robot_lock.release()
            self.events.publish("robot", {"at": self._at, "busy": self._driving})
        return {"arrived": arrived, "at": self._at}

    def drive(self, linear: float, angular: float) -> dict[str, Any]:
        navigator = self._navigator()
        lin, ang = self._check_speeds(linear, angular)
        if not isinstance(navigator, ManualControl):
            raise RobotError("This robot cannot be driven by hand (its binding has no drive).")
        try:
            navigator.drive(lin, ang)
        except Exception as e:
            raise RobotError(f"The robot did not take the drive command: {e}") from e
        self._driving = lin != 0.0 or ang != 0.0
        if self._driving:
            self._at = None
        self.events.publish("robot", {"at": self._at, "busy": self._driving or self._moving})
        return {"ok": True}

    def stop(self) -> dict[str, Any]:
        navigator = self._navigator()
        if isinstance(navigator, ManualControl):
            try:
                navigator.stop()
            except Exception as e:
                raise RobotError(f"The robot did not take the stop command: {e}") from e
        self._driving = False
        self.events.publish("robot", {"at": self._at, "busy": self._moving})
        return {"ok": True}
