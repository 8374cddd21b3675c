"""What the GUI does, without HTTP: one durable reminder, its robot, its events.

A :class:`Backend` holds one durable :class:`~ctxmem.runtime.GroceryReminder` and does
everything the REST API offers (``ctxmem.gui.app`` only translates HTTP):

- :class:`DatabaseBackend` serves the database a patrol (``ctxmem run``) may be
  writing at the same time. A background thread applies what other processes
  recorded every half second, so the page shows it within a second or two. A
  robot (:class:`~ctxmem.robot.runtime.RobotConnection`) is optional: without
  one, teaching needs an uploaded photo and the robot's buttons are disabled.
- :class:`DemoBackend` is the paper's Exp. 1 household from the simulator
  (:mod:`ctxmem.sim`: its scenario, world, noise model and simulated robot, the
  real patrol loop), in a database of its own in a temporary folder, taught and
  learned at start. Each patrol visit's camera view is drawn as a picture
  (:func:`ctxmem.gui.render.render_view`); :meth:`DemoBackend.next_visit` and
  :meth:`DemoBackend.next_day` move the simulation on.

Both are thread-safe (one lock around the reminder) and publish what changes on
an :class:`EventBus`, which ``GET /api/events`` streams to each page.

Examples
--------
>>> demo = DemoBackend(seed=0)
>>> demo.status()["learned"], demo.status()["contexts"]["patrolled"]
(True, ['home_office', 'kitchen', 'dining_area'])
>>> visit = demo.next_visit()
>>> visit["day"], visit["context"] in ("home_office", "kitchen", "dining_area")
(1, True)
>>> demo.close()
"""

from __future__ import annotations

import logging
import queue
import shutil
import tempfile
import threading
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ctxmem._validation import check_int, check_number, must
from ctxmem.encoding import Detection, display_name, normalize_name
from ctxmem.exceptions import (
    CtxmemError,
    RobotError,
    UnknownContextError,
    UnknownLabelError,
    ValidationError,
)

if TYPE_CHECKING:
    from ctxmem.robot.fetch_adapter import Frame, Perceiver
    from ctxmem.robot.runtime import RobotConnection
    from ctxmem.runtime import Event as StoreEvent
    from ctxmem.runtime import GroceryReminder
    from ctxmem.sim.noise import NoiseModel

__all__ = [
    "MAX_CONTEXT_NAME",
    "MAX_ITEM_NAME",
    "MAX_LIST_ITEMS",
    "Backend",
    "BusyError",
    "DatabaseBackend",
    "DemoBackend",
    "Event",
    "EventBus",
    "Subscription",
]

logger = logging.getLogger("ctxmem.gui")

#: The longest place name the GUI teaches.
MAX_CONTEXT_NAME = 100
#: The longest item name of a user's list.
MAX_ITEM_NAME = 200
#: The most items a user's list may hold.
MAX_LIST_ITEMS = 1000
#: The most linear (m/s) and angular (rad/s) speed of manual driving.
MAX_LINEAR, MAX_ANGULAR = 1.0, 2.0

_Image = np.ndarray[Any, np.dtype[np.uint8]]


class BusyError(CtxmemError, RuntimeError):
    """The robot is already on its way somewhere; the request was not started."""


def _no_robot() -> RobotError:
    return RobotError(
        "No robot is connected: the robot's buttons and taking pictures need "
        "'ctxmem serve --robot'; to teach a place, upload a photo of it instead."
    )


# -- events ---------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class Event:
    """One event of the GUI's stream.

    Attributes
    ----------
    seq : int
        Its number, from 1, in the order published.
    name : str
        ``view``, ``report``, ``list``, ``robot`` or ``status``.
    data : dict
        JSON values.
    """

    seq: int
    name: str
    data: dict[str, Any] = field(default_factory=dict)


class Subscription:
    """The events published since :meth:`EventBus.subscribe`, one reader's queue.

    ``get`` returns ``None`` on a timeout and after the bus closed
    (:attr:`closed` tells which).
    """

    def __init__(self, bus: EventBus, size: int) -> None:
        self._bus = bus
        self._queue: queue.Queue[Event | None] = queue.Queue(maxsize=size)
        self.closed = False
        #: Whether events were dropped because the reader fell behind.
        self.overflowed = False

    def _put(self, event: Event | None) -> None:
        try:
            self._queue.put_nowait(event)
        except queue.Full:
            self.overflowed = True
            if event is None:  # the end must arrive: make room for it
                with self._queue.mutex:
                    self._queue.queue.clear()
                self._queue.put_nowait(None)

    def get(self, timeout: float) -> Event | None:
        """The next event, or ``None`` after ``timeout`` seconds or once the bus closed."""
        if self.closed:
            return None
        try:
            event = self._queue.get(timeout=timeout)
        except queue.Empty:
            return None
        if event is None:
            self.closed = True
        return event

    def close(self) -> None:
        """Stop receiving events."""
        self._bus._unsubscribe(self)
        self.closed = True


class EventBus:
    """Publishes :class:`Event` objects to every :class:`Subscription`; thread-safe."""

    def __init__(self, queue_size: int = 1000) -> None:
        self._lock = threading.Lock()
        self._seq = 0
        self._subscribers: list[Subscription] = []
        self._queue_size = check_int(queue_size, "queue_size", "EventBus", low=1)
        self._closed = False

    @property
    def seq(self) -> int:
        """The number of the last event published (0 before any)."""
        return self._seq

    def publish(self, name: str, data: Mapping[str, Any] | None = None) -> Event:
        """Publish one event to every subscriber; returns it."""
        with self._lock:
            self._seq += 1
            event = Event(self._seq, name, dict(data or {}))
            for sub in self._subscribers:
                sub._put(event)
        return event

    def subscribe(self) -> Subscription:
        """A new subscription, receiving every event published from now on."""
        sub = Subscription(self, self._queue_size)
        with self._lock:
            if self._closed:
                sub._put(None)
            else:
                self._subscribers.append(sub)
        return sub

    def _unsubscribe(self, sub: Subscription) -> None:
        with self._lock:
            if sub in self._subscribers:
                self._subscribers.remove(sub)

    def close(self) -> None:
        """End every subscription (each reader's ``get`` returns ``None`` from then on)."""
        with self._lock:
            self._closed = True
            subs, self._subscribers = self._subscribers, []
        for sub in subs:
            sub._put(None)


# -- helpers --------------------------------------------------------------------------------
@dataclass
class _Shot:
    """The latest camera picture and what was detected in it."""

    image: _Image
    detections: list[Detection]
    context: str | None
    time: datetime
    source: str  # "camera", "photo", "simulation"
    drawn: bool = False  # the boxes are in the image already
    jpeg: bytes | None = None


def _labels(detections: Iterable[Mapping[str, Any]]) -> list[str]:
    return sorted({str(d["label"]) for d in detections})


def _detections_json(detections: Sequence[Detection]) -> list[dict[str, Any]]:
    return [
        {
            "label": d.label,
            "confidence": float(d.confidence),
            "box": None if d.box is None else [float(v) for v in d.box],
        }
        for d in detections
    ]


def _checked_perception(value: Any) -> list[Detection]:
    """What a perceiver returned, as a list of detections, or :class:`ValidationError`."""
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence):
        raise ValidationError(
            must("perceiver", "ctxmem serve", "a callable returning detections", value)
        )
    out = list(value)
    for d in out:
        if not isinstance(d, Detection):
            raise ValidationError(
                must("perceiver", "ctxmem serve", "a callable returning Detection objects", d)
            )
    return out


def _context_name(name: Any) -> str:
    owner = "POST /api/contexts/{name}/views"
    if not isinstance(name, str) or not name.strip():
        raise ValidationError(must("name", owner, "a place name that is not blank", name))
    text = display_name(name)
    if len(text) > MAX_CONTEXT_NAME or not text.isprintable():
        raise ValidationError(
            must("name", owner, f"printable, at most {MAX_CONTEXT_NAME} characters", name)
        )
    return text


class Backend:
    """Everything the GUI does with one durable reminder (see the module's notes).

    Parameters
    ----------
    reminder : GroceryReminder
        The reminder served; the backend closes it in :meth:`close`.
    perceiver : callable or PerceptionPipeline, optional
        Turns camera frames and uploaded photos into detections
        (:func:`~ctxmem.robot.fetch_adapter.as_perceiver`).
    poll_interval : float, default 0.5
        Seconds between two looks at the database for what other processes wrote.

    Attributes
    ----------
    mode : str
        ``"database"`` or ``"demo"``.
    events : EventBus
        What changed, as it happens.
    """

    mode = "database"

    def __init__(
        self,
        reminder: GroceryReminder,
        *,
        perceiver: Any = None,
        poll_interval: float = 0.5,
    ) -> None:
        from ctxmem.robot.fetch_adapter import as_perceiver

        self.reminder = reminder
        self.lock = threading.RLock()
        self.events = EventBus()
        self.perceiver: Perceiver | None = None if perceiver is None else as_perceiver(perceiver)
        self.poll_interval = check_number(
            poll_interval, "poll_interval", type(self).__name__, low=0.0, low_inclusive=False
        )
        self._shot: _Shot | None = None
        self._camera_lock = threading.Lock()
        self._perception_lock = threading.Lock()
        self._published = reminder.last_seq
        days = [e.day for e in reminder.history() if e.day is not None]
        self._last_day: int | None = max(days) if days else None
        self._stop = threading.Event()
        self._poller: threading.Thread | None = None
        self._closed = False

    # -- life -----------------------------------------------------------------------------
    def start(self) -> None:
        """Start the thread that applies what other processes write (idempotent)."""
        with self.lock:
            if self._poller is None and not self._closed:
                self._poller = threading.Thread(
                    target=self._poll, name="ctxmem-gui-poll", daemon=True
                )
                self._poller.start()

    def _poll(self) -> None:
        while not self._stop.wait(self.poll_interval):
            try:
                with self.lock:
                    if self._closed:
                        return
                    self._sync()
            except CtxmemError as e:  # a broken database: say so once a second at most
                logger.warning("cannot read the database: %s", e)
                self._stop.wait(1.0)

    def close(self) -> None:
        """Stop the poller, end every event stream and close the database."""
        self._stop.set()
        if self._poller is not None and self._poller is not threading.current_thread():
            self._poller.join(timeout=5.0)
        with self.lock:
            if self._closed:
                return
            self._closed = True
            self.events.close()
            self.reminder.close()

    def __enter__(self) -> Backend:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- events ---------------------------------------------------------------------------
    def _sync(self) -> None:
        """Apply what other processes recorded, and publish every event not published yet."""
        reminder = self.reminder
        reminder.refresh()
        if reminder.last_seq <= self._published:
            return
        new = [e for e in reminder.history() if e.seq > self._published]
        for e in new:
            self._publish_store_event(e)
            if e.day is not None:
                self._last_day = e.day if self._last_day is None else max(self._last_day, e.day)
        self._published = reminder.last_seq

    def _publish_store_event(self, e: StoreEvent) -> None:
        p = e.payload
        if e.kind == "observe":
            self.events.publish(
                "view",
                {"day": e.day, "context": p["context"], "labels": _labels(p["detections"])},
            )
        elif e.kind == "end_day":
            report = p.get("report")
            if report is None:
                self.events.publish("status", {"kind": "end_day", "day": e.day})
                return
            doc = {
                "day": report["day"],
                "to_buy": list(report["missing"]),
                "in_storage": list(report["in_storage"]),
            }
            self.events.publish("report", doc)
            self.events.publish("list", doc)
        elif e.kind == "reset":
            self.events.publish("list", {"day": None, "to_buy": [], "in_storage": []})
            self.events.publish("status", {"kind": "reset"})
        elif e.kind == "teach":
            self.events.publish("status", {"kind": "teach", "context": p["context"]})
        else:
            self.events.publish("status", {"kind": e.kind})

    # -- reading --------------------------------------------------------------------------
    def today(self) -> int | None:
        """Today's logical day: the database's clock when it keeps one, else the last day."""
        from ctxmem.robot.runtime import CLOCK_SETTING, database_clock

        with self.lock:
            if self.reminder.setting(CLOCK_SETTING) is not None:
                try:
                    return database_clock(self.reminder).day_of(datetime.now(UTC))
                except ValidationError:  # before day 1: the last day used
                    pass
            return self._last_day

    def status(self) -> dict[str, Any]:
        """The state the page shows (see the GUI guide, ``GET /api/status``)."""
        with self.lock:
            self._sync()
            r = self.reminder
            report = r.report
            views = r.ltcm.n_examples()
            return {
                "mode": self.mode,
                "database": None if self.mode == "demo" else r.path,
                "day": self.today(),
                "last_closed_day": r.last_closed_day,
                "learned": r.ltcm.is_learned(),
                "contexts": {
                    "patrolled": list(r.patrolled_contexts),
                    "storage": list(r.storage_contexts),
                    "views": {c: int(views.get(c, 0)) for c in r.contexts},
                },
                "items": list(r.vocabulary.labels),
                "can_teach_photo": self.perceiver is not None,
                "list": {
                    "day": None if report is None else report.day,
                    "to_buy": [] if report is None else list(report.missing),
                    "in_storage": [] if report is None else list(report.in_storage),
                },
                "robot": self.robot_state(),
                "demo": self._demo_state(),
                "events": self.events.seq,
            }

    def report(self) -> dict[str, Any]:
        """The latest report with each item's why (``ctxmem status --json``'s document)."""
        from ctxmem.runtime import status_document

        with self.lock:
            self._sync()
            return status_document(self.reminder)

    def item(self, name: str) -> dict[str, Any]:
        """The timeline of one item (``ctxmem history --item NAME --json``'s document).

        Raises
        ------
        UnknownLabelError
            The household was never taught ``name``.
        """
        from ctxmem.runtime import history_document

        with self.lock:
            self._sync()
            key = normalize_name(name) if isinstance(name, str) else ""
            labels = {normalize_name(x): x for x in self.reminder.vocabulary.labels}
            if key not in labels:
                raise UnknownLabelError(
                    must("name", "GET /api/items/{name}", "an item the household knows", name)
                )
            return history_document(self.reminder, item=labels[key])

    # -- teaching -------------------------------------------------------------------------
    def teach(self, context: str, image: _Image | None = None) -> dict[str, Any]:
        """Teach one view of ``context``: from the camera, or from ``image`` (a photo).

        Returns ``{"context", "views", "detections"}``.

        Raises
        ------
        ValidationError
            A blank name, no perceiver for a photo, or a perceiver that returned
            something other than detections (nothing is taught then).
        RobotError
            No camera to take the view with, or it gave no frame.
        """
        context = _context_name(context)
        self._check_place(context)
        if image is None:
            dets, shot = self._view_from_camera(context)
        else:
            dets, shot = self._view_from_photo(image)
        with self.lock:
            self.reminder.teach(context, dets)
            self._set_shot(shot)
            self._sync()
            views = self.reminder.ltcm.n_examples().get(context, 0)
        return {"context": context, "views": int(views), "detections": _detections_json(dets)}

    def _check_place(self, context: str) -> None:
        """Raise if ``context`` cannot be taught here (any name can, on a database)."""

    def _perceive(self, frame: Frame) -> list[Detection]:
        if self.perceiver is None:
            raise ValidationError(
                "There is no perception for photos here: start 'ctxmem serve' with "
                "'--perceiver MODULE:CALLABLE' or '--objects FILE' to teach from photos."
            )
        with self._perception_lock:  # a perceiver (a network on a GPU) need not be thread-safe
            return _checked_perception(self.perceiver(frame))

    def _view_from_photo(self, image: _Image) -> tuple[list[Detection], _Shot]:
        from ctxmem.robot.fetch_adapter import Frame

        frame = Frame(image, datetime.now(UTC))
        dets = self._perceive(frame)
        return dets, _Shot(image, dets, None, frame.timestamp, "photo")

    def _view_from_camera(self, context: str) -> tuple[list[Detection], _Shot]:
        raise _no_robot()

    def learn(self) -> dict[str, Any]:
        """Learn the taught places; returns ``{"contexts", "clusters", "items"}``.

        Raises
        ------
        EmptyMemoryError
            Nothing (or only storage) was taught.
        """
        from collections import Counter

        with self.lock:
            self._sync()
            self.reminder.learn_contexts()
            self._sync()
            clusters = Counter(self.reminder.ltcm.cluster_contexts_)
            return {
                "contexts": list(self.reminder.contexts),
                "clusters": {c: int(clusters.get(c, 0)) for c in self.reminder.contexts},
                "items": list(self.reminder.vocabulary.labels),
            }

    def reset(self) -> dict[str, Any]:
        """After shopping: empty the list and the short-term memory."""
        with self.lock:
            self._sync()
            self.reminder.reset()
            self._after_reset()
            self._sync()
            return {"reset": True, "status": self.status()}

    def _after_reset(self) -> None:
        pass

    def user_list(self, items: Sequence[str]) -> dict[str, Any]:
        """Compare the user's own list with the robot's; the list is recorded.

        Names are tidied (surrounding spaces, Unicode form), blank ones dropped and
        repeats (case- and space-insensitive) kept once.

        Returns
        -------
        dict
            ``user_list`` (as compared), ``robot_adds`` (what the robot would add)
            and ``unknown`` (names the robot was never taught: it cannot tell
            whether they are gone).

        Raises
        ------
        ValidationError
            ``items`` is not a list of strings, holds more than
            :data:`MAX_LIST_ITEMS` items or a name longer than :data:`MAX_ITEM_NAME`.
        """
        owner = "POST /api/user-list"
        if isinstance(items, (str, bytes)) or not isinstance(items, Sequence):
            raise ValidationError(must("items", owner, "a list of item names", items))
        names: list[str] = []
        seen: set[str] = set()
        for raw in items:
            if not isinstance(raw, str):
                raise ValidationError(must("items", owner, "made of strings", raw))
            text = display_name(raw)
            if not text:
                continue
            if len(text) > MAX_ITEM_NAME or not text.isprintable():
                raise ValidationError(
                    must(
                        "items",
                        owner,
                        f"printable names of at most {MAX_ITEM_NAME} characters",
                        raw,
                    )
                )
            key = normalize_name(text)
            if key not in seen:
                seen.add(key)
                names.append(text)
        if len(names) > MAX_LIST_ITEMS:
            raise ValidationError(
                must("items", owner, f"at most {MAX_LIST_ITEMS} items", f"{len(names)} items")
            )
        with self.lock:
            self._sync()
            adds = self.reminder.compare(names)
            known = {normalize_name(x) for x in self.reminder.vocabulary.labels}
            self._sync()
        return {
            "user_list": names,
            "robot_adds": list(adds),
            "unknown": [n for n in names if normalize_name(n) not in known],
        }

    # -- the camera -----------------------------------------------------------------------
    def _set_shot(self, shot: _Shot) -> None:
        self._shot = shot

    def _fresh_shot(self) -> _Shot | None:
        """The picture to show now (a subclass may take a new one)."""
        return self._shot

    def camera_jpeg(self) -> bytes | None:
        """The latest picture with its detections drawn, as JPEG; ``None`` before any."""
        from ctxmem.gui.render import draw_detections, encode_jpeg

        with self._camera_lock:
            shot = self._fresh_shot()
            if shot is None:
                return None
            if shot.jpeg is None:
                image = shot.image if shot.drawn else draw_detections(shot.image, shot.detections)
                shot.jpeg = encode_jpeg(image)
            return shot.jpeg

    # -- the robot ------------------------------------------------------------------------
    def robot_state(self) -> dict[str, Any]:
        """``{"connected", "can_move", "can_drive", "at", "busy"}``."""
        return {
            "connected": False,
            "can_move": False,
            "can_drive": False,
            "at": None,
            "busy": False,
        }

    def goto(self, context: str) -> dict[str, Any]:
        """Drive to ``context``; ``{"arrived", "at"}``.

        Raises
        ------
        RobotError
            There is no robot that can move.
        """
        raise _no_robot()

    def drive(self, linear: float, angular: float) -> dict[str, Any]:
        """Drive by hand at ``linear`` m/s and ``angular`` rad/s; ``{"ok": True}``."""
        raise _no_robot()

    def stop(self) -> dict[str, Any]:
        """Stop at once; ``{"ok": True}``."""
        raise _no_robot()

    def _check_goto(self, context: Any) -> str:
        owner = "POST /api/robot/goto"
        with self.lock:
            known = self.reminder.contexts
        if not isinstance(context, str) or context not in known:
            raise ValidationError(
                must("context", owner, f"a taught place ({', '.join(known)})", context)
            )
        return context

    @staticmethod
    def _check_speeds(linear: Any, angular: Any) -> tuple[float, float]:
        owner = "POST /api/robot/drive"
        lin = check_number(linear, "linear", owner, low=-MAX_LINEAR, high=MAX_LINEAR)
        ang = check_number(angular, "angular", owner, low=-MAX_ANGULAR, high=MAX_ANGULAR)
        return lin, ang

    def _demo_state(self) -> dict[str, Any] | None:
        return None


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

    Raises
    ------
    StoreError
        The file is not a ctxmem database (nothing is written to it).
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
    ) -> None:
        from ctxmem.robot.runtime import RobotConnection
        from ctxmem.runtime import GroceryReminder

        owner = "DatabaseBackend"
        if robot is not None and not isinstance(robot, RobotConnection):
            raise ValidationError(must("robot", owner, "a RobotConnection or None", robot))
        self.frame_timeout = check_number(frame_timeout, "frame_timeout", owner, low=0.0)
        reminder = GroceryReminder.open(db)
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
        from ctxmem.robot.fetch_adapter import Frame

        if self.robot is None:
            raise _no_robot()
        frame = self.robot.camera.frame(self.frame_timeout)
        if not isinstance(frame, Frame):
            raise RobotError(
                f"The robot's camera gave no picture within {self.frame_timeout:g} s; "
                "check that it is switched on, then try again."
            )
        return frame

    def _view_from_camera(self, context: str) -> tuple[list[Detection], _Shot]:
        frame = self._frame()
        dets = self._perceive(frame)
        return dets, _Shot(frame.image, dets, context, frame.timestamp, "camera")

    def _fresh_shot(self) -> _Shot | None:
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
        self._shot = _Shot(frame.image, dets, self._at, datetime.now(UTC), "camera")
        return self._shot

    # -- the robot ------------------------------------------------------------------------
    def robot_state(self) -> dict[str, Any]:
        from ctxmem.robot.fetch_adapter import ManualControl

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
            raise _no_robot()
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
        from ctxmem.robot.fetch_adapter import ManualControl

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
        from ctxmem.robot.fetch_adapter import ManualControl

        navigator = self._navigator()
        if isinstance(navigator, ManualControl):
            try:
                navigator.stop()
            except Exception as e:
                raise RobotError(f"The robot did not take the stop command: {e}") from e
        self._driving = False
        self.events.publish("robot", {"at": self._at, "busy": self._moving})
        return {"ok": True}


class DemoBackend(Backend):
    """The paper's Exp. 1 household, simulated, with a simulated robot and pictures.

    The household, its events, the noise model and the robot are the simulator's
    (:func:`ctxmem.sim.builtin_scenario`, :class:`~ctxmem.sim.World`,
    :class:`~ctxmem.sim.NoiseModel`, :class:`~ctxmem.sim.SimulatedRobot`, seeded as
    :func:`~ctxmem.sim.run_experiment` seeds them), recorded in a database in a
    temporary folder that :meth:`close` deletes. At start the robot is taught
    every place and has learned them. Each week has the scenario's six days of
    three visits; after the sixth day the household shops (the world is
    restocked and the list emptied) and the scenario's weeks start over.

    Parameters
    ----------
    seed : int, default 0
        The simulator's seed.
    reasoner : str, default "probabilistic"
        The reasoner (``"product"`` is the paper's rule; the probabilistic one
        gives each item its P(gone)).
    perceiver : callable, optional
        For teaching from uploaded photos (the demo has none by default).
    poll_interval : float, default 0.5
    """

    mode = "demo"

    def __init__(
        self,
        seed: int = 0,
        *,
        reasoner: str = "probabilistic",
        perceiver: Any = None,
        poll_interval: float = 0.5,
    ) -> None:
        from ctxmem.reasoning.patrol import make_patrol
        from ctxmem.runtime import GroceryReminder
        from ctxmem.sim.noise import NoiseModel
        from ctxmem.sim.robot import SimulatedRobot
        from ctxmem.sim.runner import _streams, apply_overrides
        from ctxmem.sim.scenario import builtin_scenario
        from ctxmem.sim.world import World

        seed = check_int(seed, "seed", "DemoBackend", low=0)
        scenario = apply_overrides(builtin_scenario(1), reasoner=reasoner)
        # The simulator's own streams: with nothing else done, the demo's visits and
        # reports are those of run_experiment(1, seed, reasoner=reasoner).
        (g_teach, g_patrol_noise, g_storage, g_patrol), sustain_seed = _streams(seed)
        g_manual = np.random.default_rng(np.random.SeedSequence(seed).spawn(6)[5])
        labels = scenario.labels
        self.scenario = scenario
        self.seed = seed
        self.world = World(scenario)
        self._shot: _Shot | None = None
        self._noise: dict[str, NoiseModel] = {
            name: NoiseModel(scenario.perception, labels, g)
            for name, g in (
                ("teaching", g_teach),
                ("patrol", g_patrol_noise),
                ("storage", g_storage),
                ("manual", g_manual),
            )
        }
        self._folder = Path(tempfile.mkdtemp(prefix="ctxmem-demo-"))
        try:
            reminder = GroceryReminder.open(
                self._folder / "demo.db",
                stcm_days=scenario.stcm_days,
                window=scenario.window,
                reasoner=scenario.reasoner,
                storage=scenario.storage_contexts,
                seed=sustain_seed,
            )
            self.robot = SimulatedRobot(
                reminder,
                self._camera("patrol"),
                make_patrol(scenario.patrol),
                g_patrol,
                storage_camera=self._camera("storage"),
            )
            self._shot_caption = "teaching"
            self.robot.teach(
                scenario.all_contexts, scenario.views_per_context, camera=self._camera("teaching")
            )
            shot = self._shot
            super().__init__(reminder, perceiver=perceiver, poll_interval=poll_interval)
            self._shot = shot
        except BaseException:
            shutil.rmtree(self._folder, ignore_errors=True)
            raise
        self.week = 1
        self.day_of_week = 0  # no day started yet
        self.visits_today = 0
        self._day_open = False
        self._speed = (0.0, 0.0)

    def close(self) -> None:
        """As :meth:`Backend.close`, and delete the demo's database."""
        super().close()
        shutil.rmtree(self._folder, ignore_errors=True)

    # -- the simulated camera ---------------------------------------------------------------
    def _camera(self, stream: str) -> Callable[[str], list[Detection]]:
        noise = self._noise[stream]

        def camera(context: str) -> list[Detection]:
            objects = self.world.objects(context)
            dets = noise.view(objects)
            self._show(context, objects, dets)
            return dets

        return camera

    def _show(self, context: str, objects: Sequence[str], dets: Sequence[Detection]) -> None:
        from ctxmem.gui.render import render_view

        image = render_view(context, objects, dets, caption=self._shot_caption)
        self._shot = _Shot(image, list(dets), context, datetime.now(UTC), "simulation", True)

    # -- the calendar -----------------------------------------------------------------------
    @property
    def logical_day(self) -> int | None:
        """The reminder's day number of the current simulated day (``None`` before day 1)."""
        from ctxmem.sim.runner import logical_day

        if self.day_of_week == 0:
            return None
        return logical_day(self.scenario, self.week, self.day_of_week)

    def today(self) -> int | None:
        return self.logical_day

    def _demo_state(self) -> dict[str, Any]:
        user = self.scenario.user_list
        return {
            "scenario": self.scenario.name,
            "seed": self.seed,
            "week": self.week,
            "day": self.day_of_week,
            "visits_today": self.visits_today,
            "visits_per_day": self.scenario.visits_per_day,
            "days_per_week": self.scenario.days_per_week,
            "user_list": [] if user is None else list(user.items),
        }

    def _start_day(self) -> None:
        s = self.scenario
        if self.day_of_week >= s.days_per_week:  # the weekend: the household shops
            self.week += 1
            self.day_of_week = 0
            self.world.start_week()
            self.reminder.reset()
        self.day_of_week += 1
        self.visits_today = 0
        self._day_open = True
        self.world.start_day((self.week - 1) % s.weeks + 1, self.day_of_week)

    def _caption(self) -> str:
        return f"week {self.week} · day {self.day_of_week} · visit {self.visits_today + 1}"

    def _visit(self) -> dict[str, Any]:
        day = self.logical_day
        assert day is not None  # a day is open
        self._shot_caption = self._caption()
        seen = self.robot.patrol_day(day, 1)
        self.visits_today += 1
        context = seen[0] if seen else None
        labels = sorted({d.label for d in self._shot.detections}) if self._shot else []
        return {"day": day, "context": context, "labels": labels}

    def _close_day(self) -> dict[str, Any] | None:
        day = self.logical_day
        assert day is not None
        self._shot_caption = f"week {self.week} · day {self.day_of_week} · storage"
        report = self.robot.end_day(day)
        self._day_open = False
        if report is None:
            return None
        return {
            "day": report.day,
            "to_buy": list(report.missing),
            "in_storage": list(report.in_storage),
        }

    def next_visit(self) -> dict[str, Any]:
        """One patrol visit; a day whose visits are done is closed and the next begun.

        Returns
        -------
        dict
            ``day`` (the reminder's day), ``context``, ``labels`` (what was
            detected), ``week``, ``day_of_week``, ``visit`` and ``closed``: the
            report of the day closed first (``None`` when no day was closed or
            it had no report).
        """
        with self.lock:
            self._sync()
            closed: dict[str, Any] | None = None
            if self._day_open and self.visits_today >= self.scenario.visits_per_day:
                closed = self._close_day()
            if not self._day_open:
                self._start_day()
            out = self._visit()
            self._sync()
            self.events.publish("status", {"kind": "demo"})
            return {
                **out,
                "week": self.week,
                "day_of_week": self.day_of_week,
                "visit": self.visits_today,
                "closed": closed,
            }

    def next_day(self) -> dict[str, Any]:
        """The rest of the day's visits (a new day if none is open) and the end of the day.

        Returns
        -------
        dict
            ``day``, ``week``, ``day_of_week``, ``visits`` (each as
            :meth:`next_visit` gives it) and ``report`` (``None`` when the
            short-term memory was not due).
        """
        with self.lock:
            self._sync()
            if not self._day_open:
                self._start_day()
            visits = []
            while self.visits_today < self.scenario.visits_per_day:
                visits.append(self._visit())
            day = self.logical_day
            report = self._close_day()
            self._sync()
            self.events.publish("status", {"kind": "demo"})
            return {
                "day": day,
                "week": self.week,
                "day_of_week": self.day_of_week,
                "visits": visits,
                "report": report,
            }

    def _after_reset(self) -> None:
        self.world.start_week()  # the user shopped: everything is back in its place

    # -- teaching -----------------------------------------------------------------------------
    def _check_place(self, context: str) -> None:
        """Only the simulated home's places can be taught (the robot patrols what is taught)."""
        if context not in self.scenario.all_contexts:
            shown = ", ".join(self.scenario.all_contexts)
            raise UnknownContextError(
                must(
                    "name",
                    "POST /api/contexts/{name}/views",
                    f"a place of the simulated home ({shown})",
                    context,
                )
            )

    def _view_from_camera(self, context: str) -> tuple[list[Detection], _Shot]:
        with self.lock:
            self.robot.navigator.go_to(context)
            self._shot_caption = "teaching"
            dets = self._camera("teaching")(context)
            assert self._shot is not None
            return dets, self._shot

    # -- the simulated robot ------------------------------------------------------------------
    def robot_state(self) -> dict[str, Any]:
        lin, ang = self._speed
        return {
            "connected": True,
            "can_move": True,
            "can_drive": True,
            "at": self.robot.navigator.context,
            "busy": lin != 0.0 or ang != 0.0,
            "linear": lin,
            "angular": ang,
        }

    def _robot_event(self) -> None:
        state = self.robot_state()
        self.events.publish("robot", {"at": state["at"], "busy": state["busy"]})

    def goto(self, context: str) -> dict[str, Any]:
        context = self._check_goto(context)
        with self.lock:
            self._speed = (0.0, 0.0)
            self.robot.navigator.go_to(context)
            self._shot_caption = "driven by hand"
            self._camera("manual")(context)
            self._robot_event()
            return {"arrived": True, "at": context}

    def drive(self, linear: float, angular: float) -> dict[str, Any]:
        lin, ang = self._check_speeds(linear, angular)
        with self.lock:
            self._speed = (lin, ang)
            self._robot_event()
        return {"ok": True}

    def stop(self) -> dict[str, Any]:
        with self.lock:
            self._speed = (0.0, 0.0)
            self._robot_event()
        return {"ok": True}
