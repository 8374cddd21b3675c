"""The patrol loop on a robot, through small middleware-free protocols.

A robot plugs into ctxmem through three things:

- a :class:`Camera` whose ``frame(timeout)`` returns the latest RGB
  :class:`Frame` (``H × W × 3`` ``uint8`` with a timezone-aware timestamp) or
  ``None`` after ``timeout`` seconds;
- a :class:`Navigator` whose ``go_to(context)`` drives to the named pose of a
  context and returns whether it arrived (optionally also :class:`HeadControl`
  to point the head, and :class:`ManualControl` for driving by hand);
- a :class:`Perceiver`: any callable ``frame -> detections`` (or a
  :class:`~ctxmem.perception.pipeline.PerceptionPipeline`, whose ``detect`` is
  applied to the frame's image).

:class:`PatrolLoop` drives a :class:`~ctxmem.runtime.GroceryReminder` with
them: each day's visits go where the patrol policy says, each visit takes a
few frames once the robot has arrived and the camera has settled, and at
report time the robot looks into the storage contexts. Failures are logged,
counted in the day's :class:`DayRecord` and skipped. The simulator's robot
(:mod:`ctxmem.sim.robot`) is this same loop with a simulated camera and
navigator. Nothing here imports ROS; a binding implements the protocols.
"""

from __future__ import annotations

import json
import logging
import math
import os
import signal
import threading
import types
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime, timedelta
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np

from ctxmem._validation import (
    check_bool,
    check_int,
    check_number,
    check_rgb_array,
    describe,
    must,
)
from ctxmem.encoding import Detection
from ctxmem.exceptions import UnknownContextError, ValidationError
from ctxmem.predict import MissingReport
from ctxmem.reasoning.patrol import PatrolPolicy, make_patrol
from ctxmem.robot.clock import Clock, days_to_close
from ctxmem.runtime import GroceryReminder

__all__ = [
    "DEFAULT_CAMERA_TOPIC",
    "FAILURE_KINDS",
    "Camera",
    "DayRecord",
    "Frame",
    "HeadControl",
    "ManualControl",
    "Navigator",
    "PatrolLoop",
    "Perceiver",
    "Pose",
    "as_perceiver",
    "install_stop_handlers",
    "load_poses",
    "merge_views",
    "teach_context",
]

logger = logging.getLogger("ctxmem.robot")

#: The Fetch's head camera: the topic the ROS binding and bag replay read by default.
DEFAULT_CAMERA_TOPIC = "/head_camera/rgb/image_raw"

#: The kinds of failure a :class:`DayRecord` counts.
FAILURE_KINDS = (
    "navigation_failed",  # go_to returned False
    "navigation_timeout",  # go_to raised TimeoutError
    "navigation_error",  # go_to raised anything else
    "head_failed",  # point_head returned False or raised (the visit goes on)
    "no_frame",  # the camera gave no frame within the timeout (or raised)
    "moving_frame",  # a frame taken before arrival + settle time: dropped
    "stale_frame",  # a frame not newer than the previous one of the visit: dropped
    "perception_error",  # the perceiver raised or returned something other than detections
)


# -- frames and protocols ----------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Frame:
    """One camera image (frames compare by identity: their images are arrays).

    Parameters
    ----------
    image : numpy.ndarray
        RGB, shape ``(H, W, 3)``, dtype ``uint8``, ``H, W >= 1``.
    timestamp : datetime.datetime
        When it was taken; timezone-aware.
    data : object, optional
        Anything the camera attaches (the simulator's camera carries its
        detections here).

    Raises
    ------
    ShapeError
        ``image`` is not an ``(H, W, 3)`` ``uint8`` array.
    ValidationError
        ``timestamp`` is not a timezone-aware datetime.
    """

    image: np.ndarray[Any, Any]
    timestamp: datetime
    data: Any = None

    def __post_init__(self) -> None:
        check_rgb_array(self.image, "Frame")
        ts = self.timestamp
        if not isinstance(ts, datetime) or ts.tzinfo is None or ts.utcoffset() is None:
            raise ValidationError(must("timestamp", "Frame", "a timezone-aware datetime", ts))


@runtime_checkable
class Camera(Protocol):
    """A camera: the latest frame, or ``None`` when none came within ``timeout`` seconds."""

    def frame(self, timeout: float) -> Frame | None:
        """The latest frame, or ``None`` after ``timeout`` seconds."""
        ...


@runtime_checkable
class Navigator(Protocol):
    """Drives the robot to a context's named pose.

    ``go_to`` blocks until the robot arrived (``True``) or gave up (``False``);
    it enforces its own time limit and may raise :class:`TimeoutError` when it
    runs out.
    """

    def go_to(self, context: str) -> bool:
        """Drive to ``context``; whether the robot arrived."""
        ...


@runtime_checkable
class HeadControl(Protocol):
    """Optional for a navigator: point the head (camera) at what a context shows."""

    def point_head(self, target: str) -> bool:
        """Point the head at ``target`` (a context name); whether it worked."""
        ...


@runtime_checkable
class ManualControl(Protocol):
    """Optional for a navigator: driving by hand (the GUI's arrows)."""

    def drive(self, linear: float, angular: float) -> None:
        """Drive at ``linear`` m/s and ``angular`` rad/s until the next call or stop."""
        ...

    def stop(self) -> None:
        """Stop at once."""
        ...


class Perceiver(Protocol):
    """Frame to detections: the perception pipeline, or any callable."""

    def __call__(self, frame: Frame) -> Sequence[Detection]:
        """The detections of ``frame``."""
        ...


def as_perceiver(perceiver: Any) -> Perceiver:
    """``perceiver`` as a callable ``frame -> detections``.

    An object with a ``detect(image)`` method (a
    :class:`~ctxmem.perception.pipeline.PerceptionPipeline`) is applied to the
    frame's image; any other callable is used as it is.

    Raises
    ------
    ValidationError
        ``perceiver`` has no ``detect`` method and is not callable.
    """
    detect = getattr(perceiver, "detect", None)
    if callable(detect):

        def perceive(frame: Frame) -> Sequence[Detection]:
            result: Sequence[Detection] = detect(frame.image)
            return result

        return perceive
    if callable(perceiver):
        return perceiver  # type: ignore[no-any-return]
    raise ValidationError(
        must(
            "perceiver",
            "as_perceiver",
            "a callable frame -> detections, or an object with a detect(image) method",
            perceiver,
        )
    )


# -- poses -------------------------------------------------------------------------------
@dataclass(frozen=True)
class Pose:
    """Where the robot stands to see a context: ``x``, ``y`` (metres), ``yaw`` (radians)."""

    x: float
    y: float
    yaw: float
    frame: str = "map"


_POSE_KEYS = ("x", "y", "yaw", "frame")


def _read_mapping(path: Path) -> Any:
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as e:
        raise ValidationError(
            must("path", "load_poses", "a readable poses file", str(path)) + f" ({e.strerror or e})"
        ) from None
    except UnicodeDecodeError:
        raise ValidationError(must("path", "load_poses", "a UTF-8 text file", str(path))) from None
    if path.suffix.lower() in (".yaml", ".yml"):
        try:
            import yaml  # type: ignore[import-untyped]
        except ImportError:
            from ctxmem.exceptions import MissingDependencyError

            raise MissingDependencyError(
                f"The poses file {str(path)!r} is YAML, which needs PyYAML "
                "(pip install pyyaml); or write it as JSON."
            ) from None
        try:
            return yaml.safe_load(text)
        except yaml.YAMLError as e:
            raise ValidationError(f"The poses file {str(path)!r} is not valid YAML: {e}") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as e:
        raise ValidationError(
            f"The poses file {str(path)!r} is not valid JSON: {e.msg} "
            f"(line {e.lineno}, column {e.colno})."
        ) from None


def load_poses(
    path: str | os.PathLike[str], contexts: Iterable[str] | None = None
) -> dict[str, Pose]:
    """The named pose of each context, from a JSON (or, with PyYAML, YAML) file.

    The file is one object mapping each context to its pose::

        {"kitchen": {"x": 1.5, "y": -0.2, "yaw": 3.14},
         "pantry":  {"x": 4.0, "y": 2.0, "yaw": 1.57, "frame": "map"}}

    ``x`` and ``y`` are metres and ``yaw`` radians, in ``frame`` (default
    ``"map"``); no other keys are allowed.

    Parameters
    ----------
    path : str or path-like
        The file; ``.yaml``/``.yml`` is read as YAML, anything else as JSON.
    contexts : iterable of str, optional
        The robot's contexts: every key must be one of them and each must have a pose.

    Raises
    ------
    ValidationError
        The file cannot be read or parsed, or a pose is malformed (the message
        names the file, the key and the value).
    UnknownContextError
        A key is not one of ``contexts``, or one of ``contexts`` has no pose.
    """
    p = Path(os.fspath(path))
    owner = f"the poses file {str(p)!r}"
    raw = _read_mapping(p)
    if not isinstance(raw, dict) or not raw:
        raise ValidationError(
            must("poses", owner, "an object mapping each context to its pose", raw)
        )
    known = None if contexts is None else tuple(contexts)
    poses: dict[str, Pose] = {}
    for name, value in raw.items():
        if not isinstance(name, str) or not name.strip():
            raise ValidationError(must("context name", owner, "a non-blank string", name))
        if known is not None and name not in known:
            shown = ", ".join(repr(c) for c in known)
            raise UnknownContextError(must(name, owner, f"one of the contexts {{{shown}}}", name))
        if not isinstance(value, dict):
            raise ValidationError(
                must(name, owner, "an object with 'x', 'y', 'yaw' (and optional 'frame')", value)
            )
        extra = sorted(str(k) for k in value if k not in _POSE_KEYS)
        if extra:
            raise ValidationError(
                must(f"{name}.{extra[0]}", owner, "absent (a pose has x, y, yaw, frame)", extra[0])
            )
        nums = []
        for k in ("x", "y", "yaw"):
            v = value.get(k)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise ValidationError(must(f"{name}.{k}", owner, "a finite number", v))
            nums.append(float(v))
        frame = value.get("frame", "map")
        if not isinstance(frame, str) or not frame.strip():
            raise ValidationError(must(f"{name}.frame", owner, "a non-blank string", frame))
        poses[name] = Pose(nums[0], nums[1], nums[2], frame)
    if known is not None:
        missing = [c for c in known if c not in poses]
        if missing:
            raise UnknownContextError(
                must("poses", owner, f"a pose for every context (none for {missing[0]!r})", raw)
            )
    return poses


# -- views -------------------------------------------------------------------------------
def merge_views(frames: Sequence[Sequence[Detection]]) -> list[Detection]:
    """One view from the detections of several frames of one visit.

    Each label is taken from the frame where it is seen with the highest
    confidence (the earliest on ties), with all of that frame's detections of
    the label; the order is the frames' order. One frame is returned as it is.
    """
    if len(frames) == 1:
        return list(frames[0])
    best: dict[str, tuple[float, int]] = {}
    for i, dets in enumerate(frames):
        for d in dets:
            if d.label not in best or d.confidence > best[d.label][0]:
                best[d.label] = (d.confidence, i)
    return [d for i, dets in enumerate(frames) for d in dets if best[d.label][1] == i]


class _Labels:
    """The labels of detections for the log, ``milk (0.90), apple (0.80)`` or ``nothing``.

    Formatted only when a record is written: the simulator runs this loop with the log off.
    """

    __slots__ = ("detections",)

    def __init__(self, detections: Sequence[Detection]) -> None:
        self.detections = detections

    def __str__(self) -> str:
        return ", ".join(f"{d.label} ({d.confidence:.2f})" for d in self.detections) or "nothing"


def _detections(value: Any) -> list[Detection] | None:
    if isinstance(value, str | bytes) or not isinstance(value, Sequence | list | tuple):
        return None
    out = list(value)
    for d in out:
        if (
            not isinstance(d, Detection)
            or not isinstance(d.label, str)
            or not d.label.strip()
            or isinstance(d.confidence, bool)
            or not isinstance(d.confidence, int | float)
            or not 0.0 <= d.confidence <= 1.0
        ):
            return None
    return out


# -- the day's record --------------------------------------------------------------------
@dataclass
class DayRecord:
    """What happened on one patrol day.

    Attributes
    ----------
    day : int
        The logical day.
    visits_planned : int
        Visits the day's budget allowed.
    visits_done : int
        Visits that were observed (at least one good frame perceived).
    visited : list of str
        The contexts of the observed visits, in order.
    frames : int
        Frames perceived and used (patrol and storage).
    failures : dict of str to int
        How often each kind of :data:`FAILURE_KINDS` happened (only those that did).
    storage_seen : list of str
        Storage contexts seen at report time.
    report : MissingReport or None
        The day's report, when the short-term memory was processed.
    closed : bool
        Whether the day was closed (``end_day``); ``False`` when stopped first.
    stopped : bool
        Whether a stop request cut the day short.
    """

    day: int
    visits_planned: int = 0
    visits_done: int = 0
    visited: list[str] = field(default_factory=list)
    frames: int = 0
    failures: dict[str, int] = field(default_factory=dict)
    storage_seen: list[str] = field(default_factory=list)
    report: MissingReport | None = None
    closed: bool = False
    stopped: bool = False

    def fail(self, kind: str) -> None:
        """Count one failure of ``kind``."""
        self.failures[kind] = self.failures.get(kind, 0) + 1


# -- the loop ----------------------------------------------------------------------------
def _utc_now() -> datetime:
    return datetime.now(UTC)


class PatrolLoop:
    """The robot's patrol: visits, views, and storage checks at report time.

    Parameters
    ----------
    reminder : GroceryReminder
        A taught and learned reminder (durable or in memory).
    camera : Camera
    navigator : Navigator
    perceiver : Perceiver or PerceptionPipeline
        See :func:`as_perceiver`.
    patrol : PatrolPolicy or str, default "random"
        The policy choosing each visit, or a registered policy name.
    visits_per_day : int, default 3
    frames : int, default 1
        Good frames taken per visit; they make one view (:func:`merge_views`).
    settle : float, default 1.0
        Seconds to wait after arrival before a frame counts.
    frame_timeout : float, default 2.0
        Seconds handed to ``camera.frame``.
    frame_tries : int, optional
        Frames asked for per visit at most (default ``2 * frames``).
    rng : numpy.random.Generator or int, optional
        The patrol policy's randomness (an int seeds a new generator).
    stop : threading.Event, optional
        Set it to stop the loop between two steps (a new one by default).
    sleep : callable, optional
        ``sleep(seconds)``; default waits on ``stop`` (so a stop ends the wait).
    now : callable, optional
        The clock, returning an aware datetime (default UTC now): the arrival time.
    storage_camera : Camera, optional
        The camera for storage checks (default ``camera``).
    """

    def __init__(
        self,
        reminder: GroceryReminder,
        camera: Camera,
        navigator: Navigator,
        perceiver: Any,
        patrol: PatrolPolicy | str = "random",
        *,
        visits_per_day: int = 3,
        frames: int = 1,
        settle: float = 1.0,
        frame_timeout: float = 2.0,
        frame_tries: int | None = None,
        rng: np.random.Generator | int | None = None,
        stop: threading.Event | None = None,
        sleep: Callable[[float], Any] | None = None,
        now: Callable[[], datetime] | None = None,
        storage_camera: Camera | None = None,
    ) -> None:
        owner = "PatrolLoop"
        if not isinstance(reminder, GroceryReminder):
            raise ValidationError(must("reminder", owner, "a GroceryReminder", reminder))
        for name, obj, proto in (
            ("camera", camera, Camera),
            ("navigator", navigator, Navigator),
        ):
            if not isinstance(obj, proto):
                raise ValidationError(
                    must(name, owner, f"an object with the {proto.__name__} methods", obj)
                )
        if storage_camera is not None and not isinstance(storage_camera, Camera):
            raise ValidationError(
                must(
                    "storage_camera",
                    owner,
                    "None or an object with a frame(timeout)",
                    storage_camera,
                )
            )
        self.perceiver = as_perceiver(perceiver)
        self.patrol = make_patrol(patrol) if isinstance(patrol, str) else patrol
        if not isinstance(self.patrol, PatrolPolicy):
            raise ValidationError(must("patrol", owner, "a patrol policy or its name", patrol))
        self.visits_per_day = check_int(visits_per_day, "visits_per_day", owner, low=0)
        self.frames = check_int(frames, "frames", owner, low=1)
        self.settle = check_number(settle, "settle", owner, low=0.0)
        self.frame_timeout = check_number(frame_timeout, "frame_timeout", owner, low=0.0)
        self.frame_tries = (
            2 * self.frames
            if frame_tries is None
            else check_int(frame_tries, "frame_tries", owner, low=self.frames)
        )
        if rng is None or (isinstance(rng, int) and not isinstance(rng, bool)):
            rng = np.random.default_rng(rng)
        if not isinstance(rng, np.random.Generator):
            raise ValidationError(must("rng", owner, "a numpy Generator, an int or None", rng))
        if stop is not None and not isinstance(stop, threading.Event):
            raise ValidationError(must("stop", owner, "a threading.Event or None", stop))
        self.reminder = reminder
        self.camera = camera
        self.storage_camera = camera if storage_camera is None else storage_camera
        self.navigator = navigator
        self.rng = rng
        self.stop = threading.Event() if stop is None else stop
        self.sleep: Callable[[float], Any] = self.stop.wait if sleep is None else sleep
        self.now: Callable[[], datetime] = _utc_now if now is None else now
        self.records: list[DayRecord] = []  # every day closed or stopped, in order
        self._open: DayRecord | None = None

    # -- one visit -----------------------------------------------------------------------
    def _arrive(self, context: str, record: DayRecord) -> datetime | None:
        """Drive to ``context``; the time from which frames count, or None."""
        logger.info("going to %r", context)
        try:
            arrived = self.navigator.go_to(context)
        except TimeoutError:
            logger.warning("navigation to %r timed out", context)
            record.fail("navigation_timeout")
            return None
        except Exception:
            logger.warning("navigation to %r failed with an error", context, exc_info=True)
            record.fail("navigation_error")
            return None
        if not arrived:
            logger.warning("navigation to %r failed", context)
            record.fail("navigation_failed")
            return None
        logger.info("arrived at %r", context)
        since = self.now() + timedelta(seconds=self.settle)
        if isinstance(self.navigator, HeadControl):
            try:
                ok = self.navigator.point_head(context)
            except Exception:
                logger.warning("pointing the head at %r raised", context, exc_info=True)
                ok = False
            if ok is False:
                record.fail("head_failed")
        if self.settle > 0:
            self.sleep(self.settle)
        return since

    def look(
        self, context: str, record: DayRecord | None = None, camera: Camera | None = None
    ) -> list[Detection] | None:
        """Visit ``context`` and return its view, or ``None`` when it could not be seen.

        Nothing is observed. Failures are counted in ``record`` when one is
        given; ``camera`` defaults to the patrol camera.
        """
        if not isinstance(context, str) or not context.strip():
            raise ValidationError(must("context", "PatrolLoop.look", "a non-blank string", context))
        if record is None:
            record = DayRecord(-1)
        since = self._arrive(context, record)
        if since is None:
            return None
        cam = self.camera if camera is None else camera
        views: list[list[Detection]] = []
        last: datetime | None = None
        for _ in range(self.frame_tries):
            if len(views) == self.frames or self.stop.is_set():
                break
            try:
                frame = cam.frame(self.frame_timeout)
            except Exception:
                logger.warning("the camera raised at %r", context, exc_info=True)
                frame = None
            if not isinstance(frame, Frame):
                if frame is not None:
                    logger.warning("the camera returned %s, not a Frame", describe(frame))
                record.fail("no_frame")
                continue
            if frame.timestamp < since:
                logger.debug("a frame of %s dropped: taken before %s", frame.timestamp, since)
                record.fail("moving_frame")  # taken on the way, or before the camera settled
                continue
            if last is not None and frame.timestamp <= last:
                logger.debug("a frame of %s dropped: not newer than the last", frame.timestamp)
                record.fail("stale_frame")
                continue
            last = frame.timestamp
            logger.info("frame of %r taken at %s", context, frame.timestamp)
            try:
                dets = _detections(self.perceiver(frame))
            except Exception:
                logger.warning("perception failed at %r", context, exc_info=True)
                record.fail("perception_error")
                continue
            if dets is None:
                logger.warning("the perceiver returned no sequence of detections at %r", context)
                record.fail("perception_error")
                continue
            logger.info("perceived at %r: %s", context, _Labels(dets))
            views.append(dets)
        if not views:
            logger.warning("no view of %r", context)
            return None
        record.frames += len(views)
        return merge_views(views)

    # -- days ----------------------------------------------------------------------------
    @property
    def open_day(self) -> DayRecord | None:
        """The record of the day patrolled and not closed yet, if any."""
        return self._open

    def _record(self, day: int) -> DayRecord:
        if self._open is None or self._open.day != day:
            if self._open is not None:
                self.records.append(self._open)  # left open by a stop request
            self._open = DayRecord(day)
        return self._open

    def patrol_day(self, day: int, visits: int | None = None) -> DayRecord:
        """Spend ``visits`` (default ``visits_per_day``) patrol visits on ``day``.

        Each visit goes where the patrol policy says; a visit that failed is
        counted and skipped (nothing is observed for its context). Returns the
        day's record (not closed yet: see :meth:`end_day`).
        """
        owner = "PatrolLoop.patrol_day"
        day = check_int(day, "day", owner, low=0)
        n = self.visits_per_day if visits is None else check_int(visits, "visits", owner, low=0)
        record = self._record(day)
        record.visits_planned += n
        for v in range(n):
            if self.stop.is_set():
                record.stopped = True
                break
            context = self.patrol.next_context(self.reminder, day, n - v, self.rng)
            view = self.look(context, record)
            if view is None:
                continue
            self.reminder.observe(view, context, day)
            logger.info("observed %r on day %d: %s", context, day, _Labels(view))
            record.visits_done += 1
            record.visited.append(context)
        if self.stop.is_set():
            record.stopped = True  # also when the stop came during the last visit
        return record

    def end_day(
        self, day: int, *, storage_views: dict[str, list[Detection]] | None = None
    ) -> DayRecord:
        """Close ``day``: the report, looking into the storage contexts when it has items.

        A storage context that could not be seen shows no spares (its items stay to buy).
        ``storage_views``, when given, holds views of storage contexts already taken
        and is filled with those taken now: a context found there is not visited
        again (what :meth:`catch_up` uses, so that closing several days looks once).
        """
        owner = "PatrolLoop.end_day"
        day = check_int(day, "day", owner, low=0)
        if storage_views is not None and not isinstance(storage_views, dict):
            raise ValidationError(must("storage_views", owner, "a dict or None", storage_views))
        previous = self._open
        record = previous if previous is not None and previous.day == day else DayRecord(day)
        saved = (record.frames, dict(record.failures), list(record.storage_seen))

        def look(context: str) -> list[Detection]:
            if storage_views is not None and context in storage_views:
                return list(storage_views[context])
            view = self.look(context, record, self.storage_camera)
            if view is None:
                return []
            record.storage_seen.append(context)
            if storage_views is not None:
                storage_views[context] = list(view)
            return view

        try:
            report = self.reminder.end_day(
                day, look=look if self.reminder.storage_contexts else None
            )
        except BaseException:
            record.frames, record.failures, record.storage_seen = saved  # closed nothing
            raise
        if previous is not None and previous is not record:
            self.records.append(previous)  # left open by a stop request
        record.report = report
        record.closed = True
        if report is None:
            logger.info("closed day %d", day)
        else:
            logger.info("closed day %d: to buy %s", day, ", ".join(report.missing) or "nothing")
        self.records.append(record)
        self._open = None
        return record

    def catch_up(self, clock: Clock, now: datetime | None = None) -> list[DayRecord]:
        """Close every logical day ``clock`` has left behind, in order; their records.

        The days are those :func:`~ctxmem.robot.catch_up` closes: from the first
        one the reminder left open up to yesterday, days the robot skipped
        included (with no views). Each is closed with :meth:`end_day`; a storage
        context is looked into once at most for all of them. A stop request ends
        it between two days.

        Raises
        ------
        ValidationError
            As :func:`~ctxmem.robot.catch_up` (``now`` naive or before day 1, or
            the reminder already used a later day).
        """
        if not isinstance(clock, Clock):
            raise ValidationError(must("clock", "PatrolLoop.catch_up", "a Clock", clock))
        views: dict[str, list[Detection]] = {}
        out: list[DayRecord] = []
        for day in days_to_close(self.reminder, clock, now):
            if self.stop.is_set():
                break
            out.append(self.end_day(day, storage_views=views))
        return out

    def run_day(self, day: int) -> DayRecord:
        """Patrol ``day`` and close it, unless a stop request came first."""
        record = self.patrol_day(day)
        if self.stop.is_set():
            record.stopped = True
            self.records.append(record)
            self._open = None
            logger.info("stopped on day %d before closing it", day)
            return record
        return self.end_day(day)

    def run(self, days: Iterable[int]) -> list[DayRecord]:
        """:meth:`run_day` for each of ``days`` until a stop request; the records."""
        out: list[DayRecord] = []
        for day in days:
            if self.stop.is_set():
                break
            out.append(self.run_day(day))
        return out


# -- teaching ----------------------------------------------------------------------------
def teach_context(
    reminder: GroceryReminder,
    camera: Camera,
    perceiver: Any,
    context: str,
    views: int,
    *,
    timeout: float = 2.0,
    tries: int | None = None,
    stop: threading.Event | None = None,
    allow_empty: bool = False,
    new_context: bool = False,
) -> int:
    """Record ``views`` frames of the context the robot stands in, taught as ``context``.

    Each good frame is perceived and taught as one view; frames that are
    missing, not newer than the previous one, whose perception fails or (unless
    ``allow_empty``) that show no object are logged and skipped, up to ``tries``
    frames in all (default ``2 * views``). ``new_context`` teaches a new place
    whose name is a near duplicate of a taught one.
    Call :meth:`~ctxmem.runtime.GroceryReminder.learn_contexts` once every
    context is taught.

    Returns
    -------
    int
        The views recorded (fewer than ``views`` when frames kept failing).

    Raises
    ------
    ValidationError
        Bad arguments, or ``context`` is a near duplicate of a taught place (see
        :meth:`~ctxmem.runtime.GroceryReminder.teach`); nothing is taught then.
    """
    owner = "teach_context"
    if not isinstance(reminder, GroceryReminder):
        raise ValidationError(must("reminder", owner, "a GroceryReminder", reminder))
    if not isinstance(camera, Camera):
        raise ValidationError(must("camera", owner, "an object with a frame(timeout)", camera))
    perceive = as_perceiver(perceiver)
    if not isinstance(context, str) or not context.strip():
        raise ValidationError(must("context", owner, "a non-blank string", context))
    views = check_int(views, "views", owner, low=1)
    allow_empty = check_bool(allow_empty, "allow_empty", owner)
    # a near duplicate of a taught place fails before the camera is used
    context = reminder.place_name(context, new_context=new_context)
    tries = 2 * views if tries is None else check_int(tries, "tries", owner, low=views)
    timeout = check_number(timeout, "timeout", owner, low=0.0)
    done = 0
    last: datetime | None = None
    for _ in range(tries):
        if done == views or (stop is not None and stop.is_set()):
            break
        try:
            frame = camera.frame(timeout)
        except Exception:
            logger.warning("the camera raised while teaching %r", context, exc_info=True)
            frame = None
        if not isinstance(frame, Frame) or (last is not None and frame.timestamp <= last):
            logger.warning("no new frame while teaching %r", context)
            continue
        last = frame.timestamp
        try:
            dets = _detections(perceive(frame))
        except Exception:
            logger.warning("perception failed while teaching %r", context, exc_info=True)
            continue
        if dets is None:
            logger.warning("the perceiver returned no detections while teaching %r", context)
            continue
        if not dets and not allow_empty:
            logger.warning("no object in a view of %r: not taught as that place", context)
            continue
        reminder.teach(context, dets, allow_empty=allow_empty, new_context=new_context)
        done += 1
        logger.info("taught view %d of %d of %r: %s", done, views, context, _Labels(dets))
    if done < views:
        logger.warning("taught %d of %d views of %r", done, views, context)
    return done


# -- stopping on signals -----------------------------------------------------------------
def install_stop_handlers(
    stop: threading.Event, signals: Sequence[int] = (signal.SIGINT, signal.SIGTERM)
) -> Callable[[], None]:
    """Make ``signals`` (default SIGINT and SIGTERM) set ``stop``; returns the undo.

    The loop then finishes its current step and returns, so a service ends
    with exit status 0 and every committed call in its database. Call from the
    main thread. The handler sets ``stop`` from a thread of its own, a moment
    later: a signal that lands while the main thread sleeps in ``stop.wait``
    finds the event's lock held, and setting it there would hang the process.

    Raises
    ------
    ValidationError
        ``stop`` is not a threading.Event, or this is not the main thread.
    """
    owner = "install_stop_handlers"
    if not isinstance(stop, threading.Event):
        raise ValidationError(must("stop", owner, "a threading.Event", stop))
    if threading.current_thread() is not threading.main_thread():
        raise ValidationError(
            must("thread", owner, "the main thread", threading.current_thread().name)
        )

    def set_stop(signum: int) -> None:
        logger.info("signal %d: stopping after the current step", signum)
        stop.set()

    def handler(signum: int, _frame: types.FrameType | None) -> None:
        # Not stop.set() here: the handler runs in the main thread between two bytecodes,
        # and if those are inside stop.wait() (the loop's sleep) the main thread holds the
        # event's lock, which is not reentrant, and set() would wait on it forever.
        threading.Thread(target=set_stop, args=(signum,), name="ctxmem-stop", daemon=True).start()

    previous = {s: signal.signal(s, handler) for s in signals}

    def restore() -> None:
        for s, h in previous.items():
            signal.signal(s, h)

    return restore
