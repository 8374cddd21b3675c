"""The GUI's backend base: one durable reminder, its camera picture, its events.

:class:`Backend` does everything the REST API offers (``ctxmem.gui.app`` only
translates HTTP) on one :class:`~ctxmem.runtime.GroceryReminder`: it reads the
state the page shows, teaches, learns, resets and compares a user's list, keeps
the latest camera picture, and publishes what changes on an
:class:`~ctxmem.gui.events.EventBus`. A background thread applies what other
processes recorded. Without a robot its robot's buttons refuse
(:class:`~ctxmem.exceptions.RobotError`); :class:`~ctxmem.gui.database.DatabaseBackend`
and :class:`~ctxmem.gui.demo.DemoBackend` add a robot, real or simulated.

Also here: the limits of what the GUI is taught (:data:`MAX_CONTEXT_NAME`,
:data:`MAX_ITEM_NAME`, :data:`MAX_LIST_ITEMS`) and of manual driving, the
:class:`BusyError` of a robot on its way, and :class:`Shot`, a camera picture with
what was detected in it.
"""

from __future__ import annotations

import logging
import threading
from collections import Counter
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from typing import Any

import numpy as np

from ctxmem._validation import check_number, must
from ctxmem.encoding import Detection, display_name, normalize_name
from ctxmem.exceptions import (
    CtxmemError,
    RobotError,
    UnknownLabelError,
    ValidationError,
)
from ctxmem.gui.events import EventBus
from ctxmem.gui.render import draw_detections, encode_jpeg
from ctxmem.robot.fetch_adapter import Frame, Perceiver, as_perceiver
from ctxmem.robot.runtime import CLOCK_SETTING, database_clock
from ctxmem.runtime import Event as StoreEvent
from ctxmem.runtime import GroceryReminder, history_document, status_document

__all__ = [
    "MAX_ANGULAR",
    "MAX_CONTEXT_NAME",
    "MAX_ITEM_NAME",
    "MAX_LINEAR",
    "MAX_LIST_ITEMS",
    "Backend",
    "BusyError",
    "FixedPlacesError",
    "Shot",
    "list_document",
    "no_robot",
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


class FixedPlacesError(CtxmemError, RuntimeError):
    """The taught places cannot be forgotten, renamed or changed here (the demo's are the
    simulated home's)."""


def no_robot() -> RobotError:
    """The error of a robot's button, or a camera view, without a robot."""
    return RobotError(
        "No robot is connected: the robot's buttons and taking pictures need "
        "'ctxmem serve --robot'; to teach a place, upload a photo of it instead."
    )


# -- helpers --------------------------------------------------------------------------------
@dataclass
class Shot:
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


def list_document(
    day: int | None,
    missing: Iterable[str],
    in_storage: Iterable[str],
    unchecked: Iterable[str] = (),
) -> dict[str, Any]:
    """The list as the API shows it: ``missing`` (to buy), ``in_storage`` (to fetch) and
    ``unchecked`` (not checked recently); ``to_buy`` is ``missing`` under its old name (it goes
    in ctxmem 0.3)."""
    missing = list(missing)
    return {
        "day": day,
        "missing": missing,
        "to_buy": list(missing),
        "in_storage": list(in_storage),
        "unchecked": list(unchecked),
    }


def _context_name(
    name: Any, owner: str = "POST /api/contexts/{name}/views", argument: str = "name"
) -> str:
    if not isinstance(name, str) or not name.strip():
        raise ValidationError(must(argument, owner, "a place name that is not blank", name))
    text = display_name(name)
    if len(text) > MAX_CONTEXT_NAME or not text.isprintable():
        raise ValidationError(
            must(argument, owner, f"printable, at most {MAX_CONTEXT_NAME} characters", name)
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
        self.reminder = reminder
        self.lock = threading.RLock()
        self.events = EventBus()
        self.perceiver: Perceiver | None = None if perceiver is None else as_perceiver(perceiver)
        self.poll_interval = check_number(
            poll_interval, "poll_interval", type(self).__name__, low=0.0, low_inclusive=False
        )
        self._shot: Shot | None = None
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
            doc = list_document(
                report["day"], report["missing"], report["in_storage"], report.get("unchecked", ())
            )
            self.events.publish("report", doc)
            self.events.publish("list", doc)
        elif e.kind == "reset":
            self.events.publish("list", list_document(None, (), ()))
            self.events.publish("status", {"kind": "reset"})
        elif e.kind == "teach":
            self.events.publish("status", {"kind": "teach", "context": p["context"]})
        else:
            self.events.publish("status", {"kind": e.kind})

    # -- reading --------------------------------------------------------------------------
    def today(self) -> int | None:
        """Today's logical day: the database's clock when it keeps one, else the last day."""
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
                "list": list_document(None, (), ())
                if report is None
                else list_document(report.day, report.missing, report.in_storage, report.unchecked),
                "robot": self.robot_state(),
                "demo": self._demo_state(),
                "events": self.events.seq,
            }

    def report(self) -> dict[str, Any]:
        """The latest report with each item's why (``ctxmem status --json``'s document)."""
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
        with self.lock:
            self._sync()
            context = self.reminder.place_name(context)  # "Kitchen " is the taught "kitchen"
        self._check_place(context)
        if image is None:
            dets, shot = self._view_from_camera(context)
        else:
            dets, shot = self._view_from_photo(image)
        if not dets:
            with self.lock:
                self._set_shot(shot)  # the page shows the picture that held nothing
            raise ValidationError(
                f"No object was found in the picture of {context!r}, so nothing was taught: "
                "a picture with nothing in it would teach the place as one where nothing is. "
                "Take it again with the place's things in view."
            )
        with self.lock:
            self.reminder.teach(context, dets)
            self._set_shot(shot)
            self._sync()
            views = self.reminder.ltcm.n_examples().get(context, 0)
        return {"context": context, "views": int(views), "detections": _detections_json(dets)}

    def _check_place(self, context: str) -> None:
        """Raise if ``context`` cannot be taught here (any name can, on a database)."""

    def _check_places_change(self, what: str) -> None:
        """Raise if the taught places cannot be changed here (they can, on a database)."""

    def views(self, context: str) -> dict[str, Any]:
        """The taught views of ``context``: ``{"context", "views": [[item, ...], ...]}``."""
        with self.lock:
            self._sync()
            name = self.reminder.place_name(
                _context_name(context, "GET /api/contexts/{name}"), taught=True
            )
            return {"context": name, "views": [list(v) for v in self.reminder.taught_views(name)]}

    def forget_context(self, context: str) -> dict[str, Any]:
        """Forget a taught place (recorded): ``{"forgotten", "contexts", "status"}``.

        Raises
        ------
        UnknownContextError
            No such place was taught.
        EmptyMemoryError
            It is the last patrolled place of a learned memory.
        """
        self._check_places_change("forget a place")
        with self.lock:
            self._sync()
            owner = "DELETE /api/contexts/{name}"
            name = self.reminder.place_name(_context_name(context, owner), taught=True)
            self.reminder.forget_context(name)
            self._sync()
            return {"forgotten": name, "contexts": list(self.reminder.contexts)}

    def rename_context(self, context: str, new: str) -> dict[str, Any]:
        """Rename a taught place (recorded): ``{"renamed", "to", "contexts"}``."""
        self._check_places_change("rename a place")
        owner = "POST /api/contexts/{name}/rename"
        with self.lock:
            self._sync()
            name = self.reminder.place_name(_context_name(context, owner), taught=True)
            to = _context_name(new, owner, "new")
            self.reminder.rename_context(name, to)
            self._sync()
            renamed = self.reminder.place_name(to, taught=True)
            return {"renamed": name, "to": renamed, "contexts": list(self.reminder.contexts)}

    def drop_view(self, context: str, index: int) -> dict[str, Any]:
        """Drop one taught view of a place (recorded): ``{"context", "dropped", "views"}``."""
        self._check_places_change("drop a taught view")
        with self.lock:
            self._sync()
            owner = "DELETE /api/contexts/{name}/views/{index}"
            name = self.reminder.place_name(_context_name(context, owner), taught=True)
            self.reminder.drop_view(name, index)
            self._sync()
            left = self.reminder.ltcm.n_examples().get(name, 0)
            return {"context": name, "dropped": index, "views": int(left)}

    def _perceive(self, frame: Frame) -> list[Detection]:
        if self.perceiver is None:
            raise ValidationError(
                "There is no perception for photos here: start 'ctxmem serve' with "
                "'--perceiver MODULE:CALLABLE' or '--objects FILE' to teach from photos."
            )
        with self._perception_lock:  # a perceiver (a network on a GPU) need not be thread-safe
            return _checked_perception(self.perceiver(frame))

    def _view_from_photo(self, image: _Image) -> tuple[list[Detection], Shot]:
        frame = Frame(image, datetime.now(UTC))
        dets = self._perceive(frame)
        return dets, Shot(image, dets, None, frame.timestamp, "photo")

    def _view_from_camera(self, context: str) -> tuple[list[Detection], Shot]:
        raise no_robot()

    def learn(self) -> dict[str, Any]:
        """Learn the taught places; returns ``{"contexts", "clusters", "items"}``.

        Raises
        ------
        EmptyMemoryError
            Nothing (or only storage) was taught.
        """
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
    def _set_shot(self, shot: Shot) -> None:
        self._shot = shot

    def _fresh_shot(self) -> Shot | None:
        """The picture to show now (a subclass may take a new one)."""
        return self._shot

    def camera_jpeg(self) -> bytes | None:
        """The latest picture with its detections drawn, as JPEG; ``None`` before any."""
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
        raise no_robot()

    def drive(self, linear: float, angular: float) -> dict[str, Any]:
        """Drive by hand at ``linear`` m/s and ``angular`` rad/s; ``{"ok": True}``."""
        raise no_robot()

    def stop(self) -> dict[str, Any]:
        """Stop at once; ``{"ok": True}``."""
        raise no_robot()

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
