"""``ctxmem replay BAG --db FILE``: replay a recorded bag into a reminder's database."""

from __future__ import annotations

import importlib
import json
import sys
from datetime import date, time
from pathlib import Path
from typing import Any, TextIO

__all__ = ["load_callable", "register"]


def register(subparsers: Any) -> None:
    """Add ``ctxmem replay`` to the ``ctxmem`` parser."""
    from ctxmem.cli import int_option

    p = subparsers.add_parser(
        "replay",
        help="replay a recorded ROS 1 or ROS 2 bag into a ctxmem database",
        description="Read the camera frames of a bag, find the context of each (from a "
        "std_msgs/String topic or a JSON file of time ranges), perceive them and observe them "
        "in the database's reminder, closing days as the bag's time passes. Everything is "
        "checked before the first write. Needs rosbags (pip install 'ctxmem[replay]').",
    )
    p.add_argument("bag", metavar="BAG", help="a ROS 1 .bag file or a ROS 2 bag folder")
    p.add_argument(
        "--db", required=True, metavar="FILE", help="the database of a taught, learned reminder"
    )
    where = p.add_mutually_exclusive_group(required=True)
    where.add_argument(
        "--contexts", metavar="FILE", help="JSON list of {context, start, end} time ranges"
    )
    where.add_argument(
        "--context-topic", metavar="T", help="a std_msgs/String topic naming the context"
    )
    p.add_argument(
        "--camera-topic",
        metavar="T",
        default="/head_camera/rgb/image_raw",
        help="a sensor_msgs/Image topic (default: %(default)s)",
    )
    p.add_argument(
        "--perceiver",
        required=True,
        metavar="MODULE:CALLABLE",
        help="your perception: a callable frame -> detections, imported from MODULE",
    )
    p.add_argument(
        "--frames",
        type=int_option(low=1),
        default=1,
        help="frames per visit, merged (default: %(default)s)",
    )
    p.add_argument(
        "--settle",
        type=float,
        default=1.0,
        help="seconds after arrival before frames count (default: %(default)s)",
    )
    p.add_argument(
        "--start",
        metavar="DATE",
        default=None,
        help="the date of logical day 1, YYYY-MM-DD (default: the day of the bag's first "
        "frame); give the same one for every bag replayed into one database",
    )
    p.add_argument(
        "--timezone", default=None, help="the household's zone (default: this machine's)"
    )
    p.add_argument(
        "--day-change",
        metavar="HH:MM",
        default="04:00",
        help="local time a logical day ends (default: %(default)s)",
    )
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_replay)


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
    from ctxmem.household import GroceryReminder
    from ctxmem.robot.clock import Clock
    from ctxmem.robot.replay import replay_bag
    from ctxmem.store import MEMORY

    if not args.db.strip() or args.db == MEMORY or not Path(args.db).is_file():
        raise ValidationError(
            "The '--db' option must be the database file of a taught reminder. "
            f"Got {args.db!r} instead."
        )
    perceiver = load_callable(args.perceiver, "--perceiver")
    try:
        hour, minute = (int(x) for x in args.day_change.split(":"))
        day_change = time(hour, minute)
    except ValueError:
        raise ValidationError(
            f"The '--day-change' option must be a time HH:MM. Got {args.day_change!r} instead."
        ) from None
    start: date | None = None
    if args.start is not None:
        try:
            start = date.fromisoformat(args.start)
        except ValueError:
            raise ValidationError(
                f"The '--start' option must be a date YYYY-MM-DD. Got {args.start!r} instead."
            ) from None
    if start is None and (args.timezone is not None or day_change != time(4)):
        raise ValidationError(
            "The '--start' option must be given with '--timezone' or '--day-change' "
            "(the date of logical day 1). Got none instead."
        )
    # Without --start, day 1 is the logical day of the bag's first frame (replay's default).
    clock = None if start is None else Clock(start, timezone=args.timezone, day_change=day_change)
    bar = None if args.quiet or not sys.stderr.isatty() else _ProgressBar(sys.stderr)
    with GroceryReminder.open(args.db) as reminder:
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
