"""The patrol loop on a robot, with fake cameras, navigators and perceivers."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import threading
from collections.abc import Sequence
from datetime import UTC, datetime, timedelta
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ctxmem.encoding import Detection
from ctxmem.exceptions import ShapeError, UnknownContextError, ValidationError
from ctxmem.reasoning.patrol import ScheduledPatrol
from ctxmem.robot import (
    FAILURE_KINDS,
    Camera,
    DayRecord,
    Frame,
    ManualControl,
    Navigator,
    PatrolLoop,
    Pose,
    as_perceiver,
    install_stop_handlers,
    load_poses,
    merge_views,
    teach_context,
)
from ctxmem.runtime import GroceryReminder

PATROLLED = {
    "home_office": ["book", "mouse", "keyboard", "stapler"],
    "kitchen": ["milk", "apple", "banana", "cereal", "orange", "honey"],
    "dining_area": ["plate"],
}
STORAGE = {"storage_space": ["cereal", "stapler", "honey"]}
#: The household during patrol: milk, cereal and honey are gone from the kitchen.
NOW = {
    **PATROLLED,
    "kitchen": ["apple", "banana", "orange"],
    **STORAGE,
}
TOUR = ["home_office", "kitchen", "dining_area"]
IMAGE = np.zeros((4, 6, 3), dtype=np.uint8)


def dets(names: Sequence[str]) -> list[Detection]:
    return [Detection(n, 0.9) for n in names]


class FakeClock:
    def __init__(self) -> None:
        self.t = datetime(2026, 3, 1, 9, 0, tzinfo=UTC)

    def now(self) -> datetime:
        return self.t

    def sleep(self, seconds: float) -> None:
        self.t += timedelta(seconds=seconds)


class FakeNavigator:
    """Drives in 5 s of fake time; never reaches ``unreachable``; times out on ``slow``."""

    def __init__(
        self, clock: FakeClock, unreachable: Sequence[str] = (), slow: Sequence[str] = ()
    ) -> None:
        self.clock = clock
        self.unreachable = set(unreachable)
        self.slow = set(slow)
        self.at: str | None = None
        self.calls: list[str] = []
        self.stop_after: tuple[int, threading.Event] | None = None

    def go_to(self, context: str) -> bool:
        self.calls.append(context)
        if self.stop_after is not None and len(self.calls) == self.stop_after[0]:
            self.stop_after[1].set()
        self.at = None  # on the way
        self.clock.sleep(5.0)
        if context in self.slow:
            raise TimeoutError(context)
        if context in self.unreachable:
            return False
        self.at = context
        return True


class FakeCamera:
    """Frames of where the navigator is; ``script`` maps a call number to 'none' or 'moving'."""

    def __init__(self, clock: FakeClock, nav: FakeNavigator, script: dict[int, str] | None = None):
        self.clock = clock
        self.nav = nav
        self.script = script or {}
        self.calls = 0
        self.injected: dict[str, int] = {}

    def frame(self, timeout: float) -> Frame | None:
        kind = self.script.get(self.calls, "ok")
        self.calls += 1
        if kind != "ok":
            self.injected[kind] = self.injected.get(kind, 0) + 1
        if kind == "none":
            return None
        if kind == "moving":  # a frame from the ride, delivered late
            return Frame(IMAGE, self.clock.now() - timedelta(seconds=2), "ride")
        self.clock.sleep(0.1)
        return Frame(IMAGE, self.clock.now(), self.nav.at)


class FakePerceiver:
    """The scene of the frame's context; raises on the call numbers in ``raise_on``."""

    def __init__(self, raise_on: Sequence[int] = ()) -> None:
        self.raise_on = set(raise_on)
        self.calls = 0
        self.raised = 0
        self.seen: list[str] = []

    def __call__(self, frame: Frame) -> list[Detection]:
        n = self.calls
        self.calls += 1
        if n in self.raise_on:
            self.raised += 1
            raise RuntimeError("detector crashed")
        assert frame.data != "ride", "a frame from the ride was perceived"
        self.seen.append(frame.data)
        return dets(NOW[frame.data])


def taught(**kwargs: Any) -> GroceryReminder:
    """A taught household; the paper's product rule unless ``reasoner`` is given (these
    tests pin what the loop hands it, view by view)."""
    kwargs.setdefault("reasoner", "product")
    kwargs.setdefault("check_within", 0)  # every reported item to buy, as the paper has it
    r = GroceryReminder(**kwargs)
    for _ in range(5):
        for context, items in {**PATROLLED, **STORAGE}.items():
            r.teach(context, dets(items))
    r.learn_contexts()
    return r


def make_loop(
    reminder: GroceryReminder,
    *,
    unreachable: Sequence[str] = ("dining_area",),
    slow: Sequence[str] = (),
    script: dict[int, str] | None = None,
    raise_on: Sequence[int] = (),
    **kwargs: Any,
) -> tuple[PatrolLoop, FakeNavigator, FakeCamera, FakePerceiver]:
    clock = FakeClock()
    nav = FakeNavigator(clock, unreachable, slow)
    cam = FakeCamera(clock, nav, script)
    perceiver = FakePerceiver(raise_on)
    kwargs.setdefault("sleep", clock.sleep)
    loop = PatrolLoop(
        reminder,
        cam,
        nav,
        perceiver,
        ScheduledPatrol(TOUR),
        visits_per_day=3,
        now=clock.now,
        **kwargs,
    )
    return loop, nav, cam, perceiver


def reference(records: Sequence[DayRecord]) -> list[Any]:
    """What a reminder reports given exactly the views the loop managed to take."""
    r = taught()
    out = []
    for rec in records:
        for c in rec.visited:
            r.observe(dets(NOW[c]), c, rec.day)
        seen = set(rec.storage_seen)

        def look(c: str, seen: set[str] = seen) -> list[Detection]:
            return dets(NOW[c]) if c in seen else []

        rep = r.end_day(rec.day, look=look)
        out.append(None if rep is None else (rep.missing, rep.in_storage))
    return out


def reports(records: Sequence[DayRecord]) -> list[Any]:
    return [None if r.report is None else (r.report.missing, r.report.in_storage) for r in records]


# -- two patrol days with failures -----------------------------------------------------------
def test_two_days_with_an_unreachable_context_reach_a_report() -> None:
    loop, nav, _, _ = make_loop(taught())
    records = loop.run([1, 2])
    assert [r.day for r in records] == [1, 2] and all(r.closed for r in records)
    assert nav.calls == TOUR + TOUR + ["storage_space"]  # storage only for a report
    for r in records:
        assert r.visits_planned == 3 and r.visits_done == 2
        assert r.visited == ["home_office", "kitchen"]
        assert r.failures == {"navigation_failed": 1}
    assert records[0].report is None
    assert records[1].report is not None
    # the paper's product rule reads the never-reached dining area as gone (see below)
    assert records[1].report.missing == ("milk", "plate")
    assert set(records[1].report.in_storage) == {"cereal", "honey"}
    assert records[1].storage_seen == ["storage_space"]
    assert reports(records) == reference(records)
    assert loop.records == records


def test_camera_none_moving_frames_and_perception_errors_are_counted_and_skipped() -> None:
    script = {0: "moving", 1: "none", 5: "none", 6: "none", 9: "moving"}
    loop, _, cam, perceiver = make_loop(
        taught(), slow=("home_office",), script=script, raise_on=(2, 3), frames=2
    )
    records = loop.run([1, 2])
    failures: dict[str, int] = {}
    for r in records:
        assert set(r.failures) <= set(FAILURE_KINDS)
        for k, v in r.failures.items():
            failures[k] = failures.get(k, 0) + v
    assert failures == {
        "navigation_timeout": 2,
        "navigation_failed": 2,
        "no_frame": cam.injected["none"],
        "moving_frame": cam.injected["moving"],
        "perception_error": perceiver.raised,
    }
    assert perceiver.raised == 2
    assert sum(r.frames for r in records) == len(perceiver.seen)
    assert set(perceiver.seen) <= {"kitchen", "storage_space"}
    assert reports(records) == reference(records)
    assert records[1].report is not None and "milk" in records[1].report.missing


def test_an_unreachable_context_is_not_reported_gone_by_the_probabilistic_reasoner() -> None:
    loop, _, _, _ = make_loop(taught(reasoner="probabilistic"))
    records = loop.run([1, 2])
    assert records[1].report is not None and records[1].report.missing == ("milk",)


def test_a_context_never_seen_is_no_evidence_of_absence() -> None:
    r = taught()
    loop, _, _, _ = make_loop(r, unreachable=("kitchen", "dining_area", "storage_space"))
    records = loop.run([1])
    assert {o.context for o in r.stcm.observations} == {"home_office"}
    records += loop.run([2])
    assert all(rec.visited == ["home_office"] for rec in records)
    rep = records[1].report
    assert rep is not None and rep.in_storage == ()  # unseen storage shows no spares
    assert records[1].failures == {"navigation_failed": 3}
    assert reports(records) == reference(records)


def test_frames_before_the_camera_settled_are_never_attributed() -> None:
    r = taught()
    loop, _, cam, perceiver = make_loop(r, sleep=lambda s: None, settle=1.0, frames=1)
    rec = loop.patrol_day(1)
    assert perceiver.calls == 0 and len(r.stcm) == 0
    assert rec.visits_done == 0
    assert rec.failures == {"navigation_failed": 1, "moving_frame": 2 * 2}
    assert cam.calls == 4


def test_a_repeated_frame_is_stale() -> None:
    clock = FakeClock()
    nav = FakeNavigator(clock)

    class Frozen:
        def frame(self, timeout: float) -> Frame | None:
            return Frame(IMAGE, clock.now() + timedelta(seconds=10), nav.at)

    r = taught()
    loop = PatrolLoop(
        r, Frozen(), nav, FakePerceiver(), ScheduledPatrol(["kitchen"]), visits_per_day=1,
        frames=3, sleep=clock.sleep, now=clock.now, frame_tries=4,
    )  # fmt: skip
    rec = loop.patrol_day(1)
    assert rec.visits_done == 1 and rec.frames == 1
    assert rec.failures == {"stale_frame": 3}


def test_several_frames_of_a_visit_are_one_view() -> None:
    r = taught()
    loop, _, _, perceiver = make_loop(r, unreachable=(), frames=3)
    loop.patrol_day(1)
    assert perceiver.calls == 9
    assert len(r.stcm.observations) == 3


def test_stop_request_ends_the_day_without_closing_it() -> None:
    r = taught()
    stop = threading.Event()
    loop, nav, _, _ = make_loop(r, stop=stop)
    nav.stop_after = (2, stop)
    records = loop.run([1, 2, 3])
    assert len(records) == 1 and records[0].stopped and not records[0].closed
    assert nav.calls == ["home_office", "kitchen"]
    assert records[0].visited == ["home_office"]  # the frame is not taken once stopped
    assert r.report is None
    assert loop.run([4]) == []


def test_default_sleep_wakes_on_stop() -> None:
    stop = threading.Event()
    stop.set()
    clock = FakeClock()
    loop = PatrolLoop(taught(), FakeCamera(clock, FakeNavigator(clock), {}), FakeNavigator(clock),
                      FakePerceiver(), settle=3600.0, stop=stop)  # fmt: skip
    assert loop.sleep(3600.0) is True  # returns at once: the stop is set


# -- teaching ---------------------------------------------------------------------------------
def test_teach_context_records_frames_under_the_label() -> None:
    clock = FakeClock()
    nav = FakeNavigator(clock)
    nav.go_to("kitchen")
    r = GroceryReminder()
    cam = FakeCamera(clock, nav, {1: "none"})
    p = FakePerceiver(raise_on=(2,))
    assert teach_context(r, cam, p, "pantry", 3) == 3
    assert cam.calls == 5 and p.calls == 4
    assert r.contexts == ("pantry",)


def test_teach_context_returns_fewer_views_when_frames_keep_failing() -> None:
    clock = FakeClock()
    nav = FakeNavigator(clock)
    r = GroceryReminder()
    assert teach_context(r, FakeCamera(clock, nav), FakePerceiver(), "kitchen", 2) == 0


def test_teach_context_bad_input_teaches_nothing() -> None:
    clock = FakeClock()
    cam = FakeCamera(clock, FakeNavigator(clock))
    r = GroceryReminder()
    with pytest.raises(ValidationError, match="'views' parameter of teach_context"):
        teach_context(r, cam, FakePerceiver(), "kitchen", 0)
    with pytest.raises(ValidationError, match="'context' parameter of teach_context"):
        teach_context(r, cam, FakePerceiver(), " ", 2)
    with pytest.raises(ValidationError, match="'camera' parameter"):
        teach_context(r, object(), FakePerceiver(), "kitchen", 2)  # type: ignore[arg-type]
    assert cam.calls == 0 and r.contexts == ()


# -- protocols and perceivers -----------------------------------------------------------------
def test_protocols_are_checkable() -> None:
    clock = FakeClock()
    nav = FakeNavigator(clock)
    assert isinstance(FakeCamera(clock, nav), Camera)
    assert isinstance(nav, Navigator) and not isinstance(nav, ManualControl)


def test_a_pipeline_perceives_the_frame_image() -> None:
    class Pipeline:
        def detect(self, image: np.ndarray) -> list[Detection]:
            return [Detection("mug", float(image.shape[1]) / 10)]

    frame = Frame(IMAGE, datetime(2026, 1, 1, tzinfo=UTC))
    assert as_perceiver(Pipeline())(frame) == [Detection("mug", 0.6)]
    with pytest.raises(ValidationError, match="'perceiver' parameter of as_perceiver"):
        as_perceiver(3)


def test_head_is_pointed_and_its_failure_counted() -> None:
    clock = FakeClock()

    class Head(FakeNavigator):
        def point_head(self, target: str) -> bool:
            self.calls.append("head:" + target)
            return target != "kitchen"

    nav = Head(clock)
    loop = PatrolLoop(taught(), FakeCamera(clock, nav), nav, FakePerceiver(), ScheduledPatrol(TOUR),
                      sleep=clock.sleep, now=clock.now)  # fmt: skip
    rec = loop.patrol_day(1)
    assert "head:kitchen" in nav.calls and rec.visits_done == 3
    assert rec.failures == {"head_failed": 1}


def test_a_perceiver_returning_garbage_is_a_perception_error() -> None:
    clock = FakeClock()
    nav = FakeNavigator(clock)
    r = taught()
    loop = PatrolLoop(r, FakeCamera(clock, nav), nav, lambda f: "milk", ScheduledPatrol(TOUR),
                      sleep=clock.sleep, now=clock.now)  # fmt: skip
    rec = loop.patrol_day(1)
    assert rec.failures == {"perception_error": 6} and len(r.stcm) == 0


# -- bad input --------------------------------------------------------------------------------
def test_frame_is_validated() -> None:
    t = datetime(2026, 1, 1, tzinfo=UTC)
    with pytest.raises(ShapeError, match="'image' parameter of Frame"):
        Frame(np.zeros((4, 4), np.uint8), t)
    with pytest.raises(ShapeError, match="uint8"):
        Frame(np.zeros((4, 4, 3), np.float32), t)
    with pytest.raises(ShapeError):
        Frame(np.zeros((0, 4, 3), np.uint8), t)
    with pytest.raises(ValidationError, match="timezone-aware"):
        Frame(IMAGE, datetime(2026, 1, 1))
    with pytest.raises(ValidationError, match="timezone-aware"):
        Frame(IMAGE, "2026-01-01")  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"frames": 0}, "'frames' parameter of PatrolLoop"),
        ({"visits_per_day": -1}, "'visits_per_day' parameter of PatrolLoop"),
        ({"settle": float("nan")}, "'settle' parameter of PatrolLoop"),
        ({"frames": 3, "frame_tries": 2}, "'frame_tries' parameter of PatrolLoop"),
        ({"rng": "seed"}, "'rng' parameter of PatrolLoop"),
        ({"stop": True}, "'stop' parameter of PatrolLoop"),
        ({"patrol": "nope"}, "'patrol' parameter of make_patrol"),
        ({"storage_camera": 3}, "'storage_camera' parameter of PatrolLoop"),
    ],
)
def test_patrol_loop_bad_arguments(kwargs: dict[str, Any], match: str) -> None:
    clock = FakeClock()
    nav = FakeNavigator(clock)
    with pytest.raises(ValidationError, match=match):
        PatrolLoop(taught(), FakeCamera(clock, nav), nav, FakePerceiver(), **kwargs)


def test_patrol_loop_needs_a_camera_and_a_navigator() -> None:
    clock = FakeClock()
    nav = FakeNavigator(clock)
    with pytest.raises(ValidationError, match="'camera' parameter of PatrolLoop"):
        PatrolLoop(taught(), nav, nav, FakePerceiver())  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="'navigator' parameter of PatrolLoop"):
        PatrolLoop(taught(), FakeCamera(clock, nav), object(), FakePerceiver())  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="'reminder' parameter of PatrolLoop"):
        PatrolLoop(None, FakeCamera(clock, nav), nav, FakePerceiver())  # type: ignore[arg-type]


def test_scheduled_patrol_refuses_unknown_contexts() -> None:
    with pytest.raises(ValidationError, match="'schedule' parameter of ScheduledPatrol"):
        ScheduledPatrol([])
    with pytest.raises(ValidationError, match="'schedule' parameter of ScheduledPatrol"):
        ScheduledPatrol("kitchen")
    p = ScheduledPatrol(["kitchen", "attic"])
    with pytest.raises(UnknownContextError, match="'attic'"):
        p.next_context(taught(), 1, 1, np.random.default_rng(0))


def test_scheduled_patrol_starts_the_tour_again_each_day() -> None:
    p = ScheduledPatrol(["kitchen", "home_office"])
    r, g = taught(), np.random.default_rng(0)
    day1 = [p.next_context(r, 1, 3 - i, g) for i in range(3)]
    day2 = [p.next_context(r, 2, 1, g)]
    assert day1 == ["kitchen", "home_office", "kitchen"] and day2 == ["kitchen"]


# -- poses ------------------------------------------------------------------------------------
def write(tmp_path: Path, doc: object, name: str = "poses.json") -> Path:
    p = tmp_path / name
    p.write_text(doc if isinstance(doc, str) else json.dumps(doc), encoding="utf-8")
    return p


def test_load_poses(tmp_path: Path) -> None:
    p = write(tmp_path, {"kitchen": {"x": 1, "y": -0.5, "yaw": 3.1}, "pantry": {"x": 0, "y": 0,
              "yaw": 0, "frame": "odom"}})  # fmt: skip
    assert load_poses(p) == {"kitchen": Pose(1.0, -0.5, 3.1), "pantry": Pose(0.0, 0.0, 0.0, "odom")}
    assert load_poses(p, ["kitchen", "pantry"])["kitchen"].frame == "map"


@pytest.mark.parametrize(
    ("doc", "match"),
    [
        ({"kitchen": {"x": 1, "y": 2, "yaw": "north"}}, r"'kitchen\.yaw'.*'north'"),
        ({"kitchen": {"x": 1, "y": 2}}, r"'kitchen\.yaw'.*None"),
        ({"kitchen": {"x": True, "y": 2, "yaw": 0}}, r"'kitchen\.x'.*True"),
        ({"kitchen": {"x": 1, "y": 2, "yaw": 0, "z": 1}}, r"'kitchen\.z'"),
        ({"kitchen": {"x": 1, "y": 2, "yaw": 0, "frame": ""}}, r"'kitchen\.frame'"),
        ({"kitchen": [1, 2, 0]}, r"'kitchen'.*\[1, 2, 0\]"),
        ([1, 2], "'poses'"),
        ({}, "'poses'"),
        ("{not json", "not valid JSON.*line 1"),
    ],
)
def test_malformed_poses_name_the_file_key_and_value(
    tmp_path: Path, doc: object, match: str
) -> None:
    p = write(tmp_path, doc)
    with pytest.raises(ValidationError, match=match) as e:
        load_poses(p)
    assert str(p) in str(e.value)


def test_poses_of_unknown_or_missing_contexts(tmp_path: Path) -> None:
    p = write(
        tmp_path, {"kitchen": {"x": 1, "y": 2, "yaw": 0}, "attic": {"x": 0, "y": 0, "yaw": 0}}
    )
    with pytest.raises(UnknownContextError, match=r"'attic'.*poses\.json.*'kitchen'"):
        load_poses(p, ["kitchen"])
    with pytest.raises(UnknownContextError, match="none for 'pantry'"):
        load_poses(p, ["kitchen", "attic", "pantry"])
    with pytest.raises(ValidationError, match="readable poses file"):
        load_poses(tmp_path / "absent.json")


@given(
    st.dictionaries(
        st.text(min_size=1).filter(str.strip),
        st.tuples(*[st.floats(allow_nan=False, allow_infinity=False)] * 3),
        min_size=1,
        max_size=5,
    )
)
def test_poses_round_trip(poses: dict[str, tuple[float, float, float]]) -> None:
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        doc = {k: {"x": x, "y": y, "yaw": yaw} for k, (x, y, yaw) in poses.items()}
        got = load_poses(write(Path(d), doc))
    assert got == {k: Pose(*v) for k, v in poses.items()}


# -- merging frames ---------------------------------------------------------------------------
detection = st.builds(
    Detection, st.sampled_from(["milk", "egg", "jam"]), st.floats(0.0, 1.0)
)  # fmt: skip


@given(st.lists(detection, max_size=6))
def test_one_frame_is_its_own_view(frame: list[Detection]) -> None:
    assert merge_views([frame]) == frame


@given(st.lists(st.lists(detection, max_size=5), min_size=2, max_size=4))
def test_merged_view_keeps_each_label_at_its_best(frames: list[list[Detection]]) -> None:
    merged = merge_views(frames)
    labels = {d.label for f in frames for d in f}
    assert {d.label for d in merged} == labels
    for label in labels:
        best = max(d.confidence for f in frames for d in f if d.label == label)
        assert max(d.confidence for d in merged if d.label == label) == best
    assert all(any(d in f for f in frames) for d in merged)


# -- signals ----------------------------------------------------------------------------------
def test_install_stop_handlers_sets_the_event_and_restores() -> None:
    stop = threading.Event()
    before = signal.getsignal(signal.SIGUSR1)
    restore = install_stop_handlers(stop, [signal.SIGUSR1])
    os.kill(os.getpid(), signal.SIGUSR1)
    assert stop.wait(5)
    restore()
    assert signal.getsignal(signal.SIGUSR1) == before
    with pytest.raises(ValidationError, match="'stop' parameter of install_stop_handlers"):
        install_stop_handlers(None)  # type: ignore[arg-type]


def test_a_signal_inside_the_loop_s_sleep_does_not_hang() -> None:
    # The loop sleeps in stop.wait(), which holds the event's lock at moments; a signal
    # landing then runs the handler in the thread holding it. Here a thread holds the lock
    # and runs the handler as the signal would: it must return, and the event be set.
    stop = threading.Event()
    restore = install_stop_handlers(stop, [signal.SIGUSR1])
    try:
        handler = signal.getsignal(signal.SIGUSR1)
        assert callable(handler)

        def signalled_while_waiting() -> None:
            with stop._cond:  # type: ignore[attr-defined]  # as inside Event.wait
                handler(signal.SIGUSR1, None)

        t = threading.Thread(target=signalled_while_waiting, daemon=True)
        t.start()
        t.join(5)
        assert not t.is_alive(), "the signal handler blocked on the event's lock"
        assert stop.wait(5)
    finally:
        restore()


def test_install_stop_handlers_off_the_main_thread_is_refused() -> None:
    errors: list[BaseException] = []

    def run() -> None:
        try:
            install_stop_handlers(threading.Event())
        except ValidationError as e:
            errors.append(e)

    t = threading.Thread(target=run)
    t.start()
    t.join()
    assert len(errors) == 1 and "main thread" in str(errors[0])


CHILD = textwrap.dedent(
    """
    import sys, time
    from datetime import UTC, datetime
    import numpy as np
    from ctxmem.encoding import Detection
    from ctxmem.runtime import GroceryReminder
    from ctxmem.robot import Frame, PatrolLoop, install_stop_handlers
    import threading

    class Nav:
        at = None
        def go_to(self, context):
            self.at = context
            return True

    nav = Nav()

    class Cam:
        def frame(self, timeout):
            time.sleep(0.002)
            return Frame(np.zeros((2, 2, 3), np.uint8), datetime.now(UTC), nav.at)

    scene = {"kitchen": ["milk", "jam"], "office": ["pen"], "storage_space": ["jam"]}
    r = GroceryReminder.open(sys.argv[1])
    for c, items in scene.items():
        for _ in range(3):
            r.teach(c, [Detection(i) for i in items])
    r.learn_contexts()
    stop = threading.Event()
    install_stop_handlers(stop)
    loop = PatrolLoop(r, Cam(), nav, lambda f: [Detection(i) for i in scene[f.data]],
                      visits_per_day=2, settle=0.005, stop=stop, rng=0)
    for day in range(1, 10**6):
        rec = loop.run_day(day)
        if rec.closed:
            print(day, flush=True)
        if stop.is_set():
            break
    r.close()
    print("stopped", flush=True)
    """
)


def test_sigterm_ends_the_loop_with_exit_zero_and_state_committed(tmp_path: Path) -> None:
    db = tmp_path / "robot.db"
    script = tmp_path / "child.py"
    script.write_text(CHILD, encoding="utf-8")
    proc = subprocess.Popen(
        [sys.executable, str(script), str(db)], stdout=subprocess.PIPE, text=True
    )
    try:
        assert proc.stdout is not None
        days = [int(proc.stdout.readline()) for _ in range(3)]
        proc.send_signal(signal.SIGTERM)
        rest = proc.communicate(timeout=60)[0].split()
        assert proc.returncode == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert rest[-1] == "stopped"
    closed = days + [int(x) for x in rest[:-1]]
    assert closed == list(range(1, len(closed) + 1))
    with GroceryReminder.open(db) as r:
        ended = [e.day for e in r.history() if e.kind == "end_day"]
        assert ended == closed


@pytest.mark.parametrize(
    "bad", [[Detection("milk", 1.5)], [Detection(" ", 0.5)], [Detection("milk", float("nan"))]]
)
def test_detections_the_reminder_would_refuse_are_a_perception_error(
    bad: list[Detection],
) -> None:
    clock = FakeClock()
    nav = FakeNavigator(clock)
    r = taught()
    loop = PatrolLoop(r, FakeCamera(clock, nav), nav, lambda f: bad, ScheduledPatrol(["kitchen"]),
                      visits_per_day=1, sleep=clock.sleep, now=clock.now)  # fmt: skip
    rec = loop.patrol_day(1)
    assert rec.failures == {"perception_error": 2} and len(r.stcm) == 0


def test_an_end_day_that_raised_records_nothing() -> None:
    loop, _, _, _ = make_loop(taught(), unreachable=())
    loop.run([1, 2])
    before = [dict(vars(r)) for r in loop.records]
    with pytest.raises(ValidationError, match="'day' parameter of GroceryReminder.end_day"):
        loop.end_day(2)
    assert [dict(vars(r)) for r in loop.records] == before and loop.open_day is None
    loop.patrol_day(3)
    with pytest.raises(ValidationError, match="'day' parameter of GroceryReminder.end_day"):
        loop.end_day(1)
    assert loop.open_day is not None and loop.open_day.day == 3
    assert loop.end_day(3).closed and len(loop.records) == 3


def test_yaml_poses_with_pyyaml_and_a_clear_error_without(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    pytest.importorskip("yaml")
    from ctxmem.exceptions import MissingDependencyError

    p = write(tmp_path, "kitchen: {x: 1.0, y: 2, yaw: -1.5}\n", "poses.yaml")
    assert load_poses(p) == {"kitchen": Pose(1.0, 2.0, -1.5)}
    bad = write(tmp_path, "kitchen: [1, 2\n", "bad.yml")
    with pytest.raises(ValidationError, match="bad.yml.*not valid YAML"):
        load_poses(bad)
    monkeypatch.setitem(sys.modules, "yaml", None)
    with pytest.raises(MissingDependencyError, match="poses.yaml.*PyYAML"):
        load_poses(p)


def test_the_adapter_imports_no_middleware() -> None:
    code = (
        "import sys, ctxmem.robot, ctxmem.robot.fetch_adapter, ctxmem.sim.robot;"
        "bad = [m for m in sys.modules if m.split('.')[0] in "
        "('rospy', 'roslib', 'rclpy', 'actionlib', 'sensor_msgs', 'cv_bridge')];"
        "assert not bad, bad"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)


def test_look_returns_a_view_without_observing() -> None:
    r = taught()
    loop, nav, _, _ = make_loop(r, frames=2)
    assert loop.look("kitchen") == dets(NOW["kitchen"])
    assert loop.look("dining_area") is None and nav.calls == ["kitchen", "dining_area"]
    assert len(r.stcm) == 0 and loop.records == []
    with pytest.raises(ValidationError, match="'context' parameter of PatrolLoop.look"):
        loop.look("")


@settings(max_examples=40, deadline=None)
@given(
    script=st.dictionaries(st.integers(0, 40), st.sampled_from(["none", "moving"]), max_size=15),
    raise_on=st.sets(st.integers(0, 30), max_size=8),
    unreachable=st.sets(st.sampled_from([*TOUR, "storage_space"])),
    frames=st.integers(1, 3),
)
def test_any_mix_of_failures_is_counted_and_the_report_uses_only_what_was_seen(
    script: dict[int, str], raise_on: set[int], unreachable: set[str], frames: int
) -> None:
    loop, nav, cam, perceiver = make_loop(
        taught(), unreachable=sorted(unreachable), script=script, raise_on=sorted(raise_on),
        frames=frames,
    )  # fmt: skip
    records = loop.run([1, 2])
    assert all(r.closed for r in records)
    total: dict[str, int] = {}
    for r in records:
        for k, v in r.failures.items():
            total[k] = total.get(k, 0) + v
    expected = {
        "navigation_failed": sum(c in unreachable for c in nav.calls),
        "no_frame": cam.injected.get("none", 0),
        "moving_frame": cam.injected.get("moving", 0),
        "perception_error": perceiver.raised,
    }
    assert total == {k: v for k, v in expected.items() if v}
    assert sum(r.frames for r in records) == len(perceiver.seen)
    assert reports(records) == reference(records)


def test_frames_compare_by_identity() -> None:
    t = datetime(2026, 1, 1, tzinfo=UTC)
    a, b = Frame(IMAGE, t), Frame(IMAGE, t)
    assert a == a and a != b and len({a, b}) == 2
