"""Logical days from the wall clock: the Clock's mapping and closing the days it passed."""

from __future__ import annotations

import doctest
import itertools
import os
import shutil
from collections.abc import Callable, Sequence
from dataclasses import FrozenInstanceError
from datetime import UTC, date, datetime, time, timedelta, timezone, tzinfo
from pathlib import Path
from typing import Any
from zoneinfo import ZoneInfo

import pytest
from hypothesis import given
from hypothesis import strategies as st

import ctxmem.robot.clock as clock_module
from ctxmem.encoding import Detection as D
from ctxmem.exceptions import ValidationError
from ctxmem.robot.clock import DEFAULT_DAY_CHANGE, Clock, catch_up, system_timezone, utc_now
from ctxmem.runtime import GroceryReminder
from strategies import CLOCK_ZONES, clocks, moments_after

LONDON = ZoneInfo("Europe/London")
NEW_YORK = ZoneInfo("America/New_York")
US = timedelta(microseconds=1)


def at(text: str) -> datetime:
    """An aware datetime from ISO text with its offset, e.g. '2026-03-01T09:00+00:00'."""
    t = datetime.fromisoformat(text)
    assert t.tzinfo is not None, "test bug: give the offset"
    return t


def utc(t: datetime) -> datetime:
    return t.astimezone(UTC)


def day_number(clock: Clock, d: date) -> int:
    return (d - clock.bounds(1)[0].astimezone(clock.zone).date()).days + 1


class FakeTime:
    """A settable time source."""

    def __init__(self, t: datetime) -> None:
        self.t = t

    def __call__(self) -> datetime:
        return self.t


def test_doctests() -> None:
    result = doctest.testmod(clock_module, optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0
    assert result.failed == 0


# -- the mapping -----------------------------------------------------------------------------------


def test_a_late_night_visit_belongs_to_the_day_before() -> None:
    clock = Clock(date(2026, 1, 10), timezone="Europe/London")
    assert clock.day_change == DEFAULT_DAY_CHANGE == time(4)
    assert clock.day_of(at("2026-01-10T04:00+00:00")) == 1  # day 1 begins at 04:00
    assert clock.day_of(at("2026-01-10T23:59+00:00")) == 1
    assert clock.day_of(at("2026-01-11T02:30+00:00")) == 1  # still the evening of day 1
    assert clock.day_of(at("2026-01-11T03:59:59.999999+00:00")) == 1
    assert clock.day_of(at("2026-01-11T04:00+00:00")) == 2
    assert clock.day_of(at("2026-02-09T12:00+00:00")) == 31


def test_moments_are_read_in_the_clocks_zone_whatever_zone_they_carry() -> None:
    clock = Clock(date(2026, 1, 10), timezone="America/New_York")  # UTC-5 in January
    assert clock.day_of(at("2026-01-11T08:30+00:00")) == 1  # 03:30 in New York
    assert clock.day_of(at("2026-01-11T09:00+00:00")) == 2  # 04:00 in New York
    assert clock.day_of(at("2026-01-11T18:00+09:00")) == 2  # 04:00 in New York, from Tokyo
    assert clock.bounds(2) == (at("2026-01-11T09:00+00:00"), at("2026-01-12T09:00+00:00"))


def test_a_datetime_start_names_the_logical_day_that_holds_it() -> None:
    ran = datetime(2026, 5, 2, 1, 15, tzinfo=LONDON)  # first run at 01:15: the evening of 1 May
    clock = Clock(ran, timezone="Europe/London")
    assert clock.bounds(1)[0] == utc(datetime(2026, 5, 1, 4, tzinfo=LONDON))
    assert clock.day_of(ran) == 1
    assert clock.day_of(datetime(2026, 5, 1, 20, tzinfo=LONDON)) == 1  # earlier, same day
    assert clock.day_of(datetime(2026, 5, 2, 4, tzinfo=LONDON)) == 2
    later = Clock(datetime(2026, 5, 2, 9, tzinfo=UTC), timezone="Europe/London")
    assert later.bounds(1)[0] == utc(datetime(2026, 5, 2, 4, tzinfo=LONDON))


def test_day_change_at_midnight_and_late_evening() -> None:
    midnight = Clock(date(2026, 1, 1), timezone="UTC", day_change=time(0))
    assert midnight.day_of(at("2026-01-01T23:59+00:00")) == 1
    assert midnight.day_of(at("2026-01-02T00:00+00:00")) == 2
    evening = Clock(date(2026, 1, 1), timezone="UTC", day_change=time(22, 30))
    assert evening.bounds(1) == (at("2026-01-01T22:30+00:00"), at("2026-01-02T22:30+00:00"))
    assert evening.day_of(at("2026-01-02T22:00+00:00")) == 1


def test_a_fixed_offset_tzinfo_is_accepted() -> None:
    clock = Clock(date(2026, 1, 1), timezone=timezone(timedelta(hours=2)))
    assert clock.zone == timezone(timedelta(hours=2))
    assert clock.bounds(1)[0] == at("2026-01-01T02:00+00:00")


def test_any_pep_495_tzinfo_gives_the_same_days() -> None:
    dateutil_tz = pytest.importorskip("dateutil.tz")
    for day_change in (time(1, 30), time(2, 30), time(4)):
        ours = Clock(date(2026, 1, 1), timezone="America/New_York", day_change=day_change)
        theirs = Clock(date(2026, 1, 1), dateutil_tz.gettz("America/New_York"), day_change)
        assert [ours.bounds(d) for d in range(1, 400)] == [theirs.bounds(d) for d in range(1, 400)]


class _PytzLike(tzinfo):
    """Shaped like a pytz zone: attached directly it gives its first (LMT) offset."""

    zone = "Europe/London"

    def utcoffset(self, dt: datetime | None) -> timedelta | None:
        return timedelta(minutes=-1)

    def localize(self, dt: datetime) -> datetime:
        raise AssertionError("not used")


@pytest.mark.parametrize(
    ("name", "meant"),
    [
        ("europe/london", "'Europe/London'"),
        ("LONDON", "'Europe/London'"),
        ("America/New_Yrok", "'America/New_York'"),
    ],
)
def test_a_misspelt_zone_is_refused_with_the_zone_it_was_meant_to_be(name: str, meant: str) -> None:
    with pytest.raises(ValidationError, match=f"Got '{name}' instead. Did you mean {meant}"):
        Clock(date(2026, 1, 1), timezone=name)


def test_a_zone_like_no_other_is_refused_without_a_guess() -> None:
    with pytest.raises(ValidationError) as caught:
        Clock(date(2026, 1, 1), timezone="Mars/Olympus_Mons")
    assert "Did you mean" not in str(caught.value)


def test_a_pytz_zone_is_used_by_its_name() -> None:
    assert Clock(date(2026, 1, 1), timezone=_PytzLike()).zone == LONDON


@pytest.mark.parametrize(
    ("zone", "day", "day_change", "begins", "ends", "hours"),
    [
        # London forward at 01:00 GMT on 29 March 2026, back at 01:00 GMT on 25 October.
        ("Europe/London", date(2026, 3, 28), time(4), "03-28T04:00Z", "03-29T03:00Z", 23),
        ("Europe/London", date(2026, 10, 24), time(4), "10-24T03:00Z", "10-25T04:00Z", 25),
        # day change 01:30, inside the skipped hour (01:00-02:00 local does not exist):
        # the day changes at the jump, 01:00 GMT = 02:00 BST
        ("Europe/London", date(2026, 3, 29), time(1, 30), "03-29T01:00Z", "03-30T00:30Z", 23.5),
        ("Europe/London", date(2026, 3, 28), time(1, 30), "03-28T01:30Z", "03-29T01:00Z", 23.5),
        # day change 01:30, inside the repeated hour: at its first occurrence (01:30 BST)
        ("Europe/London", date(2026, 10, 25), time(1, 30), "10-25T00:30Z", "10-26T01:30Z", 25),
        # New York forward at 02:00 EST on 8 March 2026, back at 02:00 EDT on 1 November.
        ("America/New_York", date(2026, 3, 8), time(2, 30), "03-08T07:00Z", "03-09T06:30Z", 23.5),
        ("America/New_York", date(2026, 3, 7), time(2, 30), "03-07T07:30Z", "03-08T07:00Z", 23.5),
        ("America/New_York", date(2026, 11, 1), time(1, 30), "11-01T05:30Z", "11-02T06:30Z", 25),
        ("America/New_York", date(2026, 10, 31), time(1, 30), "10-31T05:30Z", "11-01T05:30Z", 24),
        ("America/New_York", date(2026, 3, 7), time(4), "03-07T09:00Z", "03-08T08:00Z", 23),
    ],
)
def test_a_day_with_a_change_of_the_clocks_is_one_day(
    zone: str, day: date, day_change: time, begins: str, ends: str, hours: float
) -> None:
    clock = Clock(date(2026, 1, 1), timezone=zone, day_change=day_change)
    n = day_number(clock, day)
    begin, end = clock.bounds(n)
    assert begin == at(f"2026-{begins.removesuffix('Z')}+00:00")
    assert end == at(f"2026-{ends.removesuffix('Z')}+00:00")
    assert utc(end) - utc(begin) == timedelta(hours=hours)
    assert clock.day_of(begin) == n
    assert clock.day_of(end - US) == n
    assert clock.day_of(end) == n + 1


def test_the_repeated_hour_after_the_day_change_belongs_to_the_new_day() -> None:
    clock = Clock(date(2026, 1, 1), timezone="America/New_York", day_change=time(1, 30))
    n = day_number(clock, date(2026, 11, 1))
    first_pass = datetime(2026, 11, 1, 1, 15, tzinfo=NEW_YORK)  # 01:15 EDT, before the change
    second_pass = datetime(2026, 11, 1, 1, 15, fold=1, tzinfo=NEW_YORK)  # 01:15 EST, after it
    assert clock.day_of(first_pass) == n - 1
    assert clock.day_of(second_pass) == n
    assert clock.day_of(datetime(2026, 11, 1, 1, 45, fold=1, tzinfo=NEW_YORK)) == n


def test_a_calendar_date_the_zone_skips_is_an_empty_day_at_midnight() -> None:
    # Samoa went from 29 December 2011 23:59:59 straight to 31 December.
    clock = Clock(date(2011, 12, 28), timezone="Pacific/Apia", day_change=time(0))
    begin, end = clock.bounds(3)  # 30 December 2011
    assert begin == end
    assert clock.day_of(begin) == 4
    assert clock.day_of(begin - US) == 2


@given(clock=clocks(), data=st.data())
def test_day_of_is_monotone_and_inside_its_bounds(clock: Clock, data: st.DataObject) -> None:
    t1 = data.draw(moments_after(clock))
    t2 = data.draw(moments_after(clock))
    if utc(t1) > utc(t2):
        t1, t2 = t2, t1
    d1, d2 = clock.day_of(t1), clock.day_of(t2)
    assert 1 <= d1 <= d2
    begin, end = clock.bounds(d1)
    assert utc(begin) <= utc(t1) < utc(end)


@given(clock=clocks(), day=st.integers(1, 15_000))
def test_bounds_are_contiguous_and_round_trip(clock: Clock, day: int) -> None:
    begin, end = clock.bounds(day)
    after_begin, after_end = clock.bounds(day + 1)
    assert begin.utcoffset() == timedelta(0)  # in UTC, safe to compare and subtract
    assert end == after_begin
    assert begin <= end < after_end
    assert timedelta(0) <= end - begin <= timedelta(hours=26)  # Apia's date line jump: 0
    if begin < end:
        assert clock.day_of(begin) == day
        assert clock.day_of(end - US) == day
        assert clock.day_of(begin.astimezone(clock.zone)) == day


@given(clock=clocks(), day=st.integers(1, 15_000))
def test_a_day_begins_at_the_first_moment_the_local_clock_shows_the_day_change(
    clock: Clock, day: int
) -> None:
    begin, _ = clock.bounds(day)
    wall = datetime.combine(clock.bounds(1)[0].astimezone(clock.zone).date(), clock.day_change)
    wall += timedelta(days=day - 1)
    if day == 1:
        wall = datetime.combine(clock.start, clock.day_change)
    local = begin.astimezone(clock.zone).replace(tzinfo=None)
    before = (begin - US).astimezone(clock.zone).replace(tzinfo=None)
    assert local >= wall
    assert before < wall


@pytest.mark.parametrize("zone", CLOCK_ZONES)
def test_every_day_of_two_years_round_trips_around_each_change_of_the_clocks(zone: str) -> None:
    # 2011-2012 hold every kind of change these zones know, Apia's lost date included.
    for day_change in (time(0), time(0, 30), time(1, 30), time(2, 30), time(4), time(23, 59)):
        clock = Clock(date(2011, 1, 1), timezone=zone, day_change=day_change)
        edges = [clock.bounds(day)[0] for day in range(1, 733)]
        for day, (begin, end) in enumerate(itertools.pairwise(edges), start=1):
            assert begin <= end
            wall = datetime.combine(date(2011, 1, 1) + timedelta(days=day - 1), day_change)
            assert begin.astimezone(clock.zone).replace(tzinfo=None) >= wall
            assert (begin - US).astimezone(clock.zone).replace(tzinfo=None) < wall
            if begin < end:
                assert clock.day_of(begin) == day
                assert clock.day_of(end - US) == day
                assert clock.day_of(begin + (end - begin) / 2) == day


# -- bad input -------------------------------------------------------------------------------------


def test_naive_datetimes_are_refused_never_guessed() -> None:
    clock = Clock(date(2026, 1, 1), timezone="UTC")
    with pytest.raises(ValidationError, match=r"'t' parameter of Clock.day_of .*timezone-aware"):
        clock.day_of(datetime(2026, 1, 2, 12))
    with pytest.raises(ValidationError, match=r"'start' parameter of Clock .*timezone-aware"):
        Clock(datetime(2026, 1, 1, 12), timezone="UTC")
    with pytest.raises(ValidationError, match=r"'t' parameter .*a timezone-aware datetime"):
        clock.day_of(date(2026, 1, 2))  # type: ignore[arg-type]


class _NoOffset(tzinfo):
    def utcoffset(self, dt: datetime | None) -> timedelta | None:
        return None


@pytest.mark.parametrize(
    ("kwargs", "pattern"),
    [
        ({"timezone": "Europe/Londn"}, r"'timezone' parameter of Clock .*IANA.*'Europe/Londn'"),
        ({"timezone": ""}, r"'timezone' parameter of Clock"),
        ({"timezone": "../../etc/passwd"}, r"'timezone' parameter of Clock"),
        ({"timezone": 2}, r"'timezone' parameter of Clock .*Got 2 instead"),
        ({"timezone": _NoOffset()}, r"'timezone' parameter .*gives a UTC offset"),
        ({"day_change": "04:00"}, r"'day_change' parameter of Clock .*datetime.time.*'04:00'"),
        ({"day_change": 4}, r"'day_change' parameter of Clock must be a datetime.time"),
        ({"day_change": time(4, tzinfo=UTC)}, r"'day_change' .*without tzinfo"),
        ({"day_change": time(1, 30, fold=1)}, r"'day_change' .*fold=0"),
        ({"time_source": None}, r"'time_source' parameter of Clock must be a callable"),
        ({"start": "2026-01-01"}, r"'start' parameter of Clock must be a datetime.date"),
        ({"start": date(9999, 12, 31)}, r"'start' parameter of Clock"),
    ],
)
def test_bad_parameters_are_named(kwargs: dict[str, Any], pattern: str) -> None:
    arguments: dict[str, Any] = {"start": date(2026, 1, 1), "timezone": "UTC", **kwargs}
    with pytest.raises(ValidationError, match=pattern):
        Clock(**arguments)


@pytest.mark.parametrize("day", [0, -3, True, 2.0, "3", 10**9])
def test_bounds_refuses_days_that_do_not_exist(day: Any) -> None:
    with pytest.raises(ValidationError, match=r"'day' parameter of Clock.bounds"):
        Clock(date(2026, 1, 1), timezone="UTC").bounds(day)


def test_times_before_day_one_are_an_error() -> None:
    clock = Clock(date(2026, 1, 10), timezone="Europe/London")
    with pytest.raises(ValidationError, match=r"at or after the start of day 1 \(2026-01-10T04:00"):
        clock.day_of(at("2026-01-10T03:59+00:00"))
    with pytest.raises(ValidationError, match=r"'t' parameter"):
        clock.day_of(at("1990-01-01T00:00+00:00"))


def test_the_clock_is_frozen_and_compares_by_its_parameters() -> None:
    clock = Clock(date(2026, 1, 1), timezone="UTC")
    with pytest.raises(FrozenInstanceError):
        clock.day_change = time(3)  # type: ignore[misc]
    assert clock == Clock(date(2026, 1, 1), timezone="UTC", time_source=FakeTime(datetime.now(UTC)))
    assert clock != Clock(date(2026, 1, 1), timezone="UTC", day_change=time(3))
    assert "Clock(start=datetime.date(2026, 1, 1), timezone='UTC'" in repr(clock)


# -- now -------------------------------------------------------------------------------------------


def test_now_comes_from_the_time_source() -> None:
    source = FakeTime(at("2026-01-12T10:00+00:00"))
    clock = Clock(date(2026, 1, 10), timezone="Europe/London", time_source=source)
    assert clock.now() == source.t
    assert clock.today() == 3
    source.t = at("2026-01-13T03:00+00:00")
    assert clock.today() == 3
    default = Clock(date(2026, 1, 1), timezone="UTC")
    assert default.time_source is utc_now
    assert abs(default.now() - datetime.now(UTC)) < timedelta(minutes=1)


def test_a_start_in_the_future_or_a_bad_time_source_is_an_error() -> None:
    future = Clock(date(2030, 1, 1), timezone="UTC", time_source=FakeTime(at("2026-01-01T12:00Z")))
    with pytest.raises(ValidationError, match=r"'start' parameter of Clock must be no later than"):
        future.now()
    with pytest.raises(ValidationError, match=r"'start' parameter"):
        future.today()
    naive = Clock(date(2026, 1, 1), timezone="UTC", time_source=lambda: datetime(2026, 1, 2))
    with pytest.raises(ValidationError, match=r"'time_source' .*must return a timezone-aware"):
        naive.now()
    text = Clock(date(2026, 1, 1), timezone="UTC", time_source=lambda: "now")  # type: ignore[arg-type,return-value]
    with pytest.raises(ValidationError, match=r"Got 'now' instead"):
        text.now()


# -- the system's zone -----------------------------------------------------------------------------


def test_the_system_zone_comes_from_tz(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("TZ", "Europe/Paris")
    assert system_timezone() == ZoneInfo("Europe/Paris")
    assert Clock(date(2026, 1, 1)).zone == ZoneInfo("Europe/Paris")
    monkeypatch.setenv("TZ", ":Asia/Tokyo")
    assert system_timezone() == ZoneInfo("Asia/Tokyo")
    monkeypatch.setenv("TZ", "Not/AZone")
    with pytest.raises(ValidationError, match=r"TZ environment variable \('Not/AZone'\)"):
        Clock(date(2026, 1, 1))


def _zone_file(name: str) -> Path:
    import zoneinfo

    for root in zoneinfo.TZPATH:
        candidate = Path(root, name)
        if candidate.is_file():
            return candidate
    pytest.skip(f"no system zone file for {name}")


def test_the_system_zone_comes_from_etc_localtime(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.delenv("TZ", raising=False)
    source = _zone_file("Europe/London")
    tree = tmp_path / "zoneinfo" / "Europe"
    tree.mkdir(parents=True)
    shutil.copy(source, tree / "London")
    link = tmp_path / "localtime"
    os.symlink(tree / "London", link)
    assert system_timezone(localtime=link) == ZoneInfo("Europe/London")  # by its name
    copy = tmp_path / "copied"
    shutil.copy(source, copy)  # a plain copy of the zone file: read it, rules and all
    zone = system_timezone(localtime=copy, timezone_file=tmp_path / "absent")
    assert datetime(2026, 7, 1, tzinfo=zone).utcoffset() == timedelta(hours=1)
    assert datetime(2026, 1, 1, tzinfo=zone).utcoffset() == timedelta(0)
    named = tmp_path / "timezone"
    named.write_text("America/New_York\n", encoding="utf-8")
    assert system_timezone(localtime=tmp_path / "absent", timezone_file=named) == NEW_YORK


def test_no_system_zone_is_an_error_not_a_guess(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.delenv("TZ", raising=False)
    junk = tmp_path / "junk"
    junk.write_text("not a zone\n", encoding="utf-8")
    with pytest.raises(ValidationError, match=r"could not be found .*pass .* as timezone="):
        system_timezone(localtime=junk, timezone_file=junk)


# -- closing the days ------------------------------------------------------------------------------

START = date(2026, 3, 1)


def noon(day: int) -> datetime:
    """Noon of logical ``day`` of the tests' clock, in London."""
    return datetime.combine(START + timedelta(days=day - 1), time(12), tzinfo=LONDON)


def household(reminder: GroceryReminder) -> GroceryReminder:
    for _ in range(3):
        reminder.teach("kitchen", [D("milk"), D("apple")])
        reminder.teach("office", [D("book")])
        reminder.teach("storage_space", [D("milk")])
    reminder.learn_contexts()
    return reminder


class Recording(GroceryReminder):
    """Records every day end_day closed (the paper's product rule unless told otherwise)."""

    def __init__(self, **params: Any) -> None:
        params.setdefault("reasoner", "product")
        super().__init__(**params)
        self.closed: list[int] = []

    def end_day(self, day: int, look: Any = None) -> Any:
        report = super().end_day(day, look)
        self.closed.append(day)
        return report


def test_each_day_the_clock_passed_is_closed_once_and_today_stays_open() -> None:
    clock = Clock(START, timezone="Europe/London")
    robot = household(Recording(storage=()))
    robot.observe([D("apple"), D("book")], "kitchen", day=clock.day_of(noon(1)))
    assert catch_up(robot, clock, noon(1)) == []  # day 1 is today: open
    assert robot.closed == []
    assert catch_up(robot, clock, datetime(2026, 3, 2, 3, 30, tzinfo=LONDON)) == []  # 03:30
    assert robot.closed == []
    assert catch_up(robot, clock, noon(2)) == []  # day 1 closed, not yet due
    assert robot.closed == [1]
    robot.observe([D("apple")], "kitchen", day=2)
    (report,) = catch_up(robot, clock, noon(3))
    assert report.day == 2 and report.missing == ("milk",)
    assert catch_up(robot, clock, noon(3)) == []  # idempotent
    assert robot.closed == [1, 2]
    assert robot.last_closed_day == 2


def test_a_restart_that_skipped_days_closes_each_of_them_in_order() -> None:
    clock = Clock(START, timezone="Europe/London")
    robot = household(Recording(storage=()))
    twin = household(GroceryReminder(storage=(), reasoner="product"))
    for r in (robot, twin):
        r.observe([D("apple"), D("book")], "kitchen", day=1)
    reports = catch_up(robot, clock, noon(8))
    assert robot.closed == [1, 2, 3, 4, 5, 6, 7]
    expected = [twin.end_day(day) for day in range(1, 8)]  # what closing by hand gives
    assert reports == [r for r in expected if r is not None]
    assert [r.day for r in reports] == [2, 4, 6]
    assert catch_up(robot, clock, noon(8)) == []
    assert robot.closed == [1, 2, 3, 4, 5, 6, 7]


def test_nothing_is_closed_before_a_period_begins() -> None:
    clock = Clock(START, timezone="Europe/London")
    unlearned = Recording(storage=())
    assert catch_up(unlearned, clock, noon(5)) == []  # nothing taught, observed or closed
    robot = household(Recording(storage=()))
    assert catch_up(robot, clock, noon(5)) == []
    robot.observe([D("apple")], "kitchen", day=5)  # the period begins on day 5
    assert catch_up(robot, clock, noon(6)) == []
    assert robot.closed == [5]


def test_days_keep_counting_across_shopping() -> None:
    clock = Clock(START, timezone="Europe/London")
    robot = household(Recording(storage=()))
    robot.observe([D("apple")], "kitchen", day=1)
    catch_up(robot, clock, noon(3))
    robot.reset()  # shopping on day 3: the next period begins when the robot next observes
    assert catch_up(robot, clock, noon(6)) == []
    assert robot.closed == [1, 2]
    robot.observe([D("apple"), D("book")], "kitchen", day=clock.day_of(noon(6)))
    (report,) = catch_up(robot, clock, noon(9))
    assert robot.closed == [1, 2, 6, 7, 8]
    assert report.day == 7  # the new period's first window: days 6 and 7


def test_look_runs_once_per_storage_context_per_call() -> None:
    clock = Clock(START, timezone="Europe/London")
    robot = household(GroceryReminder(storage=("storage_space",), reasoner="product"))
    robot.observe([D("apple"), D("book")], "kitchen", day=1)
    looked: list[str] = []

    def look(context: str) -> list[D]:
        looked.append(context)
        return [D("milk")]

    reports = catch_up(robot, clock, noon(7), look=look)
    assert [r.day for r in reports] == [2, 4, 6]
    assert reports[0].in_storage == ("milk",)
    # Days 3-6 had no view at all: no evidence that anything is gone, so nothing to look for.
    assert [r.items for r in reports[1:]] == [(), ()]
    assert looked == ["storage_space"]


def test_a_failing_look_leaves_the_earlier_days_closed_and_its_day_open() -> None:
    clock = Clock(START, timezone="Europe/London")
    robot = household(Recording(storage=("storage_space",)))
    robot.observe([D("apple"), D("book")], "kitchen", day=1)
    calls = []

    def stuck(context: str) -> Sequence[D]:
        calls.append(context)
        raise RuntimeError("the arm is stuck")

    with pytest.raises(RuntimeError, match="stuck"):
        catch_up(robot, clock, noon(5), look=stuck)
    assert robot.last_closed_day == 1  # day 2, due with items, stays open
    reports = catch_up(robot, clock, noon(5), look=lambda c: [D("milk")])
    assert [r.day for r in reports] == [2, 4]
    assert robot.last_closed_day == 4


def test_a_clock_behind_the_reminder_is_refused_and_changes_nothing() -> None:
    clock = Clock(START, timezone="Europe/London")
    robot = household(Recording(storage=()))
    robot.observe([D("apple")], "kitchen", day=1)
    for day in range(1, 6):
        robot.end_day(day)
    with pytest.raises(
        ValidationError,
        match=r"no earlier than day 5, which the reminder already closed. Got day 3",
    ):
        catch_up(robot, clock, noon(3))
    other = household(Recording(storage=()))
    other.observe([D("apple")], "kitchen", day=9)
    with pytest.raises(ValidationError, match=r"day 9, which the reminder already observed"):
        catch_up(other, clock, noon(4))
    assert robot.closed == [1, 2, 3, 4, 5] and other.closed == []


@pytest.mark.parametrize(
    ("call", "pattern"),
    [
        (
            lambda r, c: catch_up(r, c, datetime(2026, 3, 5, 12)),
            r"'now' parameter of catch_up .*timezone-aware",
        ),
        (
            lambda r, c: catch_up(r, c, noon(0)),
            r"'now' parameter of catch_up must be at or after the start of day 1",
        ),
        (lambda r, c: catch_up(r, c, "today"), r"'now' parameter of catch_up"),
        (
            lambda r, c: catch_up("robot", c, noon(3)),
            r"'reminder' parameter of catch_up must be a GroceryReminder",
        ),
        (
            lambda r, c: catch_up(r, date(2026, 3, 1), noon(3)),
            r"'clock' parameter of catch_up must be a Clock",
        ),
        (
            lambda r, c: catch_up(r, c, noon(3), look="storage"),
            r"'look' parameter of catch_up must be callable",
        ),
    ],
)
def test_bad_arguments_to_catch_up_change_nothing(
    call: Callable[[GroceryReminder, Clock], Any], pattern: str
) -> None:
    clock = Clock(START, timezone="Europe/London")
    robot = household(Recording(storage=()))
    robot.observe([D("apple")], "kitchen", day=1)
    with pytest.raises(ValidationError, match=pattern):
        call(robot, clock)
    assert robot.closed == [] and robot.last_closed_day is None


def test_teaching_after_learning_is_learned_before_a_day_is_closed() -> None:
    clock = Clock(START, timezone="Europe/London")
    robot = household(GroceryReminder(storage=(), reasoner="product"))
    robot.observe([D("apple")], "kitchen", day=1)
    robot.teach("bathroom", [D("soap")])  # the next end_day learns again first
    assert catch_up(robot, clock, noon(3))[0].day == 2
    assert "bathroom" in robot.ltcm.cluster_contexts_


@given(steps=st.lists(st.tuples(st.integers(0, 3 * 86_400), st.booleans()), max_size=12))
def test_after_every_catch_up_every_day_before_today_is_closed_in_order(
    steps: list[tuple[int, bool]],
) -> None:
    clock = Clock(START, timezone="Europe/London", day_change=time(4))
    robot = household(Recording(storage=()))
    t = datetime(2026, 3, 1, 4, tzinfo=LONDON).astimezone(UTC)
    begun = False
    for seconds, patrol in steps:
        t += timedelta(seconds=seconds)
        today = clock.day_of(t)
        catch_up(robot, clock, t)
        if begun:
            assert robot.last_closed_day == today - 1 or (
                robot.last_closed_day is None and today == robot.stcm.observations[0].day
            )
        if patrol:
            robot.observe([D("apple")], "kitchen", day=today)
            begun = True
    assert robot.closed == sorted(set(robot.closed))
    if robot.closed:
        assert robot.closed == list(range(robot.closed[0], robot.closed[-1] + 1))


# -- a durable reminder ----------------------------------------------------------------------------


def test_a_durable_reminder_reopened_days_later_closes_the_days_it_missed(
    tmp_path: Path,
) -> None:
    path = tmp_path / "robot.db"
    source = FakeTime(noon(1))
    clock = Clock(START, timezone="Europe/London", time_source=source)
    with GroceryReminder.open(path, storage=(), reasoner="product") as robot:
        household(robot)
        robot.observe([D("apple"), D("book")], "kitchen", day=clock.today())
        assert catch_up(robot, clock) == []
    source.t = noon(6)  # the robot was off for five days
    with GroceryReminder.open(path) as robot:
        reports = catch_up(robot, clock)
        assert [r.day for r in reports] == [2, 4]
        assert reports[0].missing == ("milk",)
        closed = [e.day for e in robot.history(kind="end_day")]
        assert closed == [1, 2, 3, 4, 5]
        assert catch_up(robot, clock) == []  # idempotent: nothing new recorded
        assert [e.day for e in robot.history(kind="end_day")] == closed
    with GroceryReminder.open(path) as robot:
        assert robot.last_closed_day == 5
        assert catch_up(robot, clock) == []
        assert robot.report is not None and robot.report.day == 4


def test_a_durable_reminder_sees_days_another_process_closed(tmp_path: Path) -> None:
    path = tmp_path / "robot.db"
    clock = Clock(START, timezone="Europe/London")
    with GroceryReminder.open(path, storage=(), reasoner="product") as first:
        household(first)
        first.observe([D("apple")], "kitchen", day=1)
        with GroceryReminder.open(path) as second:
            assert [r.day for r in catch_up(first, clock, noon(4))] == [2]
            assert catch_up(second, clock, noon(4)) == []  # applies first's days, closes none
            assert second.last_closed_day == 3
            assert [e.day for e in second.history(kind="end_day")] == [1, 2, 3]


def test_last_closed_day_follows_end_day_and_reset() -> None:
    robot = household(GroceryReminder(storage=(), reasoner="product"))
    assert robot.last_closed_day is None
    robot.observe([D("apple")], "kitchen", day=3)
    assert robot.last_closed_day is None
    robot.end_day(3)
    robot.end_day(7)
    assert robot.last_closed_day == 7
    with pytest.raises(ValidationError):
        robot.end_day(7)
    assert robot.last_closed_day == 7
    robot.reset()
    assert robot.last_closed_day is None
