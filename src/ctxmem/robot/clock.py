"""Logical days from the wall clock.

A :class:`~ctxmem.runtime.GroceryReminder` counts *logical days*: whole
numbers that never go back within a shopping period. A robot lives in
wall-clock time. :class:`Clock` turns timezone-aware timestamps into logical
days of one household's time zone, with a *day-change* time (04:00 by
default), so that a visit at 02:30 still belongs to the evening before.
:func:`catch_up` closes every day the clock has left behind, also after a
restart that skipped days.

Days are calendar days of the local zone: logical day ``n`` is the calendar
date ``n - 1`` days after day 1, from its day-change time to the next date's.
A day with a daylight-saving change lasts 23 or 25 hours and is still one
day. When the day-change time falls in the hour the clocks skip, the day
changes at the jump; when it falls in the hour the clocks repeat, at its first
occurrence.

Examples
--------
>>> from datetime import date, datetime
>>> clock = Clock(date(2026, 3, 1), timezone="Europe/London")
>>> clock.day_of(datetime.fromisoformat("2026-03-01T09:00+00:00"))
1
>>> clock.day_of(datetime.fromisoformat("2026-03-02T02:30+00:00"))  # before 04:00: day 1
1
>>> start, end = clock.bounds(28)  # the clocks go forward at 01:00 on 29 March: 23 hours
>>> start.isoformat(), end.isoformat()
('2026-03-28T04:00:00+00:00', '2026-03-29T03:00:00+00:00')
>>> end - start
datetime.timedelta(seconds=82800)
>>> end.astimezone(clock.zone).isoformat()
'2026-03-29T04:00:00+01:00'
"""

from __future__ import annotations

import difflib
import os
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from datetime import UTC, date, datetime, time, timedelta, timezone, tzinfo
from pathlib import Path
from typing import TYPE_CHECKING, Any
from zoneinfo import ZoneInfo, ZoneInfoNotFoundError, available_timezones

from ctxmem._validation import check_int, describe, must
from ctxmem.exceptions import ValidationError

if TYPE_CHECKING:
    from ctxmem.encoding import Detection
    from ctxmem.predict import MissingReport
    from ctxmem.runtime import GroceryReminder, Look

__all__ = [
    "DEFAULT_DAY_CHANGE",
    "Clock",
    "catch_up",
    "days_to_close",
    "parse_time_of_day",
    "system_timezone",
    "utc_now",
]

#: The default day-change time: a visit before 04:00 local belongs to the day before.
DEFAULT_DAY_CHANGE = time(4)

_OWNER = "Clock"
_ZONE_HINT = "an IANA time-zone name such as 'Europe/London', or a tzinfo"


def utc_now() -> datetime:
    """The current time, timezone-aware in UTC: :class:`Clock`'s default time source."""
    return datetime.now(UTC)


def _is_aware(value: datetime) -> bool:
    return value.tzinfo is not None and value.utcoffset() is not None


def _zone_suggestions(name: str, zones: Iterable[str] | None = None) -> list[str]:
    """The zone names ``name`` was probably meant to be, best first (at most three).

    First the zone spelled the same but for case, then the zones whose city is
    ``name``, then close spellings.

    Examples
    --------
    >>> _zone_suggestions("europe/london")
    ['Europe/London']
    >>> _zone_suggestions("london")
    ['Europe/London']
    >>> _zone_suggestions("Europe/Londn")
    ['Europe/London', 'Europe/Lisbon']
    """
    key = name.strip().casefold()
    by_case = {z.casefold(): z for z in sorted(available_timezones() if zones is None else zones)}
    out = [by_case[key]] if key in by_case else []
    out += [z for k, z in by_case.items() if k.rpartition("/")[2] == key]
    out += [by_case[k] for k in difflib.get_close_matches(key, list(by_case), n=3, cutoff=0.8)]
    return list(dict.fromkeys(out))[:3]


def _zone_by_name(name: str, param: str, owner: str) -> ZoneInfo:
    """The zone called ``name``, or a ValidationError naming ``param`` of ``owner``.

    The message suggests the zones ``name`` was probably meant to be
    (:func:`zone_suggestions`).
    """
    if not name.strip():
        raise ValidationError(must(param, owner, _ZONE_HINT, name))
    try:
        return ZoneInfo(name)
    except (ZoneInfoNotFoundError, ValueError, OSError) as e:
        hint = _ZONE_HINT
        if not available_timezones():  # no database at all: tell how to get one
            hint += " (no time-zone database was found here: install the 'tzdata' package)"
        message = must(param, owner, hint, name)
        meant = _zone_suggestions(name)
        if meant:
            message += f" Did you mean {' or '.join(repr(z) for z in meant)}?"
        raise ValidationError(message) from e


def _zone_key_of(target: Path) -> str | None:
    """The zone name in a path like ``/usr/share/zoneinfo/Europe/London``."""
    parts = target.parts
    if "zoneinfo" not in parts:
        return None
    i = len(parts) - 1 - parts[::-1].index("zoneinfo")
    key = "/".join(parts[i + 1 :])
    return key or None


def system_timezone(
    *,
    localtime: str | os.PathLike[str] = "/etc/localtime",
    timezone_file: str | os.PathLike[str] = "/etc/timezone",
) -> tzinfo:
    """The time zone of this machine, with its daylight-saving rules.

    Looked up, in order: the ``TZ`` environment variable (a zone name, with or
    without a leading ``:``); the zone ``/etc/localtime`` links to (or the
    zone file it is); the name in ``/etc/timezone``. A fixed UTC offset is
    never substituted, because it would be wrong half of the year.

    Parameters
    ----------
    localtime, timezone_file : path-like
        Where to look (the defaults are the Linux locations; for tests).

    Returns
    -------
    tzinfo
        A :class:`zoneinfo.ZoneInfo`.

    Raises
    ------
    ValidationError
        ``TZ`` names no zone, or no zone could be found: pass ``timezone=`` to
        :class:`Clock` explicitly.
    """
    owner = "Clock"
    tz_env = os.environ.get("TZ", "").strip()
    if tz_env:
        name = tz_env.removeprefix(":")
        try:
            return ZoneInfo(name)
        except (ZoneInfoNotFoundError, ValueError, OSError) as e:
            raise ValidationError(
                f"The 'timezone' parameter of {owner} was not given, and the system's TZ "
                f"environment variable ({tz_env!r}) names no time zone; pass {_ZONE_HINT} "
                "as timezone=."
            ) from e
    link = Path(localtime)
    if link.is_symlink():
        key = _zone_key_of(Path(os.path.realpath(link)))
        if key is not None:
            try:
                return ZoneInfo(key)
            except (ZoneInfoNotFoundError, ValueError, OSError):
                pass  # a link into an odd tree: read the file itself below
    if link.is_file():
        try:
            with link.open("rb") as f:
                return ZoneInfo.from_file(f, key="localtime")
        except (ValueError, OSError):
            pass  # not a zone file: try the name file
    named = Path(timezone_file)
    if named.is_file():
        try:
            name = named.read_text(encoding="utf-8").strip()
            return ZoneInfo(name)
        except (ZoneInfoNotFoundError, ValueError, OSError, UnicodeError):
            pass
    raise ValidationError(
        f"The 'timezone' parameter of {owner} was not given, and this machine's time zone "
        f"could not be found (no TZ variable, no readable {link} or {named}); pass "
        f"{_ZONE_HINT} as timezone=."
    )


def _checked_zone(value: Any) -> tzinfo:
    if value is None:
        return system_timezone()
    if isinstance(value, str):
        return _zone_by_name(value, "timezone", _OWNER)
    if isinstance(value, tzinfo):
        zone_name = getattr(value, "zone", None)
        if hasattr(value, "localize") and isinstance(zone_name, str):
            # A pytz zone gives wrong offsets when attached directly: use its name.
            return _zone_by_name(zone_name, "timezone", _OWNER)
        try:
            offset = datetime(2000, 1, 1, tzinfo=value).utcoffset()
        except Exception as e:
            raise ValidationError(must("timezone", _OWNER, _ZONE_HINT, value)) from e
        if offset is None:
            raise ValidationError(
                must("timezone", _OWNER, "a tzinfo that gives a UTC offset", value)
            )
        return value
    raise ValidationError(must("timezone", _OWNER, _ZONE_HINT, value))


def _checked_day_change(value: Any) -> time:
    if not isinstance(value, time):
        raise ValidationError(must("day_change", _OWNER, "a datetime.time such as time(4)", value))
    if value.tzinfo is not None:
        raise ValidationError(
            must(
                "day_change",
                _OWNER,
                "a local wall-clock time without tzinfo (the zone is the 'timezone' parameter)",
                value,
            )
        )
    if value.fold:
        raise ValidationError(
            must(
                "day_change",
                _OWNER,
                "a time with fold=0 (where the clocks go back, the first occurrence is used)",
                value,
            )
        )
    return value


def _checked_moment(value: Any, name: str, owner: str) -> datetime:
    """``value`` if it is a timezone-aware datetime, else a ValidationError (never guessed)."""
    if not isinstance(value, datetime):
        raise ValidationError(must(name, owner, "a timezone-aware datetime", value))
    if not _is_aware(value):
        raise ValidationError(
            must(
                name,
                owner,
                "a timezone-aware datetime (a naive one is ambiguous: attach its zone, "
                "e.g. datetime.now(UTC) or t.replace(tzinfo=ZoneInfo('Europe/London')))",
                value,
            )
        )
    return value


@dataclass(frozen=True)
class Clock:
    """Maps timezone-aware datetimes to a household's logical days.

    Parameters
    ----------
    start : datetime.date or timezone-aware datetime.datetime
        Logical day 1: a calendar date of the household's zone, or any moment
        in it (the first time the robot ran). A datetime names the logical day
        that holds it, so a ``start`` of 02:00 with the default day change
        makes the evening before day 1, and earlier moments of that same
        logical day are day 1 too. A naive datetime is refused.
    timezone : str or tzinfo, optional
        The household's zone, by IANA name (``"Europe/London"``) or as a
        :class:`~datetime.tzinfo` (a :class:`zoneinfo.ZoneInfo`, a fixed
        :class:`datetime.timezone`). Default: this machine's zone (see
        :func:`system_timezone`), looked up once, at construction.
    day_change : datetime.time, default time(4)
        The local wall-clock time at which one logical day ends and the next
        begins; a visit before it belongs to the day before.
    time_source : callable, default :func:`utc_now`
        ``time_source() -> datetime`` gives the current, timezone-aware time;
        :meth:`now` calls it (tests and replays inject their own).

    Raises
    ------
    ValidationError
        A parameter is of the wrong type; ``start`` is a naive datetime;
        ``day_change`` carries a zone (or ``fold=1``); the zone name is
        unknown, or no zone was given and the machine's cannot be found.

    Attributes
    ----------
    zone : tzinfo
        The zone the clock works in (``timezone`` resolved).

    Notes
    -----
    Logical day ``n`` is the calendar date ``n - 1`` days after day 1's date;
    it begins at the first moment the local clock shows ``day_change`` or later
    on that date, and ends when the next date's begins. So a day with a
    daylight-saving change lasts 23 or 25 hours and is still one day; when
    ``day_change`` falls in the hour the clocks skip, the day changes at the
    jump; when it falls in the hour they repeat, at its first occurrence (a
    moment in the repeated hour after that belongs to the new day). A
    calendar date a zone skips entirely (Samoa, 30 December 2011) is an empty
    day when ``day_change`` is midnight.

    The clock never restarts: with :meth:`GroceryReminder.reset
    <ctxmem.runtime.GroceryReminder.reset>` after shopping, day numbers go on
    counting, which the reminder allows (a new period may start at any day).

    Examples
    --------
    >>> from datetime import UTC, date, datetime, time
    >>> clock = Clock(date(2026, 10, 31), timezone="America/New_York", day_change=time(1, 30))
    >>> first, second = (datetime(2026, 11, 1, h, 15, tzinfo=UTC) for h in (5, 6))
    >>> clock.day_of(first), clock.day_of(second)  # both read 01:15 on the night clocks go back
    (1, 2)
    >>> clock.bounds(2)[0].isoformat()  # the first 01:30 (EDT): where day 2 begins
    '2026-11-01T05:30:00+00:00'
    """

    start: date
    timezone: str | tzinfo | None = None
    day_change: time = DEFAULT_DAY_CHANGE
    time_source: Callable[[], datetime] = field(default=utc_now, compare=False, repr=False)
    zone: tzinfo = field(init=False, compare=False, repr=False)
    _first: date = field(init=False, compare=False, repr=False)

    def __post_init__(self) -> None:
        _checked_day_change(self.day_change)
        zone = _checked_zone(self.timezone)
        if not callable(self.time_source):
            raise ValidationError(
                must(
                    "time_source",
                    _OWNER,
                    "a callable returning an aware datetime",
                    self.time_source,
                )
            )
        object.__setattr__(self, "zone", zone)
        start = self.start
        if isinstance(start, datetime):
            first = self._checked_date(start, "start", _OWNER)
        elif isinstance(start, date):
            first = start
        else:
            raise ValidationError(
                must("start", _OWNER, "a datetime.date or a timezone-aware datetime", start)
            )
        if first >= date.max - timedelta(days=1):
            raise ValidationError(must("start", _OWNER, "a date before the year 9999 ends", start))
        object.__setattr__(self, "_first", first)

    # -- the mapping -------------------------------------------------------------------------
    def _boundary(self, d: date) -> datetime:
        """The first moment, in UTC, at which the local clock shows ``day_change`` or
        later on date ``d``: where the logical day of date ``d`` begins."""
        wall = datetime.combine(d, self.day_change)
        first = wall.replace(tzinfo=self.zone).astimezone(UTC)  # fold=0: first occurrence
        if first.astimezone(self.zone).replace(tzinfo=None) == wall:
            return first
        # ``wall`` falls in a gap (the clocks jump over it). Both folds name moments on
        # either side of the jump; the first moment showing ``wall`` or later is the jump
        # itself. Local time rises through the interval, so bisection finds it (to 1 µs).
        other = wall.replace(tzinfo=self.zone, fold=1).astimezone(UTC)
        lo, hi = min(first, other), max(first, other)
        if lo.astimezone(self.zone).replace(tzinfo=None) >= wall:
            return lo
        step = timedelta(microseconds=1)
        while hi - lo > step:
            mid = lo + (hi - lo) // 2
            if mid.astimezone(self.zone).replace(tzinfo=None) >= wall:
                hi = mid
            else:
                lo = mid
        return hi

    def _checked_date(self, t: Any, name: str, owner: str) -> date:
        """:meth:`_date_holding` of a user's argument, checked and named in any error."""
        _checked_moment(t, name, owner)
        try:
            return self._date_holding(t)
        except OverflowError as e:
            raise ValidationError(
                must(name, owner, "a moment between the years 1 and 9999", t)
            ) from e

    def _date_holding(self, t: datetime) -> date:
        """The calendar date whose logical day holds the moment ``t``."""
        local = t.astimezone(self.zone).replace(tzinfo=None)
        d = local.date() if local.time() >= self.day_change else local.date() - timedelta(1)
        # Around a change of the clocks, the wall-clock guess may be one day off; the
        # boundaries rise with the date, so stepping to the right interval ends.
        u = t.astimezone(UTC)
        while u < self._boundary(d):
            d -= timedelta(1)
        while u >= self._boundary(d + timedelta(1)):
            d += timedelta(1)
        return d

    def day_of(self, t: datetime) -> int:
        """The logical day holding the moment ``t``.

        Parameters
        ----------
        t : datetime.datetime
            Timezone-aware; any zone (it is converted to the clock's).

        Returns
        -------
        int
            1 for the first day, then counting up: never less than 1.

        Raises
        ------
        ValidationError
            ``t`` is not a timezone-aware datetime, or is before day 1 begins.
        """
        owner = "Clock.day_of"
        d = self._checked_date(t, "t", owner)
        day = (d - self._first).days + 1
        if day < 1:
            raise ValidationError(
                must("t", owner, f"at or after the start of day 1 ({self._day_one()})", t)
            )
        return day

    def bounds(self, day: int) -> tuple[datetime, datetime]:
        """When logical ``day`` begins and ends: ``start <= t < end`` for its moments.

        Both are timezone-aware, in UTC; ``end`` is where ``day + 1`` begins, so
        consecutive days leave no gap and never overlap. (UTC because Python
        compares and subtracts two datetimes of one zone by their wall-clock
        times, which is wrong across a change of the clocks; use
        ``.astimezone(clock.zone)`` to show them.)

        Raises
        ------
        ValidationError
            ``day`` is not an integer of at least 1, or lies past the year 9999.
        """
        owner = "Clock.bounds"
        day = check_int(day, "day", owner, low=1)
        try:
            d = self._first + timedelta(days=day - 1)
            begin, end = self._boundary(d), self._boundary(d + timedelta(1))
        except OverflowError as e:
            raise ValidationError(must("day", owner, "a day before the year 9999 ends", day)) from e
        return begin, end

    def _day_one(self) -> str:
        return self._boundary(self._first).astimezone(self.zone).isoformat()

    # -- now -----------------------------------------------------------------------------------
    def now(self) -> datetime:
        """The current time from ``time_source``, as it gave it (in UTC by default).

        Raises
        ------
        ValidationError
            The time source returned something other than an aware datetime, or
            a time before day 1 begins (``start`` lies in the future: check the
            robot's clock and ``start``).
        """
        t = self.time_source()
        if not isinstance(t, datetime) or not _is_aware(t):
            raise ValidationError(
                f"The 'time_source' parameter of {_OWNER} must return a timezone-aware "
                f"datetime. Got {describe(t)} instead."
            )
        if t.astimezone(UTC) < self._boundary(self._first):
            raise ValidationError(
                must(
                    "start",
                    _OWNER,
                    f"no later than now ({t.isoformat()}, from the time source); day 1 "
                    f"begins {self._day_one()}",
                    self.start,
                )
            )
        return t

    def today(self) -> int:
        """The logical day now: ``day_of(now())``."""
        return self.day_of(self.now())

    # -- keeping it ----------------------------------------------------------------------------
    def as_dict(self) -> dict[str, str]:
        """The clock as JSON-ready strings: ``start`` (day 1's date), ``timezone``, ``day_change``.

        :meth:`from_dict` makes the same clock again, so a database can keep the
        clock its days were counted with (the robot commands do).

        Raises
        ------
        ValidationError
            The zone has no name to write: neither an IANA zone nor a fixed offset.

        Examples
        --------
        >>> from datetime import date
        >>> Clock(date(2026, 3, 1), timezone="Europe/London").as_dict()
        {'start': '2026-03-01', 'timezone': 'Europe/London', 'day_change': '04:00'}
        """
        return {
            "start": self._first.isoformat(),
            "timezone": _zone_name(self.zone),
            "day_change": self.day_change.isoformat(
                "minutes"
                if self.day_change == self.day_change.replace(second=0, microsecond=0)
                else "auto"
            ),
        }

    @classmethod
    def from_dict(cls, value: Any, time_source: Callable[[], datetime] = utc_now) -> Clock:
        """The clock :meth:`as_dict` wrote.

        Raises
        ------
        ValidationError
            ``value`` is not such a mapping, or one of its fields is malformed.
        """
        owner = "Clock.from_dict"
        keys = ("start", "timezone", "day_change")
        if not isinstance(value, dict) or sorted(value) != sorted(keys):
            raise ValidationError(
                must("value", owner, "a mapping with 'start', 'timezone', 'day_change'", value)
            )
        for key in keys:
            if not isinstance(value[key], str):
                raise ValidationError(must(key, owner, "a string", value[key]))
        try:
            start = date.fromisoformat(value["start"])
        except ValueError:
            raise ValidationError(
                must("start", owner, "a date YYYY-MM-DD", value["start"])
            ) from None
        return cls(
            start,
            timezone=_zone_from_name(value["timezone"], owner),
            day_change=_time_from_text(value["day_change"], owner),
            time_source=time_source,
        )


def _zone_name(zone: tzinfo) -> str:
    """An IANA zone's key, or a fixed offset as ``UTC`` / ``UTC+02:00``."""
    key = getattr(zone, "key", None)
    if isinstance(key, str) and key:
        return key
    if isinstance(zone, timezone):
        offset = zone.utcoffset(None)
        if not offset:
            return "UTC"
        sign = "-" if offset < timedelta(0) else "+"
        minutes = abs(offset) // timedelta(minutes=1)
        return f"UTC{sign}{minutes // 60:02d}:{minutes % 60:02d}"
    raise ValidationError(
        must("timezone", "Clock.as_dict", "an IANA zone or a fixed offset, to be written", zone)
    )


def _zone_from_name(name: str, owner: str) -> tzinfo:
    if name.startswith("UTC") and name[3:4] in ("+", "-"):
        try:
            hours, minutes = (int(x) for x in name[4:].split(":"))
            offset = timedelta(hours=hours, minutes=minutes)
            return timezone(-offset if name[3] == "-" else offset)
        except ValueError:
            raise ValidationError(
                must("timezone", owner, "a zone name or UTC±HH:MM", name)
            ) from None
    return _zone_by_name(name, "timezone", owner)


def _time_from_text(text: str, owner: str) -> time:
    try:
        t = time.fromisoformat(text)
    except ValueError:
        t = None
    if t is None or t.tzinfo is not None:
        raise ValidationError(must("day_change", owner, "a local time HH:MM[:SS[.ffffff]]", text))
    return t


def parse_time_of_day(text: Any, name: str, owner: str) -> time:
    """A local time of day from ``HH:MM`` or ``HH:MM:SS`` (what a command line or file holds).

    Raises
    ------
    ValidationError
        ``text`` is not such a time (the message names ``name`` of ``owner``).

    Examples
    --------
    >>> parse_time_of_day("04:00", "day_change", "Clock")
    datetime.time(4, 0)
    """
    if isinstance(text, str):
        fields = text.strip().split(":")
        if len(fields) in (2, 3) and all(
            len(f) == 2 and f.isascii() and f.isdigit() for f in fields
        ):
            h, m, sec = (int(f) for f in [*fields, "00"][:3])
            if h < 24 and m < 60 and sec < 60:
                return time(h, m, sec)
    raise ValidationError(must(name, owner, "a time of day HH:MM or HH:MM:SS", text))


def _once_per_context(look: Look) -> Look:
    """``look``, calling the robot once per context; later calls get what it saw."""
    seen: dict[str, Sequence[Detection]] = {}

    def look_once(context: str) -> Sequence[Detection]:
        if context not in seen:
            seen[context] = look(context)
        return seen[context]

    return look_once


def _moment_now(clock: Clock, now: datetime | None, owner: str) -> datetime:
    """``now`` checked, or the clock's own time."""
    if now is None:
        return clock.now()
    _checked_moment(now, "now", owner)
    if now.astimezone(UTC) < clock._boundary(clock._first):
        raise ValidationError(
            must("now", owner, f"at or after the start of day 1 ({clock._day_one()})", now)
        )
    return now


def catch_up(
    reminder: GroceryReminder,
    clock: Clock,
    now: datetime | None = None,
    look: Look | None = None,
) -> list[MissingReport]:
    """Close, in order, every logical day the clock has passed and ``reminder`` left open.

    The days from the first one still open in the reminder's shopping period up
    to yesterday (by ``clock``) are closed with ``reminder.end_day``; days the
    robot skipped (it was off, or saw nothing) are closed too, with no views.
    The current day stays open for patrol. Calling it again closes nothing new.

    Parameters
    ----------
    reminder : GroceryReminder
        In memory or durable (:meth:`GroceryReminder.open
        <ctxmem.runtime.GroceryReminder.open>`); a durable one first applies
        what other processes wrote, and commits each closed day.
    clock : Clock
    now : datetime.datetime, optional
        Timezone-aware; default ``clock.now()``.
    look : callable, optional
        ``look(context) -> detections``, as for ``end_day``: called when a
        report has items. Within one call each storage context is looked at
        once at most, and what was seen there serves every report of the call.

    Returns
    -------
    list of MissingReport
        The reports of the days closed when the short-term memory was due, in
        order (each has its ``day``); empty when nothing was due or nothing open.

    Raises
    ------
    ValidationError
        An argument is of the wrong type; ``now`` is naive or before day 1; the
        reminder already closed or observed a day after the clock's current
        day (the clock is not the one the reminder was used with).

    Notes
    -----
    Which days: after the last day ``end_day`` closed in the reminder's
    period, or from its last observed day when none was closed. A period with
    neither (a fresh reminder, or one just :meth:`reset
    <ctxmem.runtime.GroceryReminder.reset>` after shopping) has not begun
    and nothing is closed: it begins on the first day the robot observes.
    The clock never restarts, so days keep counting across shopping periods.

    If closing a day raises (``look`` fails), the days before it stay closed
    (committed, for a durable reminder) and that day stays open: call again.

    Examples
    --------
    >>> from datetime import UTC, date, datetime
    >>> from ctxmem.encoding import Detection as D
    >>> from ctxmem.runtime import GroceryReminder
    >>> r = GroceryReminder(storage=())
    >>> for _ in range(3):
    ...     r.teach("kitchen", [D("milk"), D("apple")])
    >>> r.learn_contexts()
    >>> clock = Clock(date(2026, 3, 1), timezone="UTC")
    >>> r.observe([D("apple")], "kitchen", day=clock.day_of(datetime(2026, 3, 1, 9, tzinfo=UTC)))
    >>> [report.day for report in catch_up(r, clock, datetime(2026, 3, 6, 9, tzinfo=UTC))]
    [2, 4]
    >>> r.last_closed_day, catch_up(r, clock, datetime(2026, 3, 6, 9, tzinfo=UTC))
    (5, [])
    """
    from ctxmem.runtime import GroceryReminder  # late: the runtime needs numpy and more

    owner = "catch_up"
    if not isinstance(reminder, GroceryReminder):
        raise ValidationError(must("reminder", owner, "a GroceryReminder", reminder))
    if not isinstance(clock, Clock):
        raise ValidationError(must("clock", owner, "a Clock", clock))
    if look is not None and not callable(look):
        raise ValidationError(must("look", owner, "callable or None", look))
    days = _days_to_close(reminder, clock, now, owner)
    looking = None if look is None else _once_per_context(look)
    reports = []
    for day in days:
        report = reminder.end_day(day, looking)
        if report is not None:
            reports.append(report)
    return reports


def days_to_close(reminder: GroceryReminder, clock: Clock, now: datetime | None = None) -> range:
    """The days :func:`catch_up` would close now, in order (empty when none).

    Raises
    ------
    ValidationError
        As :func:`catch_up`.
    """
    from ctxmem.runtime import GroceryReminder

    owner = "days_to_close"
    if not isinstance(reminder, GroceryReminder):
        raise ValidationError(must("reminder", owner, "a GroceryReminder", reminder))
    if not isinstance(clock, Clock):
        raise ValidationError(must("clock", owner, "a Clock", clock))
    return _days_to_close(reminder, clock, now, owner)


def _days_to_close(
    reminder: GroceryReminder, clock: Clock, now: datetime | None, owner: str
) -> range:
    moment = _moment_now(clock, now, owner)
    today = clock.day_of(moment)
    reminder.refresh()  # what other processes recorded (nothing in memory)
    last_closed = reminder.last_closed_day
    observations = reminder.stcm.observations
    last_seen = observations[-1].day if observations else None
    used = [d for d in (last_closed, last_seen) if d is not None]
    if not used:
        return range(0)  # the period has not begun
    if max(used) > today:
        what = "closed" if last_closed is not None and last_closed == max(used) else "observed"
        raise ValidationError(
            f"The 'clock' parameter of {owner} must give a day no earlier than day "
            f"{max(used)}, which the reminder already {what}. Got day {today} "
            f"({moment.isoformat()}) "
            "instead: is this the clock (start, timezone) the reminder was used with?"
        )
    first = max(last_closed + 1 if last_closed is not None else 0, last_seen or 0)
    return range(first, max(first, today))
