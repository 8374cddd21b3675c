"""The robot commands: ``ctxmem teach``, ``patrol``, ``run`` and ``replay``.

``teach`` records views of the context the robot stands in, ``patrol`` makes one patrol
round now, ``run`` is the patrol as a long-running service, and ``replay`` feeds a recorded
bag into a database. Each checks everything it can (the database, the poses, the perceiver,
the clock) before it connects to the robot, and writes nothing before then. ``patrol``,
``run`` and ``replay`` drive the database's days: each holds its driver lock
(:class:`~ctxmem.robot.driver.DriverLock`) from before it opens the database to its end,
so a second one is refused at once, naming the first.
"""

from __future__ import annotations

import contextlib
import json
import logging
import sys
import threading
from collections.abc import Mapping, Sequence
from datetime import UTC, date, datetime, time
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO

from ctxmem.cli.options import (
    add_camera_topic,
    add_clock,
    add_command,
    add_database,
    add_int,
    add_log_level,
    add_new_database,
    add_output,
    add_patrol,
    add_perceiver,
    add_robot,
    add_visit,
    check_robot,
    connect_robot_of,
    name_parameters,
    new_database_params,
    perceiver_of,
    visit_of,
)
from ctxmem.exceptions import (
    NotFittedError,
    RobotError,
    UnknownContextError,
    ValidationError,
)

if TYPE_CHECKING:
    from ctxmem.robot.clock import Clock
    from ctxmem.robot.driver import DriverLock
    from ctxmem.robot.fetch_adapter import DayRecord
    from ctxmem.robot.runtime import RobotConnection, RoundRecord
    from ctxmem.runtime import GroceryReminder

__all__ = ["DEFAULT_TIMES", "register"]

#: The patrol times of ``ctxmem run`` when ``--times`` is not given.
DEFAULT_TIMES = "09:00,13:00,18:00"


def register(subparsers: Any) -> None:
    """Add ``ctxmem teach``, ``patrol``, ``run`` and ``replay`` to the ``ctxmem`` parser."""

    teach = add_command(subparsers, "teach", _cmd_teach)
    add_database(teach, "the database (created if absent)")
    teach.add_argument("--context", required=True, metavar="NAME", help="where the robot is")
    add_int(teach, "--views", 1, 200, default=5, help="views (default: 5)", metavar=None)
    teach.add_argument(
        "--new-context",
        action="store_true",
        help="teach a new place even if its name is close to a taught one's (by default "
        "'kitchn' beside 'kitchen' is refused as a slip)",
    )
    teach.add_argument(
        "--allow-empty",
        action="store_true",
        help="teach views that show no object too (by default they are skipped: a camera "
        "pointed at a wall would teach the place as one where nothing is)",
    )
    add_new_database(teach)
    add_robot(teach, navigation=False)
    add_perceiver(teach)
    add_output(teach, json_help="print what was taught as JSON")

    patrol = add_command(subparsers, "patrol", _cmd_patrol)
    add_database(patrol, "the database of a taught, learned reminder")
    add_robot(patrol, navigation=True)
    add_int(patrol, "--visits", 1, 200, default=3, help="visits (default: 3)", metavar=None)
    add_patrol(patrol)
    add_perceiver(patrol)
    add_clock(patrol)
    patrol.add_argument(
        "--now",
        metavar="TIME",
        help="the moment the round counts as, ISO 8601 with its offset (default: now; for "
        "trials and tests)",
    )
    patrol.add_argument(
        "--rehearse",
        action="store_true",
        help="allow a --now after today: a rehearsal, whose days block real use of the "
        "database until they come (rehearse on a copy)",
    )
    add_output(patrol, json_help="print the round and the days closed as JSON")

    run = add_command(subparsers, "run", _cmd_run)
    add_database(run, "the database of a taught, learned reminder")
    add_robot(run, navigation=True)
    run.add_argument(
        "--times",
        default=DEFAULT_TIMES,
        metavar="HH:MM,...",
        help="local times of the day's patrol rounds (default: %(default)s)",
    )
    add_int(
        run,
        "--visits",
        1,
        200,
        default=1,
        help="visits per round (default: %(default)s)",
        metavar=None,
    )
    add_patrol(run)
    add_perceiver(run)
    add_clock(run)
    add_output(run, json_help="print one JSON object per line (JSON Lines)")

    replay = add_command(subparsers, "replay", _cmd_replay)
    replay.add_argument("bag", metavar="BAG", help="a ROS 1 .bag file or a ROS 2 bag folder")
    add_database(replay, "the database of a taught, learned reminder")
    where = replay.add_mutually_exclusive_group(required=True)
    where.add_argument(
        "--contexts", metavar="FILE", help="JSON list of {context, start, end} time ranges"
    )
    where.add_argument(
        "--context-topic", metavar="T", help="a std_msgs/String topic naming the context"
    )
    add_camera_topic(replay)
    add_visit(replay)
    add_perceiver(replay)
    add_clock(replay)
    name_parameters(replay, clock="'--start' option (or the clock the database keeps)")
    replay.add_argument("--quiet", action="store_true", help="no progress bar")
    replay.add_argument("--json", action="store_true", help="print the summary as JSON")
    add_log_level(replay)


# -- checking what was given -----------------------------------------------------------------
def _parse_date(text: str | None, flag: str) -> date | None:

    if text is None:
        return None
    try:
        return date.fromisoformat(text)
    except ValueError:
        raise ValidationError(
            f"The {flag!r} option must be a date YYYY-MM-DD. Got {text!r} instead."
        ) from None


def _parse_moment(text: str | None, flag: str) -> datetime | None:

    if text is None:
        return None
    try:
        moment = datetime.fromisoformat(text)
    except ValueError:
        moment = None
    if moment is None or moment.tzinfo is None or moment.utcoffset() is None:
        raise ValidationError(
            f"The {flag!r} option must be a moment in ISO 8601 with its offset "
            f"(2026-03-01T09:00+01:00). Got {text!r} instead."
        )
    return moment


def _day_change(text: str | None) -> time | None:
    from ctxmem.robot.clock import parse_time_of_day

    return None if text is None else parse_time_of_day(text, "--day-change", "ctxmem")


def _clock(args: Any, reminder: GroceryReminder, now: datetime | None = None) -> Clock:
    """The database's clock, with the command line's values checked against it."""
    from ctxmem.robot.runtime import database_clock

    return database_clock(
        reminder,
        start=_parse_date(args.start, "--start"),
        timezone=args.timezone,
        day_change=_day_change(args.day_change),
        now=now,
    )


def _check_moment(args: Any, reminder: GroceryReminder, clock: Clock, now: datetime | None) -> None:
    """The round's moment (``--now``, or this machine's time) is one the database can use."""
    from ctxmem.robot.clock import days_to_close
    from ctxmem.robot.runtime import CLOCK_SETTING

    moment = clock.time_source() if now is None else now
    begin = clock.bounds(1)[0]
    if now is not None:
        _check_rehearsal(args, reminder, clock, now)
    if moment < begin:
        if now is not None:
            raise ValidationError(
                f"The '--now' option must be a moment at or after the start of day 1 of "
                f"{reminder.path} ({begin.isoformat()}). Got {args.now!r} instead."
            )
        if reminder.setting(CLOCK_SETTING) is not None:
            held = f"Day 1 of {reminder.path} (the clock it keeps) begins {begin.isoformat()}"
            raise ValidationError(_ahead_of_the_clock(reminder, clock, held, moment, begin))
        raise ValidationError(
            f"The '--start' option must be a date no later than today (day 1 of "
            f"{reminder.path} begins {begin.isoformat()}; this machine's clock says "
            f"{moment.isoformat()}). Got {clock.as_dict()['start']!r} instead."
        )
    today = clock.day_of(moment)
    last_seen = reminder.stcm.observations[-1].day if reminder.stcm.observations else None
    used = max((d for d in (reminder.last_closed_day, last_seen) if d is not None), default=0)
    if used > today:
        what = "closed" if used == reminder.last_closed_day else "patrolled"
        if now is not None:
            raise ValidationError(
                f"The '--now' option must be a moment of day {used} or later ({reminder.path} "
                f"already {what} day {used}, which begins {clock.bounds(used)[0].isoformat()}). "
                f"Got {args.now!r}, a moment of day {today}, instead."
            )
        until = clock.bounds(used)[0]
        held = f"{reminder.path} already {what} day {used}, which begins {until.isoformat()}"
        raise ValidationError(_ahead_of_the_clock(reminder, clock, held, moment, until))
    days_to_close(reminder, clock, now)  # the clock agrees with what the database holds


def _check_rehearsal(args: Any, reminder: GroceryReminder, clock: Clock, now: datetime) -> None:
    """A ``--now`` on a day after this machine's today needs ``--rehearse``.

    Such a round records days that have not come yet, and a database's days never go
    back: real use of it is then refused until they come.
    """
    machine = clock.time_source()
    today = clock.day_of(machine) if machine >= clock.bounds(1)[0] else 0
    day = clock.day_of(now) if now >= clock.bounds(1)[0] else 0
    if day <= today or args.rehearse:
        return
    raise ValidationError(
        f"The '--now' option must be a moment no later than today ({machine.date().isoformat()} "
        f"by this machine's clock) unless it is a rehearsal: a round on "
        f"{now.date().isoformat()} records that day in {reminder.path}, whose days never go "
        "back, and real use of it is then refused until that day comes. Rehearse on a copy "
        f"of the database, with '--rehearse'. Got {args.now!r} instead."
    )


def _rehearsed_event(reminder: GroceryReminder, clock: Clock) -> Any:
    """The latest event the database recorded before its day began (a rehearsal's), or None."""
    ahead = [
        e
        for e in reminder.history()
        if e.day is not None and e.day >= 1 and e.time < clock.bounds(e.day)[0]
    ]
    return ahead[-1] if ahead else None


def _ahead_of_the_clock(
    reminder: GroceryReminder, clock: Clock, held: str, moment: datetime, until: datetime
) -> str:
    """Why ``reminder``'s database cannot be used at ``moment``: what it ``held`` is later.

    When the database recorded a day before that day began, it was a rehearsal (a
    ``--now`` in the future): the message says so, and how to go on. Otherwise this
    machine's clock is behind.
    """
    db = reminder.path
    held += f", and this machine's clock says {moment.isoformat()}"
    event = _rehearsed_event(reminder, clock)
    if event is None:
        return (
            f"{held}: check the machine's clock (a database's days never go back; a rehearsal "
            "with a future '--now' may have kept this clock)."
        )
    when = event.time.astimezone(UTC).isoformat(timespec="minutes")
    return (
        f"{held}. It recorded day {event.day} at {when}, before that day began: a rehearsal "
        f"with a future '--now'. A database's days never go back, so real use of {db} waits "
        f"until {until.isoformat()}. To go on now, use a copy of the database made before the "
        "rehearsal, or teach a new one; 'ctxmem patrol --now TIME --rehearse' goes on "
        "rehearsing in this one."
    )


def _database_file(db: str) -> str:
    """``db`` if it names an existing, non-empty file, else :class:`ValidationError`."""
    from ctxmem.runtime import MEMORY

    if not db.strip() or db == MEMORY or not Path(db).is_file() or Path(db).stat().st_size == 0:
        raise ValidationError(
            f"The '--db' option must be the database file of a taught reminder. Got {db!r} instead."
        )
    return db


def _existing_database(db: str) -> GroceryReminder:
    """The database ``db`` names, opened for writing; it must exist already."""
    from ctxmem.runtime import GroceryReminder

    return GroceryReminder.open(_database_file(db))


def _driving(db: str, command: str) -> DriverLock:
    """The driver lock of the database ``db`` names, taken for ``command`` (``ctxmem run``).

    Raises :class:`~ctxmem.exceptions.DriverBusyError` at once when another program holds it.
    """
    from ctxmem.robot.driver import DriverLock

    return DriverLock(_database_file(db), command=command).acquire()


def _learned(reminder: GroceryReminder) -> None:

    if not reminder.ltcm.is_learned():
        raise NotFittedError(
            f"{reminder.path} has not learned its contexts yet: teach every context "
            f"('ctxmem teach'), then run 'ctxmem learn --db {reminder.path}'."
        )


def _patrol_policy(args: Any, reminder: GroceryReminder) -> Any:
    from ctxmem.reasoning.patrol import ScheduledPatrol

    if args.schedule is None:
        return args.patrol
    if args.patrol != "random":
        raise ValidationError(
            "The '--schedule' option replaces '--patrol'; give one of them. "
            f"Got --patrol {args.patrol!r} as well instead."
        )
    tour = [c.strip() for c in args.schedule.split(",")]
    for c in tour:
        if c not in reminder.patrolled_contexts:
            shown = ", ".join(repr(x) for x in reminder.patrolled_contexts)
            raise UnknownContextError(
                f"The '--schedule' option must list patrolled contexts ({shown}). "
                f"Got {c!r} instead."
            )
    return ScheduledPatrol(tour)


#: The name of the handler that shows ctxmem's log on stderr (one per process).
LOG_HANDLER = "ctxmem-stderr"


def _configure_logging(level: str) -> None:
    """Show ctxmem's log (``ctxmem.robot`` and the rest) on stderr from ``level`` up.

    The handler belongs to the ``ctxmem`` logger, not to the root logger, which a
    middleware may take over (``rospy.init_node`` gives it its log file alone; the ROS
    binding keeps ctxmem's loggers as they were). Records still reach the root's handlers
    too. Calling it again replaces the handler (the stderr of now, the new level).
    """
    log = logging.getLogger("ctxmem")
    for old in [h for h in log.handlers if h.get_name() == LOG_HANDLER]:
        log.removeHandler(old)
    handler = logging.StreamHandler(sys.stderr)
    handler.set_name(LOG_HANDLER)
    handler.setFormatter(logging.Formatter("%(asctime)s %(name)s %(levelname)s: %(message)s"))
    log.addHandler(handler)
    log.setLevel(getattr(logging, level.upper()))


# -- printing ---------------------------------------------------------------------------------
def _failures_text(failures: Mapping[str, int]) -> str:
    return ", ".join(f"{k} {n}" for k, n in sorted(failures.items()))


def day_document(record: DayRecord) -> dict[str, Any]:
    """A closed (or stopped) day as a JSON-ready dict."""
    report = record.report
    return {
        "event": "day",
        "day": record.day,
        "closed": record.closed,
        "visits_planned": record.visits_planned,
        "visits_done": record.visits_done,
        "visited": list(record.visited),
        "frames": record.frames,
        "failures": dict(record.failures),
        "stopped": record.stopped,
        "storage_seen": list(record.storage_seen),
        "report": None
        if report is None
        else {"missing": list(report.missing), "in_storage": list(report.in_storage)},
    }


def round_document(record: RoundRecord) -> dict[str, Any]:
    """A patrol round as a JSON-ready dict."""
    return {
        "event": "round",
        "day": record.day,
        "at": record.at.astimezone(UTC).isoformat(),
        "visits_planned": record.visits_planned,
        "visits_done": record.visits_done,
        "visited": list(record.visited),
        "failures": dict(record.failures),
        "stopped": record.stopped,
    }


def _day_line(record: DayRecord) -> str:
    line = f"day {record.day} closed"
    if record.visits_planned:
        line += f" ({record.visits_done}/{record.visits_planned} visits)"
    report = record.report
    if report is not None:
        missing = ", ".join(report.missing) or "nothing"
        line += f": to buy {missing}"
        if report.in_storage:
            line += f" (in storage: {', '.join(report.in_storage)})"
    elif record.closed:
        line += ": no report due"
    if record.storage_seen:
        line += f"; looked into {', '.join(record.storage_seen)}"
    if record.failures:
        line += f"; failures: {_failures_text(record.failures)}"
    return line


def _round_line(record: RoundRecord) -> str:
    line = f"day {record.day} round: {record.visits_done}/{record.visits_planned} visits"
    if record.visited:
        line += f" ({', '.join(record.visited)})"
    if record.failures:
        line += f"; failures: {_failures_text(record.failures)}"
    if record.stopped:
        line += "; stopped"
    return line


def _emit(record: Any, as_json: bool, stream: TextIO | None = None) -> None:
    from ctxmem.robot.runtime import RoundRecord

    out = sys.stdout if stream is None else stream
    if isinstance(record, RoundRecord):
        doc, line = round_document(record), _round_line(record)
    else:
        doc, line = day_document(record), _day_line(record)
    out.write((json.dumps(doc) if as_json else line) + "\n")
    out.flush()


# -- teach -------------------------------------------------------------------------------------
def _cmd_teach(args: Any) -> int:
    """Record views of the context the robot stands in.

    Take --views frames from the robot's camera, perceive them and teach them as views of --context
    in the database (created if absent). Teach every context, then run 'ctxmem learn --db FILE'.
    """
    from ctxmem.encoding import Detection
    from ctxmem.robot.fetch_adapter import teach_context
    from ctxmem.runtime import MEMORY, GroceryReminder

    _configure_logging(args.log_level)
    check_robot(args)
    if not args.context.strip():
        raise ValidationError(
            f"The '--context' option must be a name. Got {args.context!r} instead."
        )
    db = Path(args.db)
    if not args.db.strip() or args.db == MEMORY or db.is_dir():
        raise ValidationError(
            f"The '--db' option must be a database file. Got {args.db!r} instead."
        )
    if not db.parent.is_dir():
        raise ValidationError(
            f"The '--db' option must be a file in an existing folder. Got {args.db!r} instead."
        )
    params = new_database_params(args)
    exists = db.is_file() and db.stat().st_size > 0
    # An existing database is checked (a ctxmem one, the same parameters) before the robot is
    # reached; a new one is created only once a view was taken.
    reminder: GroceryReminder | None = GroceryReminder.open(args.db, **params) if exists else None
    try:
        if reminder is None:
            GroceryReminder(**params)  # the parameters are checked before the robot is reached
        perceiver = perceiver_of(args)
        views: list[list[Detection]] = []

        class _Views(GroceryReminder):
            def teach(self, context: str, detections: Any, **_: Any) -> None:
                views.append(list(detections))

        # The place's name as the database will keep it: a near duplicate of a taught place
        # fails here, before the robot is reached.
        context = _place_name(reminder or GroceryReminder(**params), args)
        robot = connect_robot_of(args, None)
        try:
            taken = teach_context(
                _Views(**params),
                robot.camera,
                perceiver,
                context,
                args.views,
                timeout=args.frame_timeout,
                allow_empty=args.allow_empty,
                new_context=True,
            )
        finally:
            robot.close()
        if not taken:
            raise RobotError(
                f"No view of {context!r} could be taken: no frame came from "
                f"{args.camera_topic} within {args.frame_timeout:g} s, perception failed, or "
                "no view showed an object (--log-level info shows which; --allow-empty "
                "teaches empty views). Nothing was written."
            )
        if reminder is None:
            reminder = GroceryReminder.open(args.db, **params)
        for view in views:
            reminder.teach(context, view, allow_empty=args.allow_empty, new_context=True)
        labels = sorted({d.label for view in views for d in view})
        doc = {
            "db": args.db,
            "context": context,
            "views": taken,
            "asked": args.views,
            "labels": labels,
            "contexts": list(reminder.contexts),
            "learned": reminder.ltcm.is_learned(),
        }
    finally:
        if reminder is not None:
            reminder.close()
    if args.json:
        print(json.dumps(doc, indent=2))
        return 0
    seen = ", ".join(labels) or "no object"
    print(f"taught {taken} of {args.views} views of {doc['context']!r} (seen: {seen})")
    then = (
        "it learns them again at its next patrol, or run"
        if doc["learned"]
        else "when all are taught, run"
    )
    print(f"contexts taught: {', '.join(doc['contexts'])}; {then} 'ctxmem learn --db {args.db}'")
    return 0


def _place_name(reminder: GroceryReminder, args: Any) -> str:
    """``--context`` as the database keeps it; a near duplicate of a taught place is refused
    in the command's own words."""
    from ctxmem.encoding import near_duplicates

    try:
        return reminder.place_name(args.context, new_context=args.new_context)
    except ValidationError:
        close = near_duplicates(args.context, (*reminder.contexts, *reminder.ltcm.storage))
        if not close:
            raise
        raise ValidationError(
            f"The '--context' option names a new place, {args.context!r}, close to the taught "
            f"{close[0]!r}: did you mean {close[0]!r}? Give '--new-context' to teach a new "
            "place of this name."
        ) from None


# -- patrol and run ------------------------------------------------------------------------------
def _prepare(
    args: Any, held: contextlib.ExitStack, command: str
) -> tuple[GroceryReminder, Clock, Any, Any, datetime | None]:
    """Everything ``patrol`` and ``run`` check before they reach the robot.

    The driver lock and the database are held by ``held`` until the command ends.
    """
    from ctxmem.robot.fetch_adapter import load_poses

    check_robot(args)
    now = _parse_moment(getattr(args, "now", None), "--now")
    if getattr(args, "rehearse", False) and now is None:
        raise ValidationError(
            "The '--rehearse' option is for a rehearsal at the moment '--now' gives. "
            "Got '--rehearse' without '--now' instead."
        )
    held.enter_context(_driving(args.db, command))
    reminder = held.enter_context(_existing_database(args.db))
    _learned(reminder)
    if not Path(args.poses).is_file():
        raise ValidationError(
            "The '--poses' option must name a poses file (JSON or YAML). "
            f"Got {args.poses!r}, which is not a file, instead."
        )
    poses = load_poses(args.poses, reminder.contexts)
    policy = _patrol_policy(args, reminder)
    clock = _clock(args, reminder, now)
    _check_moment(args, reminder, clock, now)
    perceiver = perceiver_of(args)
    return reminder, clock, (poses, policy), perceiver, now


def _loop(
    args: Any,
    reminder: Any,
    robot: RobotConnection,
    policy: Any,
    perceiver: Any,
    stop: threading.Event,
) -> Any:
    from ctxmem.robot.fetch_adapter import PatrolLoop

    assert robot.navigator is not None
    return PatrolLoop(
        reminder,
        robot.camera,
        robot.navigator,
        perceiver,
        policy,
        frame_timeout=args.frame_timeout,
        **visit_of(args),
        rng=args.seed,
        now=robot.now,
        stop=stop,
    )


def _cmd_patrol(args: Any) -> int:
    """One patrol round now, then exit.

    Close the days the clock has passed (looking into storage when a report is due), make --visits
    visits today, print what happened, and exit. What to run first on a real robot.
    """
    from ctxmem.robot.fetch_adapter import install_stop_handlers
    from ctxmem.robot.runtime import keep_clock, patrol_now

    _configure_logging(args.log_level)
    stop = threading.Event()
    restore = install_stop_handlers(stop)  # first: a signal from now on ends it cleanly
    try:
        with contextlib.ExitStack() as held:
            reminder, clock, (poses, policy), perceiver, now = _prepare(args, held, "ctxmem patrol")
            robot = connect_robot_of(args, poses)
            try:
                loop = _loop(args, reminder, robot, policy, perceiver, stop)
                keep_clock(reminder, clock)
                closed, round_ = patrol_now(loop, clock, args.visits, now)
            finally:
                robot.close()
    finally:
        restore()
    if args.json:
        doc = {
            "days_closed": [day_document(r) for r in closed],
            "round": round_document(round_),
        }
        print(json.dumps(doc, indent=2))
        return 0
    for record in closed:
        _emit(record, False)
    _emit(round_, False)
    return 0


def _cmd_run(args: Any) -> int:
    """The patrol as a long-running service.

    Patrol at the --times of each day and close each day when the clock passes its end (after a
    restart, every day skipped, in order). Prints a line per round and per day closed; stops cleanly
    on SIGINT or SIGTERM (exit status 0).
    """
    from ctxmem.robot.fetch_adapter import install_stop_handlers
    from ctxmem.robot.runtime import PatrolSchedule, PatrolService, keep_clock

    _configure_logging(args.log_level)
    stop = threading.Event()
    restore = install_stop_handlers(stop)  # first: a signal from now on ends it cleanly
    try:
        schedule = PatrolSchedule(_times(args.times), visits=args.visits)
        with contextlib.ExitStack() as held:
            reminder, clock, (poses, policy), perceiver, _ = _prepare(args, held, "ctxmem run")
            robot = connect_robot_of(args, poses)
            try:
                loop = _loop(args, reminder, robot, policy, perceiver, stop)
                keep_clock(reminder, clock)
                service = PatrolService(
                    loop, clock, schedule, on_record=lambda r: _emit(r, args.json)
                )
                logging.getLogger("ctxmem.robot").info(
                    "patrolling %s at %s", reminder.path, ", ".join(args.times.split(","))
                )
                service.run()
            finally:
                robot.close()
    finally:
        restore()
    return 0


def _times(text: str) -> Sequence[str]:

    times = [t.strip() for t in text.split(",")]
    if not text.strip() or any(not t for t in times):
        raise ValidationError(
            f"The '--times' option must be local times HH:MM separated by commas. "
            f"Got {text!r} instead."
        )
    from ctxmem.robot.clock import parse_time_of_day

    for t in times:
        parse_time_of_day(t, "--times", "ctxmem run")
    return times


# -- replay --------------------------------------------------------------------------------------
class _ProgressBar:
    """A one-line bar on ``stream``, redrawn when it changes by a percent."""

    def __init__(self, stream: TextIO) -> None:
        self.stream = stream
        self.shown = -1

    def __call__(self, done: int, total: int) -> None:
        pct = 100 if total <= 0 else min(100, done * 100 // total)
        if pct == self.shown:
            return
        self.shown = pct
        bar = "#" * (pct * 30 // 100)
        self.stream.write(f"\rreplay [{bar:<30}] {pct:3d}% {done}/{total} frames")
        self.stream.flush()

    def close(self) -> None:
        if self.shown >= 0:
            self.stream.write("\n")
            self.stream.flush()


def _cmd_replay(args: Any) -> int:
    """Replay a recorded ROS 1 or ROS 2 bag into a ctxmem database.

    Read the camera frames of a bag, find the context of each (from a std_msgs/String topic or a
    JSON file of time ranges), perceive them and observe them in the database's reminder, closing
    days as the bag's time passes. Everything is checked before the first write. Needs rosbags (pip
    install 'ctxmem[replay]').
    """
    _configure_logging(args.log_level)
    with _driving(args.db, "ctxmem replay"), _existing_database(args.db) as reminder:
        return _replay(args, reminder)


def _replay(args: Any, reminder: GroceryReminder) -> int:
    """``ctxmem replay`` on the open database ``reminder`` (its driver lock held)."""
    from ctxmem.robot.replay import replay_bag
    from ctxmem.robot.runtime import CLOCK_SETTING, keep_clock

    _learned(reminder)
    _parse_date(args.start, "--start")
    _day_change(args.day_change)
    perceiver = perceiver_of(args)
    clock: Clock | None = None
    if reminder.setting(CLOCK_SETTING) is not None or args.start is not None:
        clock = _clock(args, reminder)
    elif args.timezone is not None or args.day_change is not None:
        raise ValidationError(
            "The '--start' option must be given with '--timezone' or '--day-change' "
            "(the date of logical day 1). Got none instead."
        )
    # Without a clock, day 1 is the logical day of the bag's first frame (replay's default).
    bar = None if args.quiet or not sys.stderr.isatty() else _ProgressBar(sys.stderr)
    try:
        report = replay_bag(
            args.bag,
            reminder,
            perceiver,
            clock=clock,
            camera_topic=args.camera_topic,
            context_topic=args.context_topic,
            contexts=args.contexts,
            progress=bar,
            **visit_of(args),
        )
    finally:
        if bar is not None:
            bar.close()
    if report.clock is not None and report.visits:
        keep_clock(reminder, report.clock)
    summary = {
        "bag": str(report.bag),
        "frames_read": report.frames_read,
        "frames_used": report.frames_used,
        "moving_frames": report.moving_frames,
        "visits": [
            {"context": v.context, "day": v.day, "time": v.time.isoformat(), "frames": v.frames}
            for v in report.visits
        ],
        "failures": report.failures,
        "days": list(report.days),
        "reports": [
            {"day": r.day, "missing": list(r.missing), "in_storage": list(r.in_storage)}
            for r in report.reports
        ],
    }
    if args.json:
        print(json.dumps(summary, indent=2))
        return 0
    days = f"days {report.days[0]}-{report.days[1]}" if report.days else "no day"
    print(
        f"{report.bag}: {report.frames_read} frames, {report.frames_used} perceived, "
        f"{report.moving_frames} while moving; {len(report.visits)} visits, {days}"
    )
    for kind, n in sorted(report.failures.items()):
        print(f"  {kind}: {n}")
    for r in report.reports:
        missing = ", ".join(r.missing) or "nothing"
        spare = f" (in storage: {', '.join(r.in_storage)})" if r.in_storage else ""
        print(f"  day {r.day}: to buy {missing}{spare}")
    return 0
