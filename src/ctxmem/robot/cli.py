"""The robot commands: ``ctxmem teach``, ``patrol``, ``run`` and ``replay``.

``teach`` records views of the context the robot stands in, ``patrol`` makes one patrol
round now, ``run`` is the patrol as a long-running service, and ``replay`` feeds a recorded
bag into a database. Each checks everything it can (the database, the poses, the perceiver,
the clock) before it connects to the robot, and writes nothing before then.
"""

from __future__ import annotations

import importlib
import json
import logging
import sys
import threading
from collections.abc import Mapping, Sequence
from datetime import UTC, date, datetime, time
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO

if TYPE_CHECKING:
    from ctxmem.household import GroceryReminder
    from ctxmem.robot.clock import Clock
    from ctxmem.robot.fetch_adapter import DayRecord
    from ctxmem.robot.runtime import RobotConnection, RoundRecord
    from ctxmem.store import DurableReminder

__all__ = ["DEFAULT_REASONER", "DEFAULT_TIMES", "load_callable", "register"]

#: The reasoner of a database ``ctxmem teach`` creates, unless ``--reasoner`` says otherwise:
#: the probabilistic one, for which a place the robot could not see is no evidence of absence.
DEFAULT_REASONER = "probabilistic"
#: The patrol times of ``ctxmem run`` when ``--times`` is not given.
DEFAULT_TIMES = "09:00,13:00,18:00"
_CAMERA_TOPIC = "/head_camera/rgb/image_raw"  # = fetch_adapter.DEFAULT_CAMERA_TOPIC (a test checks)
_LOG_LEVELS = ("debug", "info", "warning", "error")


# -- options shared by the commands ----------------------------------------------------------
def _add_db(p: Any, help_text: str) -> None:
    p.add_argument("--db", required=True, metavar="FILE", help=help_text)


def _add_perceiver(p: Any) -> None:
    from ctxmem.cli import choice

    g = p.add_argument_group(
        "perception",
        "How frames become detections: your own callable, or by default the perception "
        "pipeline with the objects taught by 'ctxmem teach-objects'.",
    )
    g.add_argument(
        "--perceiver",
        metavar="MODULE:CALLABLE",
        help="your perception: a callable frame -> detections, imported from MODULE",
    )
    g.add_argument(
        "--objects",
        metavar="FILE",
        default=None,
        help="the taught objects (.npz of 'ctxmem teach-objects'; default: objects.npz)",
    )
    g.add_argument("--weights", metavar="FILE", help="the backbone's weights (for resnet18)")
    g.add_argument(
        "--detector",
        type=choice(("yolov3-tiny", "none")),
        default="yolov3-tiny",
        help="boxes from the packaged COCO yolov3-tiny, or none: the whole frame is one "
        "crop (default: %(default)s)",
    )
    g.add_argument("--device", help="cpu, cuda, cuda:N or mps (default: cuda if present)")


def _add_robot(p: Any, *, navigation: bool) -> None:
    from ctxmem.cli import number_option

    g = p.add_argument_group("robot")
    g.add_argument(
        "--robot",
        default="ros1",
        metavar="NAME|MODULE:CALLABLE",
        help="the robot's binding, or your factory (poses, **options) -> RobotConnection "
        "(default: %(default)s)",
    )
    g.add_argument("--master", metavar="URI", help="the ROS master (default: $ROS_MASTER_URI)")
    g.add_argument(
        "--node-name", default="ctxmem", help="this program's ROS node (default: %(default)s)"
    )
    g.add_argument(
        "--camera-topic",
        metavar="T",
        default=_CAMERA_TOPIC,
        help="a sensor_msgs/Image topic (default: %(default)s)",
    )
    g.add_argument(
        "--frame-timeout",
        type=number_option(0.0, low_inclusive=False),
        default=2.0,
        metavar="S",
        help="seconds to wait for a frame (default: %(default)s)",
    )
    if not navigation:
        return
    g.add_argument(
        "--poses",
        required=True,
        metavar="FILE",
        help="JSON (or YAML) mapping each context to its pose {x, y, yaw[, frame]}",
    )
    g.add_argument(
        "--move-base",
        default="move_base",
        metavar="NAME",
        help="the move_base action (default: %(default)s)",
    )
    g.add_argument(
        "--cmd-vel", default="/cmd_vel", metavar="T", help="velocity topic (default: %(default)s)"
    )
    g.add_argument(
        "--nav-timeout",
        type=number_option(0.0, low_inclusive=False),
        default=120.0,
        metavar="S",
        help="seconds a goal may take before it is cancelled (default: %(default)s)",
    )


def _add_visit(p: Any) -> None:
    from ctxmem.cli import int_option, number_option

    p.add_argument(
        "--frames",
        type=int_option(low=1, high=100),
        default=1,
        help="good frames per visit, merged into one view (default: %(default)s)",
    )
    p.add_argument(
        "--settle",
        type=number_option(0.0, 3600.0),
        default=1.0,
        metavar="S",
        help="seconds after arrival before frames count (default: %(default)s)",
    )


def _add_patrol(p: Any) -> None:
    from ctxmem.cli import choice, int_option

    _add_visit(p)
    p.add_argument(
        "--patrol",
        type=choice(("random", "cyclic", "active")),
        default="random",
        help="how each visit's context is chosen (default: %(default)s)",
    )
    p.add_argument(
        "--schedule",
        metavar="C1,C2,...",
        help="a fixed tour of contexts instead of --patrol (restarts each day)",
    )
    p.add_argument(
        "--seed",
        type=int_option(low=0),
        default=None,
        help="seeds the patrol policy's choices (default: fresh randomness)",
    )


def _add_clock(p: Any) -> None:
    g = p.add_argument_group(
        "days",
        "How the wall clock becomes logical days. The database keeps the clock the first "
        "time it is used; later values must match (or be left out).",
    )
    g.add_argument(
        "--start", metavar="DATE", help="the date of logical day 1, YYYY-MM-DD (default: today)"
    )
    g.add_argument(
        "--timezone", help="the household's zone, e.g. Europe/London (default: this machine's)"
    )
    g.add_argument(
        "--day-change",
        metavar="HH:MM",
        help="local time one logical day ends (default: 04:00)",
    )


def _add_output(p: Any, *, json_help: str) -> None:
    from ctxmem.cli import choice

    p.add_argument("--json", action="store_true", help=json_help)
    p.add_argument(
        "--log-level",
        type=choice(_LOG_LEVELS),
        default="warning",
        help="what the robot's log shows on stderr (default: %(default)s)",
    )


def register(subparsers: Any) -> None:
    """Add ``ctxmem teach``, ``patrol``, ``run`` and ``replay`` to the ``ctxmem`` parser."""
    from ctxmem.cli import int_option

    teach = subparsers.add_parser(
        "teach",
        help="record views of the context the robot stands in",
        description="Take --views frames from the robot's camera, perceive them and teach "
        "them as views of --context in the database (created if absent). Teach every "
        "context, then run 'ctxmem learn --db FILE'.",
    )
    _add_db(teach, "the database (created if absent)")
    teach.add_argument("--context", required=True, metavar="NAME", help="where the robot is")
    teach.add_argument(
        "--views", type=int_option(low=1, high=200), default=5, help="views (default: 5)"
    )
    teach.add_argument(
        "--storage",
        action="append",
        metavar="NAME",
        help="a storage context, checked for spares at report time (repeat for several; "
        "default: storage_space); only when the database is created",
    )
    teach.add_argument(
        "--reasoner",
        help="the missing-item reasoner of a new database (default: probabilistic, ctxmem's "
        "own; product is the paper's rule, which also names the items of a place the robot "
        "could not reach)",
    )
    _add_robot(teach, navigation=False)
    _add_perceiver(teach)
    _add_output(teach, json_help="print what was taught as JSON")
    teach.set_defaults(func=_cmd_teach)

    patrol = subparsers.add_parser(
        "patrol",
        help="one patrol round now, then exit",
        description="Close the days the clock has passed (looking into storage when a "
        "report is due), make --visits visits today, print what happened, and exit. What "
        "to run first on a real robot.",
    )
    _add_db(patrol, "the database of a taught, learned reminder")
    _add_robot(patrol, navigation=True)
    patrol.add_argument(
        "--visits", type=int_option(low=1, high=200), default=3, help="visits (default: 3)"
    )
    _add_patrol(patrol)
    _add_perceiver(patrol)
    _add_clock(patrol)
    patrol.add_argument(
        "--now",
        metavar="TIME",
        help="the moment the round counts as, ISO 8601 with its offset (default: now; for "
        "trials and tests)",
    )
    _add_output(patrol, json_help="print the round and the days closed as JSON")
    patrol.set_defaults(func=_cmd_patrol)

    run = subparsers.add_parser(
        "run",
        help="the patrol as a long-running service",
        description="Patrol at the --times of each day and close each day when the clock "
        "passes its end (after a restart, every day skipped, in order). Prints a line per "
        "round and per day closed; stops cleanly on SIGINT or SIGTERM (exit status 0).",
    )
    _add_db(run, "the database of a taught, learned reminder")
    _add_robot(run, navigation=True)
    run.add_argument(
        "--times",
        default=DEFAULT_TIMES,
        metavar="HH:MM,...",
        help="local times of the day's patrol rounds (default: %(default)s)",
    )
    run.add_argument(
        "--visits",
        type=int_option(low=1, high=200),
        default=1,
        help="visits per round (default: %(default)s)",
    )
    _add_patrol(run)
    _add_perceiver(run)
    _add_clock(run)
    _add_output(run, json_help="print one JSON object per line (JSON Lines)")
    run.set_defaults(func=_cmd_run)

    replay = subparsers.add_parser(
        "replay",
        help="replay a recorded ROS 1 or ROS 2 bag into a ctxmem database",
        description="Read the camera frames of a bag, find the context of each (from a "
        "std_msgs/String topic or a JSON file of time ranges), perceive them and observe them "
        "in the database's reminder, closing days as the bag's time passes. Everything is "
        "checked before the first write. Needs rosbags (pip install 'ctxmem[replay]').",
    )
    replay.add_argument("bag", metavar="BAG", help="a ROS 1 .bag file or a ROS 2 bag folder")
    _add_db(replay, "the database of a taught, learned reminder")
    where = replay.add_mutually_exclusive_group(required=True)
    where.add_argument(
        "--contexts", metavar="FILE", help="JSON list of {context, start, end} time ranges"
    )
    where.add_argument(
        "--context-topic", metavar="T", help="a std_msgs/String topic naming the context"
    )
    replay.add_argument(
        "--camera-topic",
        metavar="T",
        default=_CAMERA_TOPIC,
        help="a sensor_msgs/Image topic (default: %(default)s)",
    )
    _add_visit(replay)
    _add_perceiver(replay)
    _add_clock(replay)
    replay.add_argument("--quiet", action="store_true", help="no progress bar")
    replay.add_argument("--json", action="store_true", help="print the summary as JSON")
    replay.set_defaults(func=_cmd_replay)


# -- checking what was given -----------------------------------------------------------------
def load_callable(spec: str, option: str) -> Any:
    """The callable ``MODULE:NAME`` names (``NAME`` may be dotted).

    Raises
    ------
    ValidationError
        ``spec`` is not of that form, the module cannot be imported, or the
        name is missing or not callable.
    """
    from ctxmem.exceptions import ValidationError

    module, sep, name = spec.partition(":")
    if not sep or not module.strip() or not name.strip():
        raise ValidationError(
            f"The {option!r} option must be MODULE:CALLABLE (mypkg.vision:detect). "
            f"Got {spec!r} instead."
        )
    try:
        obj: Any = importlib.import_module(module)
    except ImportError as e:
        raise ValidationError(
            f"The {option!r} option must name an importable module. Got {module!r} instead ({e})."
        ) from e
    for part in name.split("."):
        if not hasattr(obj, part):
            raise ValidationError(
                f"The {option!r} option must name a callable of {module}. Got {name!r}, "
                "which it does not have, instead."
            )
        obj = getattr(obj, part)
    if not callable(obj):
        raise ValidationError(
            f"The {option!r} option must name a callable. Got {spec!r}, which is not, instead."
        )
    return obj


def _perceiver(args: Any) -> Any:
    """``--perceiver``'s callable, or the perception pipeline of ``--objects``."""
    from ctxmem.exceptions import ValidationError

    if args.perceiver is not None:
        for flag, value in (("--objects", args.objects), ("--weights", args.weights)):
            if value is not None:
                raise ValidationError(
                    f"The {flag!r} option is for the default perception; with '--perceiver' "
                    f"your callable perceives. Got {flag} {value!r} as well instead."
                )
        return load_callable(args.perceiver, "--perceiver")
    objects = "objects.npz" if args.objects is None else args.objects
    if not Path(objects).is_file():
        raise ValidationError(
            "The '--objects' option must name the objects file 'ctxmem teach-objects' wrote "
            f"(or give '--perceiver MODULE:CALLABLE'). Got {objects!r}, which is not a file, "
            "instead."
        )
    from ctxmem.perception.pipeline import load_pipeline

    return load_pipeline(objects, weights=args.weights, detector=args.detector, device=args.device)


def _parse_date(text: str | None, flag: str) -> date | None:
    from ctxmem.exceptions import ValidationError

    if text is None:
        return None
    try:
        return date.fromisoformat(text)
    except ValueError:
        raise ValidationError(
            f"The {flag!r} option must be a date YYYY-MM-DD. Got {text!r} instead."
        ) from None


def _parse_moment(text: str | None, flag: str) -> datetime | None:
    from ctxmem.exceptions import ValidationError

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
    from ctxmem.exceptions import ValidationError
    from ctxmem.robot.runtime import database_clock

    try:
        return database_clock(
            reminder,
            start=_parse_date(args.start, "--start"),
            timezone=args.timezone,
            day_change=_day_change(args.day_change),
            now=now,
        )
    except ValidationError as e:
        text = str(e)
        for name, flag in (
            ("'start'", "'--start'"),
            ("'timezone'", "'--timezone'"),
            ("'day_change'", "'--day-change'"),
        ):
            text = text.replace(f"The {name} parameter", f"The {flag} option", 1)
        raise ValidationError(text) from None


def _check_moment(args: Any, reminder: DurableReminder, clock: Clock, now: datetime | None) -> None:
    """The round's moment (``--now``, or this machine's time) is one the database can use."""
    from ctxmem.exceptions import ValidationError
    from ctxmem.robot.clock import days_to_close

    moment = clock.time_source() if now is None else now
    begin = clock.bounds(1)[0]
    if moment < begin:
        if now is not None:
            raise ValidationError(
                f"The '--now' option must be a moment at or after the start of day 1 of "
                f"{reminder.path} ({begin.isoformat()}). Got {args.now!r} instead."
            )
        kept = "" if args.start is not None else ", the date the database keeps,"
        raise ValidationError(
            f"The '--start' option must be a date no later than today (day 1 of "
            f"{reminder.path} begins {begin.isoformat()}; this machine's clock says "
            f"{moment.isoformat()}). Got {clock.as_dict()['start']!r}{kept} instead."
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
        raise ValidationError(
            f"The clock of {reminder.path} must say day {used} or later, which the database "
            f"already {what}. Got day {today} ({moment.isoformat()}, this machine's clock) "
            "instead: check the machine's clock."
        )
    days_to_close(reminder, clock, now)  # the clock agrees with what the database holds


def _existing_database(db: str) -> DurableReminder:
    """The database ``db`` names, opened for writing; it must exist already."""
    from ctxmem.exceptions import ValidationError
    from ctxmem.store import MEMORY, DurableReminder

    if not db.strip() or db == MEMORY or not Path(db).is_file() or Path(db).stat().st_size == 0:
        raise ValidationError(
            f"The '--db' option must be the database file of a taught reminder. Got {db!r} instead."
        )
    return DurableReminder(db)


def _learned(reminder: DurableReminder) -> None:
    from ctxmem.exceptions import NotFittedError

    if not reminder.ltcm.is_learned():
        raise NotFittedError(
            f"{reminder.path} has not learned its contexts yet: teach every context "
            f"('ctxmem teach'), then run 'ctxmem learn --db {reminder.path}'."
        )


def _patrol_policy(args: Any, reminder: GroceryReminder) -> Any:
    from ctxmem.exceptions import UnknownContextError, ValidationError
    from ctxmem.patrol import ScheduledPatrol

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


def _configure_logging(level: str) -> None:
    logging.basicConfig(
        level=getattr(logging, level.upper()),
        stream=sys.stderr,
        format="%(asctime)s %(name)s %(levelname)s: %(message)s",
    )


def _check_robot(args: Any) -> None:
    """``--robot`` names a registered robot, or ``MODULE:CALLABLE``, a robot factory."""
    from ctxmem.exceptions import UnknownLabelError, ValidationError
    from ctxmem.robot.runtime import available_robots, register_robot

    if ":" in args.robot:
        import inspect

        factory = load_callable(args.robot, "--robot")
        try:
            inspect.signature(factory).bind(None, master=None, node_name="", camera_topic="")
        except TypeError:
            raise ValidationError(
                "The '--robot' option must name a factory called as factory(poses, **options). "
                f"Got {args.robot!r}, which cannot be, instead."
            ) from None
        except ValueError:
            pass  # a builtin without a signature: it is called as it is
        register_robot(args.robot, factory, replace=True)
        return
    if args.robot not in available_robots():
        shown = ", ".join(repr(n) for n in available_robots())
        raise UnknownLabelError(
            f"The '--robot' option must be one of {shown}, or MODULE:CALLABLE naming your "
            f"robot's factory. Got {args.robot!r} instead."
        )


def _connect(args: Any, poses: Mapping[str, Any] | None) -> RobotConnection:
    from ctxmem.exceptions import ValidationError
    from ctxmem.robot.fetch_adapter import Camera, Navigator
    from ctxmem.robot.runtime import RobotConnection, connect_robot

    options: dict[str, Any] = {
        "master": args.master,
        "node_name": args.node_name,
        "camera_topic": args.camera_topic,
    }
    if poses is not None:
        options.update(action=args.move_base, cmd_vel=args.cmd_vel, timeout=args.nav_timeout)
    robot = connect_robot(args.robot, poses, **options)
    problem = None
    if not isinstance(robot, RobotConnection):
        problem = "a RobotConnection"
    elif not isinstance(robot.camera, Camera):
        problem = "a RobotConnection whose camera has frame(timeout)"
    elif poses is not None and not isinstance(robot.navigator, Navigator):
        problem = "a RobotConnection whose navigator has go_to(context)"
    if problem is not None:
        close = getattr(robot, "close", None)
        if callable(close):
            close()
        raise ValidationError(
            f"The '--robot' option must name a robot whose factory returns {problem}. "
            f"Got {args.robot!r}, which returned {type(robot).__name__}, instead."
        )
    return robot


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
    from ctxmem.encoding import Detection
    from ctxmem.exceptions import RobotError, ValidationError
    from ctxmem.household import GroceryReminder
    from ctxmem.robot.fetch_adapter import teach_context
    from ctxmem.store import MEMORY, DurableReminder

    _configure_logging(args.log_level)
    _check_robot(args)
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
    params: dict[str, Any] = {}
    if args.storage is not None:
        params["storage"] = tuple(args.storage)
    exists = db.is_file() and db.stat().st_size > 0
    if args.reasoner is not None:
        params["reasoner"] = args.reasoner
    elif not exists:
        params["reasoner"] = DEFAULT_REASONER
    # An existing database is checked (a ctxmem one, the same parameters) before the robot is
    # reached; a new one is created only once a view was taken.
    reminder: DurableReminder | None = DurableReminder(args.db, **params) if exists else None
    try:
        if reminder is None:
            GroceryReminder(**params)  # the parameters are checked before the robot is reached
        perceiver = _perceiver(args)
        views: list[list[Detection]] = []

        class _Views(GroceryReminder):
            def teach(self, context: str, detections: Any) -> None:
                views.append(list(detections))

        robot = _connect(args, None)
        try:
            taken = teach_context(
                _Views(),
                robot.camera,
                perceiver,
                args.context,
                args.views,
                timeout=args.frame_timeout,
            )
        finally:
            robot.close()
        if not taken:
            raise RobotError(
                f"No view of {args.context!r} could be taken: no frame came from "
                f"{args.camera_topic} within {args.frame_timeout:g} s, or perception failed "
                "(--log-level info shows which). Nothing was written."
            )
        if reminder is None:
            reminder = DurableReminder(args.db, **params)
        for view in views:
            reminder.teach(args.context, view)
        labels = sorted({d.label for view in views for d in view})
        doc = {
            "db": args.db,
            "context": args.context,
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
    print(f"taught {taken} of {args.views} views of {args.context!r} (seen: {seen})")
    then = (
        "it learns them again at its next patrol, or run"
        if doc["learned"]
        else "when all are taught, run"
    )
    print(f"contexts taught: {', '.join(doc['contexts'])}; {then} 'ctxmem learn --db {args.db}'")
    return 0


# -- patrol and run ------------------------------------------------------------------------------
def _prepare(args: Any) -> tuple[DurableReminder, Clock, Any, Any, datetime | None]:
    """Everything ``patrol`` and ``run`` check before they reach the robot."""
    from ctxmem.exceptions import ValidationError
    from ctxmem.robot.fetch_adapter import load_poses

    _check_robot(args)
    now = _parse_moment(getattr(args, "now", None), "--now")
    reminder = _existing_database(args.db)
    try:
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
        perceiver = _perceiver(args)
    except BaseException:
        reminder.close()
        raise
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
        frames=args.frames,
        settle=args.settle,
        frame_timeout=args.frame_timeout,
        rng=args.seed,
        now=robot.now,
        stop=stop,
    )


def _cmd_patrol(args: Any) -> int:
    from ctxmem.robot.fetch_adapter import install_stop_handlers
    from ctxmem.robot.runtime import keep_clock, patrol_now

    _configure_logging(args.log_level)
    stop = threading.Event()
    restore = install_stop_handlers(stop)  # first: a signal from now on ends it cleanly
    try:
        reminder, clock, (poses, policy), perceiver, now = _prepare(args)
        try:
            robot = _connect(args, poses)
            try:
                loop = _loop(args, reminder, robot, policy, perceiver, stop)
                keep_clock(reminder, clock)
                closed, round_ = patrol_now(loop, clock, args.visits, now)
            finally:
                robot.close()
        finally:
            reminder.close()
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
    from ctxmem.robot.fetch_adapter import install_stop_handlers
    from ctxmem.robot.runtime import PatrolSchedule, PatrolService, keep_clock

    _configure_logging(args.log_level)
    stop = threading.Event()
    restore = install_stop_handlers(stop)  # first: a signal from now on ends it cleanly
    try:
        schedule = PatrolSchedule(_times(args.times), visits=args.visits)
        reminder, clock, (poses, policy), perceiver, _ = _prepare(args)
        try:
            robot = _connect(args, poses)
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
            reminder.close()
    finally:
        restore()
    return 0


def _times(text: str) -> Sequence[str]:
    from ctxmem.exceptions import ValidationError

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
    from ctxmem.exceptions import ValidationError
    from ctxmem.robot.replay import replay_bag
    from ctxmem.robot.runtime import CLOCK_SETTING, keep_clock

    reminder = _existing_database(args.db)
    try:
        _parse_date(args.start, "--start")
        _day_change(args.day_change)
        perceiver = _perceiver(args)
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
                frames=args.frames,
                settle=args.settle,
                progress=bar,
            )
        finally:
            if bar is not None:
                bar.close()
        if report.clock is not None and report.visits:
            keep_clock(reminder, report.clock)
    finally:
        reminder.close()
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
