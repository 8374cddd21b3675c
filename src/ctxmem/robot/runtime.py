"""A robot's day as a service: robots by name, the database's clock, the patrol schedule.

This is what ``ctxmem teach``, ``ctxmem patrol`` and ``ctxmem run`` are made of, and what a
program that runs its own robot can use directly:

- :func:`connect_robot` makes a :class:`RobotConnection` (camera, navigator, the clock its
  frames carry) from a registered robot name; ``"ros1"`` is built in
  (:mod:`ctxmem.robot.ros1`), and :func:`register_robot` adds others.
- :func:`database_clock` gives the :class:`~ctxmem.robot.Clock` a database counts its days
  with. The first command that patrols records it in the database
  (:func:`keep_clock`), so every later command, and a restart, counts the same days.
- :class:`PatrolSchedule` says when the day's patrol rounds are (local times), and
  :class:`PatrolService` runs them for as long as it is left running: it closes each day
  when the clock passes its end (after a restart, every day it skipped, in order) and
  patrols each round at its time.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from datetime import UTC, date, datetime, time, timedelta
from typing import Any

from ctxmem._validation import check_int, check_number, must
from ctxmem.exceptions import UnknownLabelError, ValidationError
from ctxmem.robot.clock import DEFAULT_DAY_CHANGE, Clock, parse_time_of_day, utc_now
from ctxmem.robot.fetch_adapter import Camera, DayRecord, Navigator, PatrolLoop, Pose
from ctxmem.runtime import GroceryReminder

__all__ = [
    "CLOCK_SETTING",
    "PatrolSchedule",
    "PatrolService",
    "RobotConnection",
    "RoundRecord",
    "available_robots",
    "connect_robot",
    "database_clock",
    "keep_clock",
    "patrol_now",
    "register_robot",
]

logger = logging.getLogger("ctxmem.robot")

#: The setting under which a database keeps its clock (:meth:`Clock.as_dict`).
CLOCK_SETTING = "clock"


# -- robots by name --------------------------------------------------------------------------
@dataclass
class RobotConnection:
    """A connected robot: what :class:`~ctxmem.robot.PatrolLoop` and teaching need.

    Attributes
    ----------
    camera : Camera
    navigator : Navigator or None
        ``None`` when no poses were given (teaching needs none).
    now : callable
        The clock the camera stamps its frames with (the loop's ``now``).
    close : callable
        Releases the camera and the robot's connection.
    """

    camera: Camera
    navigator: Navigator | None
    now: Callable[[], datetime] = utc_now
    close: Callable[[], None] = lambda: None


#: ``factory(poses, **options) -> RobotConnection``.
RobotFactory = Callable[..., RobotConnection]

_ROBOTS: dict[str, RobotFactory] = {}


def register_robot(name: str, factory: RobotFactory, *, replace: bool = False) -> None:
    """Make ``connect_robot(name, ...)`` (and ``--robot NAME``) build a robot with ``factory``.

    ``factory(poses, **options)`` receives the poses (a mapping of context to
    :class:`~ctxmem.robot.Pose`, or ``None``) and the options given to
    :func:`connect_robot`, and returns a :class:`RobotConnection`.

    Raises
    ------
    ValidationError
        ``name`` is blank, ``factory`` is not callable, or the name is taken
        (without ``replace``).
    """
    owner = "register_robot"
    if not isinstance(name, str) or not name.strip():
        raise ValidationError(must("name", owner, "a non-blank string", name))
    if not callable(factory):
        raise ValidationError(must("factory", owner, "a callable", factory))
    if name in _ROBOTS and not replace:
        raise ValidationError(must("name", owner, "a name not registered yet", name))
    _ROBOTS[name] = factory


def available_robots() -> tuple[str, ...]:
    """The registered robot names."""
    return tuple(sorted(_ROBOTS))


def connect_robot(
    name: str, poses: Mapping[str, Pose] | None = None, **options: Any
) -> RobotConnection:
    """Connect to the robot registered as ``name``.

    For ``"ros1"`` the options are ``master`` (URI, default ``$ROS_MASTER_URI``),
    ``node_name`` (``"ctxmem"``), ``camera_topic``, ``action`` (``"move_base"``),
    ``cmd_vel`` (``"/cmd_vel"``) and ``timeout`` (seconds a goal may take).

    Raises
    ------
    UnknownLabelError
        No robot of that name is registered.
    RobotError, MissingDependencyError
        The robot cannot be reached, or its middleware is not installed.
    """
    if not isinstance(name, str) or name not in _ROBOTS:
        shown = ", ".join(repr(n) for n in available_robots())
        raise UnknownLabelError(must("robot", "connect_robot", f"one of {{{shown}}}", name))
    return _ROBOTS[name](poses, **options)


def _ros1(
    poses: Mapping[str, Pose] | None,
    *,
    master: str | None = None,
    node_name: str = "ctxmem",
    camera_topic: str | None = None,
    action: str = "move_base",
    cmd_vel: str = "/cmd_vel",
    timeout: float = 120.0,
) -> RobotConnection:
    from ctxmem.robot import ros1

    ros1.connect(master, node_name)
    camera = ros1.RosCamera(camera_topic or ros1.DEFAULT_CAMERA_TOPIC)
    navigator = None
    if poses is not None:
        navigator = ros1.MoveBaseNavigator(poses, action=action, cmd_vel=cmd_vel, timeout=timeout)
    return RobotConnection(camera, navigator, ros1.ros_now, camera.close)


register_robot("ros1", _ros1)


# -- the database's clock --------------------------------------------------------------------
def database_clock(
    reminder: GroceryReminder,
    *,
    start: date | None = None,
    timezone: str | None = None,
    day_change: time | None = None,
    now: datetime | None = None,
    time_source: Callable[[], datetime] = utc_now,
) -> Clock:
    """The clock ``reminder``'s days are counted with.

    A database that keeps a clock (:func:`keep_clock`) gives it; a value given
    here must then equal the kept one. Otherwise a new clock is made from the
    values given: day 1 is ``start``, or by default the logical day holding
    ``now`` (default: the current time); the zone is this machine's unless
    given; days change at 04:00 unless ``day_change`` says otherwise.
    Nothing is written: :func:`keep_clock` records it.

    Raises
    ------
    ValidationError
        A value differs from the one the database keeps, or is malformed.
    """
    owner = "database_clock"
    if not isinstance(reminder, GroceryReminder):
        raise ValidationError(must("reminder", owner, "a GroceryReminder", reminder))
    stored = reminder.setting(CLOCK_SETTING) if reminder.durable else None
    if stored is not None:
        clock = Clock.from_dict(stored, time_source=time_source)
        kept = clock.as_dict()
        given = {
            "start": None if start is None else start.isoformat(),
            "timezone": timezone,
            "day_change": None if day_change is None else day_change.isoformat("minutes"),
        }
        for key, value in given.items():
            if value is not None and value != kept[key]:
                raise ValidationError(
                    must(
                        key,
                        f"the clock of {reminder.path}",
                        f"{kept[key]!r}, the value the database keeps (or left out)",
                        value,
                    )
                )
        return clock
    first: date | datetime
    if start is not None:
        first = start
    else:
        first = (now if now is not None else time_source()).astimezone(UTC)
    return Clock(
        first,
        timezone=timezone,
        day_change=DEFAULT_DAY_CHANGE if day_change is None else day_change,
        time_source=time_source,
    )


def keep_clock(reminder: GroceryReminder, clock: Clock) -> None:
    """Record ``clock`` in ``reminder``'s database for good (nothing for an in-memory one).

    Raises
    ------
    StoreError
        The database keeps another clock, or is read-only.
    """
    if reminder.durable:
        reminder.record_setting(CLOCK_SETTING, clock.as_dict())


# -- the schedule ----------------------------------------------------------------------------
@dataclass(frozen=True)
class PatrolSchedule:
    """When the day's patrol rounds are, and how many visits each makes.

    Parameters
    ----------
    times : sequence of datetime.time or str
        Local times of day (``"09:00"``, ``time(9)``), in the clock's zone. A
        time before the clock's day change belongs to the evening of the
        logical day (01:00 with the default 04:00 is late on the day before).
    visits : int, default 1
        Visits per round.

    Examples
    --------
    >>> from datetime import date
    >>> schedule = PatrolSchedule(["09:00", "19:30", "01:00"], visits=2)
    >>> clock = Clock(date(2026, 3, 1), timezone="UTC")
    >>> [t.isoformat() for t in schedule.rounds(clock, 1)]
    ['2026-03-01T09:00:00+00:00', '2026-03-01T19:30:00+00:00', '2026-03-02T01:00:00+00:00']
    """

    times: Sequence[time | str]
    visits: int = 1
    _times: tuple[time, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        owner = "PatrolSchedule"
        if isinstance(self.times, str) or not isinstance(self.times, Iterable):
            raise ValidationError(must("times", owner, "a sequence of times of day", self.times))
        parsed = []
        for t in self.times:
            if isinstance(t, str):
                t = parse_time_of_day(t, "times", owner)
            if not isinstance(t, time) or t.tzinfo is not None:
                raise ValidationError(
                    must("times", owner, "local times of day (datetime.time or 'HH:MM')", t)
                )
            parsed.append(t.replace(fold=0))
        if not parsed:
            raise ValidationError(must("times", owner, "at least one time", self.times))
        if len(set(parsed)) != len(parsed):
            raise ValidationError(must("times", owner, "times each given once", self.times))
        object.__setattr__(self, "times", tuple(sorted(parsed)))
        object.__setattr__(self, "_times", tuple(sorted(parsed)))
        check_int(self.visits, "visits", owner, low=1, high=200)

    def rounds(self, clock: Clock, day: int) -> list[datetime]:
        """The moments (UTC) of logical ``day``'s rounds, in order.

        A time the clocks skip that day (a daylight-saving jump) moves to
        just after the jump; one they repeat is the first occurrence.
        """
        begin, end = clock.bounds(day)
        local_date = begin.astimezone(clock.zone).date()
        out = []
        for t in self._times:
            d = local_date if t >= clock.day_change else local_date + timedelta(days=1)
            moment = datetime.combine(d, t).replace(tzinfo=clock.zone).astimezone(UTC)
            out.append(min(max(moment, begin), end - timedelta(microseconds=1)))
        return sorted(out)


# -- the service -----------------------------------------------------------------------------
@dataclass
class RoundRecord:
    """One patrol round of :class:`PatrolService`.

    Attributes
    ----------
    day : int
    at : datetime.datetime
        When the round was due (UTC).
    visits_planned, visits_done : int
    visited : list of str
    failures : dict of str to int
        The failures of this round alone.
    stopped : bool
        A stop request cut the round short (a visit under way then is not observed).
    """

    day: int
    at: datetime
    visits_planned: int = 0
    visits_done: int = 0
    visited: list[str] = field(default_factory=list)
    failures: dict[str, int] = field(default_factory=dict)
    stopped: bool = False


def _patrol_round(loop: PatrolLoop, day: int, at: datetime, visits: int) -> RoundRecord:
    """``loop.patrol_day(day, visits)``, with what this round alone did."""
    before = loop.open_day
    done = 0 if before is None or before.day != day else before.visits_done
    seen = 0 if before is None or before.day != day else len(before.visited)
    failed = {} if before is None or before.day != day else dict(before.failures)
    record = loop.patrol_day(day, visits)
    return RoundRecord(
        day,
        at,
        visits,
        record.visits_done - done,
        record.visited[seen:],
        {k: n - failed.get(k, 0) for k, n in record.failures.items() if n - failed.get(k, 0) > 0},
        loop.stop.is_set(),
    )


def patrol_now(
    loop: PatrolLoop, clock: Clock, visits: int, now: datetime | None = None
) -> tuple[list[DayRecord], RoundRecord]:
    """One round now: close the days the clock has left behind, then ``visits`` visits today.

    Returns the records of the days closed, and the round's.
    """
    moment = clock.now() if now is None else now
    closed = loop.catch_up(clock, moment)
    return closed, _patrol_round(loop, clock.day_of(moment), moment, visits)


class PatrolService:
    """The patrol left running: each round at its time, each day closed when it ends.

    Parameters
    ----------
    loop : PatrolLoop
        Its ``stop`` event stops the service, and its ``sleep`` waits.
    clock : Clock
        Gives the current time (its ``time_source``) and the days.
    schedule : PatrolSchedule
    on_record : callable, optional
        Called with each :class:`~ctxmem.robot.DayRecord` closed and each
        :class:`RoundRecord`, as they happen.
    max_sleep : float, default 60.0
        The longest wait between two looks at the clock (so that a clock set
        forward is noticed).

    Notes
    -----
    On its first step the service closes the days the database left open
    (:meth:`PatrolLoop.catch_up`). Rounds whose time passed before it started
    are not made up, except the latest one of today when no view was recorded
    since its time (a service restarted at 09:05 patrols the 09:00 round once).
    A round that comes due while another runs is done once, when that one ends.
    """

    def __init__(
        self,
        loop: PatrolLoop,
        clock: Clock,
        schedule: PatrolSchedule,
        *,
        on_record: Callable[[DayRecord | RoundRecord], Any] | None = None,
        max_sleep: float = 60.0,
    ) -> None:
        owner = "PatrolService"
        if not isinstance(loop, PatrolLoop):
            raise ValidationError(must("loop", owner, "a PatrolLoop", loop))
        if not isinstance(clock, Clock):
            raise ValidationError(must("clock", owner, "a Clock", clock))
        if not isinstance(schedule, PatrolSchedule):
            raise ValidationError(must("schedule", owner, "a PatrolSchedule", schedule))
        if on_record is not None and not callable(on_record):
            raise ValidationError(must("on_record", owner, "a callable or None", on_record))
        self.loop = loop
        self.clock = clock
        self.schedule = schedule
        self.on_record = on_record
        self.max_sleep = check_number(max_sleep, "max_sleep", owner, low=0.0, low_inclusive=False)
        self._done: set[datetime] = set()
        self._started = False

    @property
    def stop(self) -> threading.Event:
        """The loop's stop event: set it to end :meth:`run` after the current step."""
        return self.loop.stop

    def _emit(self, record: DayRecord | RoundRecord) -> None:
        if self.on_record is not None:
            self.on_record(record)

    def _viewed_since(self, day: int, moment: datetime) -> bool:
        reminder = self.loop.reminder
        if not reminder.durable:
            return False
        return any(e.time >= moment for e in reminder.history(kind="observe", day=day))

    def step(self) -> list[DayRecord | RoundRecord]:
        """Close the days that ended, then patrol the round that is due, if any."""
        t = self.clock.now()
        out: list[DayRecord | RoundRecord] = []
        for record in self.loop.catch_up(self.clock, t):
            out.append(record)
            self._emit(record)
        if self.loop.stop.is_set():
            return out
        today = self.clock.day_of(t)
        due = [m for m in self.schedule.rounds(self.clock, today) if m <= t]
        due = [m for m in due if m not in self._done]
        first, self._started = not self._started, True
        if not due:
            return out
        self._done.update(due)
        if first and self._viewed_since(today, due[-1]):
            logger.info("the round of %s was patrolled before the restart", due[-1].isoformat())
            return out
        logger.info("patrol round of day %d due at %s", today, due[-1].isoformat())
        round_ = _patrol_round(self.loop, today, due[-1], self.schedule.visits)
        out.append(round_)
        self._emit(round_)
        return out

    def next_wake(self, t: datetime) -> datetime:
        """When something is next due after ``t``: a round, or the end of the day."""
        today = self.clock.day_of(t)
        end = self.clock.bounds(today)[1]
        later = [
            m
            for day in (today, today + 1)
            for m in self.schedule.rounds(self.clock, day)
            if m > t and m not in self._done
        ]
        return min([end, *later])

    def run(self) -> None:
        """Step, then sleep until the next round or day's end, until the stop event is set."""
        while not self.loop.stop.is_set():
            self.step()
            if self.loop.stop.is_set():
                break
            t = self.clock.now()
            wait = (self.next_wake(t) - t).total_seconds()
            self.loop.sleep(min(self.max_sleep, max(wait, 0.0)))
        logger.info("patrol service stopped")
