"""Offline replay: a recorded ROS bag through the perceiver into a reminder.

Integrators record bags on the robot (``rosbag record`` on ROS 1, ``ros2 bag
record`` on ROS 2) and replay them at a desk. :func:`replay_bag` reads the
camera topic (``sensor_msgs/Image``) and learns which context each frame was
taken in, either from a context topic (``std_msgs/String``: the context the
robot stands in from that message on; an empty string while it moves) or from
a side file of time ranges (:func:`load_context_ranges`). Each stay in one
context is one visit, taken as :class:`~ctxmem.robot.fetch_adapter.PatrolLoop`
takes a visit: frames count from ``settle`` seconds after arrival, the first
``frames`` of them the perceiver does not fail on (a failed frame is logged and the
next one tried) are merged into one view
(:func:`~ctxmem.robot.fetch_adapter.merge_views`), and the view is observed on
the logical day of its time (:class:`~ctxmem.robot.clock.Clock`). Days are
closed with :func:`~ctxmem.robot.clock.catch_up` as the bag's time passes.

Everything is read, checked and perceived before the first write, so a bag or
contexts file that is refused leaves the reminder (and its database) as it was.
Reading bags needs ``rosbags`` (``pip install ctxmem[replay]``), imported
only when a bag is read.
"""

from __future__ import annotations

import itertools
import json
import logging
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime, timedelta
from pathlib import Path
from typing import Any

import numpy as np

from ctxmem._validation import check_int, check_number, describe, must
from ctxmem.encoding import Detection
from ctxmem.exceptions import (
    MissingDependencyError,
    NotFittedError,
    ShapeError,
    UnknownContextError,
    ValidationError,
)
from ctxmem.predict import MissingReport
from ctxmem.robot.clock import Clock, catch_up
from ctxmem.robot.fetch_adapter import (
    DEFAULT_CAMERA_TOPIC,
    Frame,
    _detections,
    as_perceiver,
    merge_views,
)
from ctxmem.runtime import GroceryReminder

__all__ = [
    "DEFAULT_CAMERA_TOPIC",
    "IMAGE_ENCODINGS",
    "ContextRange",
    "ReplayReport",
    "ReplayVisit",
    "image_to_array",
    "load_context_ranges",
    "replay_bag",
]


#: Encodings :func:`image_to_array` reads: (channels, bytes per channel, order of R, G, B).
IMAGE_ENCODINGS: Mapping[str, tuple[int, int, tuple[int, int, int]]] = {
    "rgb8": (3, 1, (0, 1, 2)),
    "bgr8": (3, 1, (2, 1, 0)),
    "rgba8": (4, 1, (0, 1, 2)),
    "bgra8": (4, 1, (2, 1, 0)),
    "mono8": (1, 1, (0, 0, 0)),
    "rgb16": (3, 2, (0, 1, 2)),
    "bgr16": (3, 2, (2, 1, 0)),
    "rgba16": (4, 2, (0, 1, 2)),
    "bgra16": (4, 2, (2, 1, 0)),
    "mono16": (1, 2, (0, 0, 0)),
}

logger = logging.getLogger("ctxmem.robot")

_IMAGE_TYPE = "sensor_msgs/msg/Image"
_STRING_TYPE = "std_msgs/msg/String"


# -- images ------------------------------------------------------------------------------
def image_to_array(
    data: bytes | bytearray | memoryview | np.ndarray[Any, Any],
    height: int,
    width: int,
    encoding: str,
    step: int,
    is_bigendian: bool | int = False,
) -> np.ndarray[Any, Any]:
    """The RGB array of a ``sensor_msgs/Image``'s fields.

    Parameters
    ----------
    data : bytes or numpy.ndarray
        The message's ``data``: ``height`` rows of ``step`` bytes each.
    height, width : int
    encoding : str
        One of :data:`IMAGE_ENCODINGS` (``rgb8``, ``bgr8``, ``rgba8``, ``bgra8``,
        ``mono8`` and their 16-bit forms).
    step : int
        Bytes per row, at least ``width`` pixels' worth (the rest is padding).
    is_bigendian : bool
        Byte order of 16-bit channels (8-bit ones have none).

    Returns
    -------
    numpy.ndarray
        ``(height, width, 3)`` ``uint8``, RGB: alpha dropped, grey repeated,
        16-bit channels reduced to their high byte. A new array.

    Raises
    ------
    ValidationError
        An encoding not listed, or a field of the wrong type.
    ShapeError
        ``step`` or ``data`` too short for the image, or an empty image.

    Examples
    --------
    >>> image_to_array(bytes([1, 2, 3, 0]), 1, 1, "bgr8", step=4)  # one pixel, one padding byte
    array([[[3, 2, 1]]], dtype=uint8)
    """
    owner = "image_to_array"
    if not isinstance(encoding, str) or encoding not in IMAGE_ENCODINGS:
        raise ValidationError(
            must("encoding", owner, f"one of {', '.join(IMAGE_ENCODINGS)}", encoding)
        )
    height = check_int(height, "height", owner, low=1)
    width = check_int(width, "width", owner, low=1)
    channels, size, order = IMAGE_ENCODINGS[encoding]
    row = width * channels * size
    step = check_int(step, "step", owner, low=0)
    if step < row:
        raise ShapeError(
            must("step", owner, f"at least {row} bytes for {width} {encoding} pixels", step)
        )
    buf = np.frombuffer(data, dtype=np.uint8) if not isinstance(data, np.ndarray) else data
    buf = buf.reshape(-1).view(np.uint8) if buf.dtype != np.uint8 else buf.reshape(-1)
    if buf.size < step * (height - 1) + row:
        raise ShapeError(
            must("data", owner, f"at least {step * (height - 1) + row} bytes", f"{buf.size} bytes")
        )
    if buf.size < step * height:  # the last row's padding may be left out
        buf = np.concatenate([buf, np.zeros(step * height - buf.size, np.uint8)])
    rows = buf[: step * height].reshape(height, step)[:, :row]
    if size == 2:
        high = 0 if is_bigendian else 1  # the high byte of each 16-bit channel
        pixels = rows.reshape(height, width, channels, 2)[..., high]
    else:
        pixels = rows.reshape(height, width, channels)
    return np.ascontiguousarray(pixels[:, :, list(order)])


# -- contexts ----------------------------------------------------------------------------
@dataclass(frozen=True)
class ContextRange:
    """A stay of the robot in one context: ``start <= t < end``.

    ``start`` and ``end`` are aware datetimes, or seconds from the start of
    the bag (floats) until :func:`replay_bag` resolves them.
    """

    context: str
    start: datetime | float
    end: datetime | float


def _range_time(value: Any, where: str, path: Path) -> datetime | float:
    if isinstance(value, bool):
        pass
    elif isinstance(value, int | float):
        if math.isfinite(value) and value >= 0:
            return float(value)
    elif isinstance(value, str):
        try:
            t = datetime.fromisoformat(value)
        except ValueError:
            t = None
        if t is not None and t.tzinfo is not None and t.utcoffset() is not None:
            return t
    raise ValidationError(
        f"The contexts file {str(path)!r} must give {where} as an ISO 8601 time with a "
        "zone (2026-03-01T09:00:00+01:00) or as seconds from the start of the bag "
        f"(a number >= 0). Got {describe(value)} instead."
    )


def load_context_ranges(path: str | Path) -> list[ContextRange]:
    """The time ranges of a contexts file, checked and in order.

    The file is JSON: a list of ``{"context": NAME, "start": T, "end": T}``,
    where each ``T`` is an ISO 8601 time with a zone or a number of seconds
    from the start of the bag (one file may mix them). A range holds the
    frames stamped ``start <= t < end``; frames outside every range were taken
    while moving. Ranges may not overlap.

    Raises
    ------
    ValidationError
        The file cannot be read or is not such a list; an entry lacks a key,
        has an extra one, a blank context, a malformed time, or ends before it
        starts; two ranges overlap (times of both kinds are compared once
        :func:`replay_bag` knows the bag's start).
    """
    p = Path(path)
    try:
        raw = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ValidationError(f"The contexts file {str(p)!r} cannot be read as JSON: {e}") from e
    if not isinstance(raw, list):
        raise ValidationError(
            f"The contexts file {str(p)!r} must hold a list of "
            f'{{"context", "start", "end"}} entries. Got {describe(raw)} instead.'
        )
    out = []
    for i, entry in enumerate(raw):
        keys = {"context", "start", "end"}
        if not isinstance(entry, dict) or set(entry) != keys:
            raise ValidationError(
                f"The contexts file {str(p)!r} must give entry [{i}] as an object with "
                f"exactly the keys context, start, end. Got {describe(entry)} instead."
            )
        context = entry["context"]
        if not isinstance(context, str) or not context.strip():
            raise ValidationError(
                f"The contexts file {str(p)!r} must give [{i}].context as a non-blank "
                f"string. Got {describe(context)} instead."
            )
        start = _range_time(entry["start"], f"[{i}].start", p)
        end = _range_time(entry["end"], f"[{i}].end", p)
        if isinstance(start, float) == isinstance(end, float) and not start < end:  # type: ignore[operator]
            raise ValidationError(
                f"The contexts file {str(p)!r} must give [{i}].end after [{i}].start "
                f"({entry['start']!r}). Got {entry['end']!r} instead."
            )
        out.append(ContextRange(context, start, end))
    if _one_kind(out):
        _check_overlaps([(r, r.start, r.end) for r in out], p)
    return out


def _one_kind(ranges: Sequence[ContextRange]) -> bool:
    kinds = {type(r.start) for r in ranges} | {type(r.end) for r in ranges}
    return len(kinds) <= 1


def _check_overlaps(items: Sequence[tuple[ContextRange, Any, Any]], path: Path) -> None:
    for a, (r, start, end) in enumerate(items):
        if not start < end:
            raise ValidationError(
                f"The contexts file {str(path)!r} must give [{a}].end after [{a}].start. "
                f"Got {r.end!r} instead."
            )
    order = sorted(range(len(items)), key=lambda i: items[i][1])
    for a, b in itertools.pairwise(order):
        if items[b][1] < items[a][2]:
            first, second = sorted((a, b))
            raise ValidationError(
                f"The contexts file {str(path)!r} must give ranges that do not overlap. "
                f"Got [{first}] ({items[first][0].context}) and [{second}] "
                f"({items[second][0].context}) overlapping instead."
            )


# -- the report --------------------------------------------------------------------------
@dataclass(frozen=True)
class ReplayVisit:
    """One visit found in the bag.

    Attributes
    ----------
    context : str
    day : int
        The logical day of its first frame used.
    time : datetime.datetime
        The stamp of its first frame used (UTC).
    frames : int
        Frames perceived and merged into its view.
    view : list of Detection
        What was observed (for a storage context: what a report's look saw).
    """

    context: str
    day: int
    time: datetime
    frames: int
    view: list[Detection]


@dataclass
class ReplayReport:
    """What :func:`replay_bag` did.

    Attributes
    ----------
    bag : pathlib.Path
    frames_read : int
        Camera messages in the bag.
    frames_used : int
        Frames perceived into a view.
    moving_frames : int
        Frames taken while moving (outside every context) or before the camera
        settled after arrival.
    visits : list of ReplayVisit
        The visits observed (and storage views kept for reports), in order.
    failures : dict of str to int
        ``"stale_frame"`` (a stamp not after the previous frame of its visit)
        and ``"perception_error"`` (the perceiver raised or returned no
        detections), where they happened: such frames are skipped, and the stay's
        next frame is tried; ``"no_view"``: stays whose every frame tried failed,
        observed not at all (as a visit of the live loop that got no view).
    reports : list of MissingReport
        The reports of the days closed, in order.
    days : tuple of int
        The first and last logical day of the bag's frames (empty without frames).
    clock : Clock or None
        The clock the days were counted with (the one given, or the one made from
        the bag's first frame); ``None`` when the bag had no visit.
    """

    bag: Path
    frames_read: int = 0
    frames_used: int = 0
    moving_frames: int = 0
    visits: list[ReplayVisit] = field(default_factory=list)
    failures: dict[str, int] = field(default_factory=dict)
    reports: list[MissingReport] = field(default_factory=list)
    days: tuple[int, ...] = ()
    clock: Clock | None = None


# -- reading the bag ---------------------------------------------------------------------
def _ns_to_datetime(ns: int) -> datetime:
    return datetime(1970, 1, 1, tzinfo=UTC) + timedelta(microseconds=ns // 1000)


def _stamp_ns(msg: Any, bag_ns: int) -> int:
    """The header stamp in ns when it is set, else the bag's record time."""
    header = getattr(msg, "header", None)
    stamp = getattr(header, "stamp", None)
    if stamp is not None:
        sec = int(getattr(stamp, "sec", 0))
        nsec = int(getattr(stamp, "nanosec", 0))
        if sec or nsec:
            return sec * 1_000_000_000 + nsec
    return bag_ns


@dataclass
class _Pending:
    context: str
    since_ns: int
    frames: list[tuple[int, Frame]] = field(default_factory=list)
    last_ns: int | None = None


def _perceive_stay(
    perceive: Callable[[Frame], Any], stay: _Pending, frames: int, report: ReplayReport
) -> list[tuple[int, list[Detection]]]:
    """The stay's first ``frames`` frames the perceiver sees, as (stamp, detections).

    As the robot's live loop does, a frame the perceiver fails on (it raises, or
    returns no detections) is logged, counted as ``perception_error`` and skipped,
    and the stay's next frame is tried; a stay whose every frame failed is logged,
    counted as ``no_view``, and observed not at all.
    """
    used: list[tuple[int, list[Detection]]] = []
    for ns, frame in stay.frames:
        if len(used) == frames:
            break
        at = _ns_to_datetime(ns).isoformat()
        try:
            dets = _detections(perceive(frame))
        except Exception:
            logger.warning("perception failed at %r (frame of %s)", stay.context, at, exc_info=True)
            dets = None
        else:
            if dets is None:
                logger.warning(
                    "the perceiver returned no sequence of detections at %r (frame of %s)",
                    stay.context,
                    at,
                )
        if dets is None:
            report.failures["perception_error"] = report.failures.get("perception_error", 0) + 1
            continue
        used.append((ns, dets))
    if not used:
        since = _ns_to_datetime(stay.since_ns).isoformat()
        logger.warning(
            "no view of %r (the stay from %s): every frame tried failed", stay.context, since
        )
        report.failures["no_view"] = report.failures.get("no_view", 0) + 1
    return used


def _open_reader(path: Path) -> Any:
    try:
        from rosbags.highlevel import AnyReader
        from rosbags.typesys import Stores, get_typestore
    except ImportError:
        raise MissingDependencyError(
            "Replaying a bag needs rosbags: pip install 'ctxmem[replay]' (or pip install rosbags)."
        ) from None
    if not path.exists():
        raise ValidationError(must("bag", "replay_bag", "an existing bag", str(path)))
    try:
        reader = AnyReader([path], default_typestore=get_typestore(Stores.ROS2_HUMBLE))
        reader.open()
    except Exception as e:
        raise ValidationError(f"The bag {str(path)!r} cannot be read: {e}") from e
    return reader


def _connections(reader: Any, path: Path, topic: str, msgtype: str, param: str) -> list[Any]:
    conns = [c for c in reader.connections if c.topic == topic]
    if not conns:
        have = ", ".join(sorted(f"{c.topic} ({c.msgtype})" for c in reader.connections))
        raise ValidationError(
            f"The {param!r} parameter of replay_bag must name a topic of the bag "
            f"{str(path)!r}, which has: {have or 'no topics'}. Got {topic!r} instead."
        )
    wrong = [c.msgtype for c in conns if c.msgtype != msgtype]
    if wrong:
        raise ValidationError(
            f"The {param!r} parameter of replay_bag must name a {msgtype} topic of the bag "
            f"{str(path)!r}. Got {topic!r}, of type {wrong[0]}, instead."
        )
    return conns


def replay_bag(
    bag: str | Path,
    reminder: GroceryReminder,
    perceiver: Any,
    *,
    clock: Clock | None = None,
    camera_topic: str = DEFAULT_CAMERA_TOPIC,
    context_topic: str | None = None,
    contexts: str | Path | Sequence[ContextRange] | None = None,
    frames: int = 1,
    settle: float = 1.0,
    frame_tries: int | None = None,
    progress: Callable[[int, int], Any] | None = None,
) -> ReplayReport:
    """Replay a ROS 1 or ROS 2 bag into ``reminder``.

    Parameters
    ----------
    bag : str or pathlib.Path
        A ROS 1 ``.bag`` file or a ROS 2 bag folder.
    reminder : GroceryReminder
        Taught and learned; in memory or durable (:meth:`GroceryReminder.open
        <ctxmem.runtime.GroceryReminder.open>`), where each call is committed.
    perceiver : callable or PerceptionPipeline
        ``frame -> detections`` (see :func:`~ctxmem.robot.fetch_adapter.as_perceiver`).
    clock : Clock, optional
        Stamps to logical days. Default: day 1 is the logical day of the bag's
        first frame, in this machine's zone.
    camera_topic : str, default "/head_camera/rgb/image_raw"
        A ``sensor_msgs/Image`` topic.
    context_topic : str, optional
        A ``std_msgs/String`` topic: from each message's record time on, the
        robot stands in the context it names (empty: moving).
    contexts : path or sequence of ContextRange, optional
        The time ranges of the contexts instead (:func:`load_context_ranges`).
        Exactly one of ``context_topic`` and ``contexts`` is given.
    frames : int, default 1
        Frames perceived per visit, merged into one view (as ``PatrolLoop``).
    settle : float, default 1.0
        Seconds after arriving in a context before a frame counts.
    frame_tries : int, optional
        The most frames of a stay tried (default ``2 * frames``, as ``PatrolLoop``): a
        frame the perceiver fails on is logged and the stay's next frame is tried.
    progress : callable, optional
        ``progress(done, total)`` after each camera message read.

    Returns
    -------
    ReplayReport

    Raises
    ------
    MissingDependencyError
        ``rosbags`` is not installed.
    ValidationError
        The bag cannot be read, lacks a topic (the message lists those it
        has), or holds an image of an encoding not read (named with its
        topic); the contexts are malformed, overlap, or name a context the
        reminder was not taught (:class:`UnknownContextError`); the bag's days
        come before what the reminder already closed or observed.
    NotFittedError
        The reminder has not learned its contexts.

    Notes
    -----
    A frame's time is its header stamp, or the bag's record time when the
    stamp is zero; context messages (which have no header) and the bag-relative
    seconds of a contexts file use record time. A storage context's visit is
    not observed: its view is kept, and a report that looks into storage sees
    the latest view of each storage context up to then (nothing before the
    first). Days are closed as the bag's time passes them; the day of the last
    frame stays open, as it would on the robot.
    """
    owner = "replay_bag"
    path = Path(bag)
    if not isinstance(reminder, GroceryReminder):
        raise ValidationError(must("reminder", owner, "a GroceryReminder", reminder))
    perceive = as_perceiver(perceiver)
    if clock is not None and not isinstance(clock, Clock):
        raise ValidationError(must("clock", owner, "a Clock or None", clock))
    if (context_topic is None) == (contexts is None):
        raise ValidationError(
            must(
                "contexts",
                owner,
                "given when context_topic is not (exactly one of them)",
                contexts,
            )
        )
    frames = check_int(frames, "frames", owner, low=1)
    tries = (
        2 * frames
        if frame_tries is None
        else check_int(frame_tries, "frame_tries", owner, low=frames)
    )
    settle_ns = round(check_number(settle, "settle", owner, low=0.0) * 1e9)
    if progress is not None and not callable(progress):
        raise ValidationError(must("progress", owner, "callable or None", progress))
    if not reminder.ltcm.is_learned():
        raise NotFittedError(
            "replay_bag needs a reminder that has learned its contexts: call learn_contexts()."
        )
    known = set(reminder.contexts)
    ranges: list[ContextRange] | None = None
    ranges_path = Path("<contexts>")
    if contexts is not None:
        if isinstance(contexts, str | Path):
            ranges_path = Path(contexts)
            ranges = load_context_ranges(ranges_path)
        else:
            ranges = list(contexts)
            if not all(isinstance(r, ContextRange) for r in ranges):
                raise ValidationError(
                    must("contexts", owner, "a path or a sequence of ContextRange", contexts)
                )
        for i, r in enumerate(ranges):
            if r.context not in known:
                raise UnknownContextError(
                    f"The contexts file {str(ranges_path)!r} must name taught contexts "
                    f"({', '.join(sorted(known))}) in [{i}].context. Got {r.context!r} instead."
                )

    report = ReplayReport(bag=path)
    visits: list[tuple[int, str, list[Detection], int]] = []  # (ns, context, view, frames)
    reader = _open_reader(path)
    try:
        cams = _connections(reader, path, camera_topic, _IMAGE_TYPE, "camera_topic")
        ctx_conns = (
            []
            if context_topic is None
            else _connections(reader, path, context_topic, _STRING_TYPE, "context_topic")
        )
        total = sum(c.msgcount for c in cams)
        bag_start = int(reader.start_time)
        spans: list[tuple[int, int, str]] = []
        if ranges is not None:
            resolved = [
                (r, _range_ns(r.start, bag_start), _range_ns(r.end, bag_start)) for r in ranges
            ]
            _check_overlaps(resolved, ranges_path)
            spans = sorted((a, b, r.context) for r, a, b in resolved)
        pending: _Pending | None = None
        span_i = 0

        def finish(p: _Pending | None) -> None:
            if p is None or not p.frames:
                return
            used = _perceive_stay(perceive, p, frames, report)
            if used:
                report.frames_used += len(used)
                view = merge_views([dets for _, dets in used])
                visits.append((used[0][0], p.context, view, len(used)))

        def arrive(context: str, ns: int) -> None:
            nonlocal pending
            finish(pending)
            pending = None if not context.strip() else _Pending(context, ns)

        done = 0
        last_ns: int | None = None
        for conn, bag_ns, raw in reader.messages(connections=[*cams, *ctx_conns]):
            msg = reader.deserialize(raw, conn.msgtype)
            if conn.topic == context_topic and conn.msgtype == _STRING_TYPE:
                name = str(getattr(msg, "data", ""))
                if name.strip() and name not in known:
                    raise UnknownContextError(
                        f"The context topic {context_topic!r} of the bag {str(path)!r} must "
                        f"name taught contexts ({', '.join(sorted(known))}). Got {name!r} "
                        f"at {_ns_to_datetime(bag_ns).isoformat()} instead."
                    )
                arrive(name, bag_ns)
                continue
            done += 1
            report.frames_read += 1
            encoding = str(msg.encoding)
            if encoding not in IMAGE_ENCODINGS:
                raise ValidationError(
                    f"The camera topic {camera_topic!r} of the bag {str(path)!r} must carry "
                    f"images in one of {', '.join(IMAGE_ENCODINGS)}. Got {encoding!r} "
                    f"at {_ns_to_datetime(bag_ns).isoformat()} instead."
                )
            ns = _stamp_ns(msg, bag_ns)
            last_ns = ns if last_ns is None else max(last_ns, ns)
            if ranges is not None:
                while span_i < len(spans) and spans[span_i][1] <= ns:
                    span_i += 1
                inside = span_i < len(spans) and spans[span_i][0] <= ns
                if not inside:
                    if pending is not None:
                        arrive("", ns)
                elif pending is None or pending.since_ns != spans[span_i][0]:
                    arrive(spans[span_i][2], spans[span_i][0])
            if pending is None or ns < pending.since_ns + settle_ns:
                report.moving_frames += 1
            elif pending.last_ns is not None and ns <= pending.last_ns:
                report.failures["stale_frame"] = report.failures.get("stale_frame", 0) + 1
            elif len(pending.frames) < tries:
                try:
                    image = image_to_array(
                        msg.data, msg.height, msg.width, encoding, msg.step, msg.is_bigendian
                    )
                except ValidationError as e:
                    raise type(e)(
                        f"The camera topic {camera_topic!r} of the bag {str(path)!r} holds an "
                        f"image at {_ns_to_datetime(bag_ns).isoformat()} that cannot be read: {e}"
                    ) from e
                pending.frames.append((ns, Frame(image, _ns_to_datetime(ns))))
                pending.last_ns = ns
            if progress is not None:
                progress(done, total)
        finish(pending)
    finally:
        reader.close()

    # -- checks before the first write ---------------------------------------------------
    if not visits:
        return report
    if clock is None:
        clock = Clock(_ns_to_datetime(visits[0][0]))
    report.clock = clock
    try:
        timed = [(clock.day_of(_ns_to_datetime(ns)), ns, c, v, n) for ns, c, v, n in visits]
    except ValidationError as e:
        raise ValidationError(
            f"The 'clock' parameter of replay_bag must begin no later than the bag "
            f"{str(path)!r}, whose first visit is at {_ns_to_datetime(visits[0][0]).isoformat()}. "
            f"Got a clock whose day 1 begins at {clock.bounds(1)[0].isoformat()} instead."
        ) from e
    report.days = (timed[0][0], timed[-1][0])
    first_day = timed[0][0]
    last_closed = reminder.last_closed_day
    observations = reminder.stcm.observations
    last_seen = observations[-1].day if observations else None
    if (last_closed is not None and first_day <= last_closed) or (
        last_seen is not None and first_day < last_seen
    ):
        raise ValidationError(
            f"The bag {str(path)!r} must begin after what the reminder already holds (day "
            f"{last_closed if last_closed is not None else last_seen}"
            f"{' closed' if last_closed is not None else ' observed'}). Got day {first_day} "
            f"({_ns_to_datetime(timed[0][1]).isoformat()}) instead: is this the clock the "
            "reminder was used with?"
        )

    # -- writes ----------------------------------------------------------------------------
    storage = set(reminder.storage_contexts)
    seen_storage: dict[str, list[Detection]] = {}

    def look(context: str) -> list[Detection]:
        return list(seen_storage.get(context, []))

    for day, ns, context, view, n in timed:
        moment = _ns_to_datetime(ns)
        report.reports.extend(catch_up(reminder, clock, moment, look))
        if context in storage:
            seen_storage[context] = view
        else:
            reminder.observe(view, context, day)
        report.visits.append(ReplayVisit(context, day, moment, n, view))
    if last_ns is not None:  # the days the bag passed after its last visit
        report.reports.extend(catch_up(reminder, clock, _ns_to_datetime(last_ns), look))
    return report


def _range_ns(value: datetime | float, bag_start: int) -> int:
    if isinstance(value, datetime):
        delta = value.astimezone(UTC) - datetime(1970, 1, 1, tzinfo=UTC)
        return (delta.days * 86_400 + delta.seconds) * 1_000_000_000 + delta.microseconds * 1000
    return bag_start + round(value * 1e9)
