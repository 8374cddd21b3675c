"""The robot runtime: the database's clock, the patrol schedule, the service, robots by name."""

from __future__ import annotations

from datetime import UTC, date, datetime, time, timedelta, timezone
from pathlib import Path
from typing import Any

import pytest
from hypothesis import given
from hypothesis import strategies as st
from tests.robot.test_fetch_adapter import (
    NOW,
    PATROLLED,
    STORAGE,
    TOUR,
    FakeCamera,
    FakeClock,
    FakeNavigator,
    FakePerceiver,
    dets,
)

from ctxmem.exceptions import StoreError, UnknownLabelError, ValidationError
from ctxmem.reasoning.patrol import ScheduledPatrol
from ctxmem.robot import (
    Clock,
    PatrolLoop,
    PatrolSchedule,
    PatrolService,
    RobotConnection,
    RoundRecord,
    available_robots,
    catch_up,
    connect_robot,
    database_clock,
    keep_clock,
    patrol_now,
    register_robot,
)
from ctxmem.robot.clock import parse_time_of_day
from ctxmem.runtime import GroceryReminder
from strategies import CLOCK_ZONES, clocks, day_change_times

START = date(2026, 3, 1)


def teach(r: GroceryReminder) -> GroceryReminder:
    for _ in range(5):
        for context, items in {**PATROLLED, **STORAGE}.items():
            r.teach(context, dets(items))
    r.learn_contexts()
    return r


# -- the clock a database keeps ----------------------------------------------------------------
@given(clocks())
def test_a_clock_written_as_a_dict_is_the_same_clock(clock: Clock) -> None:
    again = Clock.from_dict(clock.as_dict())
    assert again.as_dict() == clock.as_dict()
    for day in (1, 2, 400):
        assert again.bounds(day) == clock.bounds(day)


def test_a_fixed_offset_clock_is_written_by_its_offset() -> None:
    for offset, name in ((0, "UTC"), (5.5, "UTC+05:30"), (-3, "UTC-03:00")):
        clock = Clock(START, timezone=timezone(timedelta(hours=offset)))
        assert clock.as_dict()["timezone"] == name
        assert Clock.from_dict(clock.as_dict()).bounds(3) == clock.bounds(3)


@pytest.mark.parametrize(
    ("value", "match"),
    [
        ("2026-03-01", "mapping with 'start'"),
        ({"start": "2026-03-01", "timezone": "UTC"}, "mapping with 'start'"),
        ({"start": "1 March", "timezone": "UTC", "day_change": "04:00"}, "YYYY-MM-DD"),
        ({"start": "2026-03-01", "timezone": "Mars/Olympus", "day_change": "04:00"}, "Mars"),
        ({"start": "2026-03-01", "timezone": "UTC+5", "day_change": "04:00"}, "UTC"),
        ({"start": "2026-03-01", "timezone": "UTC", "day_change": "4h"}, "day_change"),
        ({"start": 20260301, "timezone": "UTC", "day_change": "04:00"}, "'start'"),
    ],
)
def test_a_malformed_clock_dict_is_refused(value: Any, match: str) -> None:
    with pytest.raises(ValidationError, match=match):
        Clock.from_dict(value)


@pytest.mark.parametrize("text", ["4:00", "04:00pm", "24:00", "12:60", "１２:00", "", "04:00:0"])
def test_a_malformed_time_of_day_is_refused(text: str) -> None:
    with pytest.raises(ValidationError, match="'--times' parameter of ctxmem run"):
        parse_time_of_day(text, "--times", "ctxmem run")


def test_a_database_keeps_a_setting_once(tmp_path: Path) -> None:
    db = tmp_path / "home.db"
    with GroceryReminder.open(db) as r:
        assert r.setting("clock") is None
        assert r.record_setting("clock", {"a": 1}) == {"a": 1}
        assert r.record_setting("clock", {"a": 1}) == {"a": 1}  # the same value: nothing
        with pytest.raises(StoreError, match="keeps clock=.*cannot become"):
            r.record_setting("clock", {"a": 2})
        with pytest.raises(ValidationError, match="'key'"):
            r.record_setting("no spaces", 1)
        with pytest.raises(ValidationError, match="JSON-serialisable"):
            r.record_setting("x", object())
        assert r.history() == ()  # settings are not events
    with GroceryReminder.open(db, read_only=True) as r:
        assert r.setting("clock") == {"a": 1}
        with pytest.raises(StoreError, match="read-only"):
            r.record_setting("other", 1)
    with GroceryReminder.open(db) as r:
        assert r.setting("other") is None


def test_the_database_clock_is_made_once_and_then_kept(tmp_path: Path) -> None:
    db = tmp_path / "home.db"
    moment = datetime(2026, 3, 4, 2, 30, tzinfo=UTC)  # before 04:00: still 3 March
    with GroceryReminder.open(db) as r:
        clock = database_clock(r, timezone="UTC", now=moment)
        assert clock.as_dict() == {"start": "2026-03-03", "timezone": "UTC", "day_change": "04:00"}
        assert r.setting("clock") is None  # nothing written until kept
        keep_clock(r, clock)
    with GroceryReminder.open(db) as r:
        assert database_clock(r).as_dict() == clock.as_dict()
        kept = database_clock(r, start=date(2026, 3, 3), timezone="UTC")
        assert kept.as_dict() == clock.as_dict()
        for kwargs, name in (
            ({"start": date(2026, 3, 1)}, "'start'"),
            ({"timezone": "Europe/Paris"}, "'timezone'"),
            ({"day_change": time(5)}, "'day_change'"),
        ):
            with pytest.raises(ValidationError, match=f"{name} parameter of the clock of"):
                database_clock(r, **kwargs)
        with pytest.raises(StoreError, match="cannot become"):
            keep_clock(r, Clock(START, timezone="UTC"))
    memory = GroceryReminder()
    keep_clock(memory, clock)  # an in-memory reminder keeps nothing
    made = database_clock(memory, start=START, timezone="UTC")
    assert made.as_dict() == Clock(START, timezone="UTC").as_dict()


# -- the schedule -----------------------------------------------------------------------------
def test_a_schedule_sorts_its_times_and_checks_them() -> None:
    s = PatrolSchedule(["18:00", time(9), "13:30:15"], visits=2)
    assert s.times == (time(9), time(13, 30, 15), time(18))
    for times, match in (
        ([], "at least one"),
        (["09:00", "09:00"], "each given once"),
        ("09:00", "sequence of times"),
        (["9am"], "HH:MM"),
        ([time(9, tzinfo=UTC)], "local times"),
        ([9], "local times"),
    ):
        with pytest.raises(ValidationError, match=match):
            PatrolSchedule(times)
    with pytest.raises(ValidationError, match="'visits'"):
        PatrolSchedule(["09:00"], visits=0)


def test_a_round_before_the_day_change_is_late_on_the_day_before() -> None:
    clock = Clock(START, timezone="Europe/London")
    rounds = PatrolSchedule(["02:00", "10:00"]).rounds(clock, 1)
    assert [r.isoformat() for r in rounds] == [
        "2026-03-01T10:00:00+00:00",
        "2026-03-02T02:00:00+00:00",
    ]


def test_a_round_in_the_hour_the_clocks_skip_stays_in_its_day() -> None:
    clock = Clock(date(2026, 3, 28), timezone="Europe/London", day_change=time(1, 30))
    # On 29 March the clocks jump from 01:00 to 02:00: 01:30 does not exist that night.
    begin, end = clock.bounds(2)
    (r,) = PatrolSchedule(["01:45"]).rounds(clock, 2)
    assert begin <= r < end


@given(
    clocks(),
    st.integers(1, 3000),
    st.lists(day_change_times(), min_size=1, max_size=6, unique=True),
)
def test_every_round_lies_in_its_day_in_order(clock: Clock, day: int, times: list[time]) -> None:
    rounds = PatrolSchedule(times).rounds(clock, day)
    begin, end = clock.bounds(day)
    assert len(rounds) == len(times)
    assert rounds == sorted(rounds)
    assert all(begin <= r < end for r in rounds)
    assert all(clock.day_of(r) == day for r in rounds)


# -- catching up and the service -------------------------------------------------------------------
def loop_and_clock(reminder: GroceryReminder, **kwargs: Any) -> tuple[PatrolLoop, FakeClock, Clock]:
    fake = FakeClock()
    nav = FakeNavigator(fake, ("dining_area",))
    loop = PatrolLoop(
        reminder,
        FakeCamera(fake, nav),
        nav,
        FakePerceiver(),
        ScheduledPatrol(TOUR),
        now=fake.now,
        sleep=fake.sleep,
        settle=0.5,
        **kwargs,
    )
    return loop, fake, Clock(START, timezone="UTC", time_source=fake.now)


def test_the_loop_closes_the_skipped_days_looking_into_storage_once() -> None:
    # The probabilistic reasoner keeps its beliefs over days without views, so every
    # day's report has items and looks into storage.
    r = teach(GroceryReminder(stcm_days=1, reasoner="probabilistic"))
    loop, fake, clock = loop_and_clock(r)
    loop.patrol_day(1)
    fake.t = datetime(2026, 3, 5, 9, tzinfo=UTC)  # the robot was off on days 2, 3 and 4
    records = loop.catch_up(clock)
    assert [x.day for x in records] == [1, 2, 3, 4]
    assert all(x.closed for x in records)
    assert [x.report is not None for x in records] == [True] * 4
    assert records[0].storage_seen == ["storage_space"]
    assert [x.storage_seen for x in records[1:]] == [[], [], []]  # looked once for all four
    assert all(x.report is not None and "cereal" in x.report.in_storage for x in records)
    assert r.last_closed_day == 4
    assert loop.catch_up(clock) == []

    # the same calls through catch_up() give the same reports
    ref = teach(GroceryReminder(stcm_days=1, reasoner="probabilistic"))
    for c in records[0].visited:
        ref.observe(dets(NOW[c]), c, 1)
    expected = catch_up(ref, clock, fake.t, look=lambda c: dets(NOW[c]))
    assert [(x.day, x.missing, x.in_storage) for x in expected] == [
        (x.day, x.report.missing, x.report.in_storage) for x in records if x.report is not None
    ]


def test_patrol_now_closes_the_days_then_patrols_today() -> None:
    r = teach(GroceryReminder())
    loop, fake, clock = loop_and_clock(r)
    closed, round_ = patrol_now(loop, clock, 2)
    assert closed == []
    assert (round_.day, round_.visits_planned, round_.visited) == (1, 2, TOUR[:2])
    fake.t = datetime(2026, 3, 3, 9, tzinfo=UTC)
    closed, round_ = patrol_now(loop, clock, 3)
    assert [x.day for x in closed] == [1, 2]
    assert closed[0].report is None  # the report comes every second day
    assert closed[1].report is not None and "milk" in closed[1].report.missing
    assert "cereal" in closed[1].report.in_storage  # looked into storage for the report
    assert round_.day == 3
    assert round_.visited == ["home_office", "kitchen"]  # the dining area is unreachable
    assert round_.failures == {"navigation_failed": 1}


class Stopper:
    """Sets the loop's stop event once the fake time passes ``until``."""

    def __init__(self, loop: PatrolLoop, fake: FakeClock, until: datetime) -> None:
        self.loop, self.fake, self.until = loop, fake, until
        self.waits: list[float] = []

    def __call__(self, seconds: float) -> None:
        self.waits.append(seconds)
        self.fake.sleep(seconds)
        if self.fake.t >= self.until:
            self.loop.stop.set()


def run_service(
    reminder: GroceryReminder, times: list[str], start: datetime, until: datetime
) -> tuple[list[Any], PatrolService]:
    loop, fake, clock = loop_and_clock(reminder)
    fake.t = start
    stopper = Stopper(loop, fake, until)
    loop.sleep = stopper
    seen: list[Any] = []
    service = PatrolService(loop, clock, PatrolSchedule(times), on_record=seen.append)
    service.run()
    return seen, service


def test_the_service_patrols_each_round_and_closes_each_day() -> None:
    r = teach(GroceryReminder())
    seen, service = run_service(
        r,
        ["09:00", "18:00"],
        datetime(2026, 3, 1, 8, tzinfo=UTC),
        datetime(2026, 3, 4, 12, tzinfo=UTC),
    )
    rounds = [x for x in seen if isinstance(x, RoundRecord)]
    days = [x for x in seen if not isinstance(x, RoundRecord)]
    assert [(x.day, x.at.hour) for x in rounds] == [
        (1, 9),
        (1, 18),
        (2, 9),
        (2, 18),
        (3, 9),
        (3, 18),
        (4, 9),
    ]
    assert [x.visited for x in rounds] == [
        ["home_office"],
        ["kitchen"],
        ["home_office"],
        ["kitchen"],
        ["home_office"],
        ["kitchen"],
        ["home_office"],
    ]  # a fixed tour restarts each day; one visit per round
    assert [x.day for x in days] == [1, 2, 3]  # each closed once its end passed
    assert [x.report is not None for x in days] == [False, True, False]
    assert days[1].report is not None and "milk" in days[1].report.missing
    assert r.last_closed_day == 3
    assert service.stop.is_set()
    # it never slept past a round or a day's end, nor longer than max_sleep
    assert all(0 <= w <= 60.0 for w in service.loop.sleep.waits)  # type: ignore[attr-defined]


def test_a_service_started_late_makes_up_only_todays_latest_round() -> None:
    r = teach(GroceryReminder())
    seen, _ = run_service(
        r,
        ["07:00", "09:00", "18:00"],
        datetime(2026, 3, 1, 9, 30, tzinfo=UTC),
        datetime(2026, 3, 1, 12, tzinfo=UTC),
    )
    assert [(x.day, x.at.hour) for x in seen] == [(1, 9)]


@pytest.mark.parametrize("viewed_after_the_round", [True, False])
def test_a_restarted_service_does_not_patrol_a_round_twice(
    tmp_path: Path, viewed_after_the_round: bool
) -> None:
    # The log's events carry the real time they were written, so this test works in real
    # time: a view recorded now, then a service "restarted" a minute later.
    t0 = datetime.now(UTC).replace(microsecond=0)
    day_change = (t0 + timedelta(hours=12)).time().replace(second=0)  # far from now
    with GroceryReminder.open(tmp_path / "home.db") as r:
        teach(r)
        loop, fake, _ = loop_and_clock(r)
        clock = Clock(t0, timezone="UTC", day_change=day_change, time_source=fake.now)
        r.observe(dets(NOW["kitchen"]), "kitchen", clock.day_of(t0))
        fake.t = t0 + timedelta(minutes=2)
        loop.sleep = Stopper(loop, fake, fake.t + timedelta(minutes=1))
        due = t0 - timedelta(minutes=1) if viewed_after_the_round else t0 + timedelta(minutes=1)
        seen: list[Any] = []
        PatrolService(loop, clock, PatrolSchedule([due.time()]), on_record=seen.append).run()
    rounds = [x for x in seen if isinstance(x, RoundRecord)]
    assert len(rounds) == (0 if viewed_after_the_round else 1)


def test_the_service_checks_its_arguments() -> None:
    r = teach(GroceryReminder())
    loop, _, clock = loop_and_clock(r)
    schedule = PatrolSchedule(["09:00"])
    for args, match in (
        ((object(), clock, schedule), "'loop'"),
        ((loop, object(), schedule), "'clock'"),
        ((loop, clock, ["09:00"]), "'schedule'"),
    ):
        with pytest.raises(ValidationError, match=match):
            PatrolService(*args)  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="'max_sleep'"):
        PatrolService(loop, clock, schedule, max_sleep=0)
    with pytest.raises(ValidationError, match="'on_record'"):
        PatrolService(loop, clock, schedule, on_record=3)  # type: ignore[arg-type]


# -- robots by name ---------------------------------------------------------------------
def test_robots_are_made_by_their_registered_name() -> None:
    assert "ros1" in available_robots()
    fake = FakeClock()
    nav = FakeNavigator(fake)
    made: list[Any] = []

    def factory(poses: Any, **options: Any) -> RobotConnection:
        made.append((poses, options))
        return RobotConnection(FakeCamera(fake, nav), nav, fake.now)

    register_robot("test-fake", factory, replace=True)
    robot = connect_robot("test-fake", None, camera_topic="/c")
    assert made == [(None, {"camera_topic": "/c"})]
    assert robot.navigator is nav
    with pytest.raises(ValidationError, match="not registered yet"):
        register_robot("test-fake", factory)
    with pytest.raises(ValidationError, match="'factory'"):
        register_robot("other", 3)  # type: ignore[arg-type]
    with pytest.raises(UnknownLabelError, match="'ros1'"):
        connect_robot("ros3")


def test_the_zones_of_the_strategies_are_all_known() -> None:
    for zone in CLOCK_ZONES:
        Clock(START, timezone=zone).as_dict()
