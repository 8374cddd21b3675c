"""The GUI's backend without HTTP: the events, the demo built from the simulator, a robot."""

from __future__ import annotations

import threading
from collections.abc import Iterator
from datetime import UTC, datetime, timedelta
from pathlib import Path

import numpy as np
import pytest
from tests.gui._support import NEEDS_GUI, perceive, taught_database

pytest.importorskip("PIL", reason=NEEDS_GUI)

from ctxmem.encoding import Detection as D
from ctxmem.exceptions import RobotError, ShapeError, UnknownContextError, ValidationError
from ctxmem.gui.backend import BusyError, DatabaseBackend, DemoBackend, EventBus
from ctxmem.gui.render import VIEW_SIZE, draw_detections, encode_jpeg, render_view
from ctxmem.robot.fetch_adapter import Frame
from ctxmem.robot.runtime import RobotConnection
from ctxmem.runtime import GroceryReminder


# -- the event bus ---------------------------------------------------------------------------
def test_every_subscriber_gets_every_event_in_order() -> None:
    bus = EventBus()
    a, b = bus.subscribe(), bus.subscribe()
    for i in range(3):
        bus.publish("view", {"i": i})
    for sub in (a, b):
        got = [sub.get(1.0) for _ in range(3)]
        assert [(e.seq, e.name, e.data) for e in got if e] == [
            (1, "view", {"i": 0}),
            (2, "view", {"i": 1}),
            (3, "view", {"i": 2}),
        ]
        assert sub.get(0.01) is None and not sub.closed
    assert bus.seq == 3


def test_closing_the_bus_ends_every_subscription() -> None:
    bus = EventBus()
    sub = bus.subscribe()
    bus.close()
    assert sub.get(1.0) is None and sub.closed
    late = bus.subscribe()
    assert late.get(1.0) is None and late.closed


def test_a_reader_that_falls_behind_is_told_and_still_ends() -> None:
    bus = EventBus(queue_size=2)
    sub = bus.subscribe()
    for i in range(5):
        bus.publish("view", {"i": i})
    assert sub.overflowed
    bus.close()
    assert sub.get(1.0) is None and sub.closed


def test_an_unsubscribed_reader_gets_nothing() -> None:
    bus = EventBus()
    sub = bus.subscribe()
    sub.close()
    bus.publish("view")
    assert sub.get(0.01) is None


# -- the demo --------------------------------------------------------------------------------
@pytest.fixture
def demo() -> Iterator[DemoBackend]:
    backend = DemoBackend(seed=3)
    try:
        yield backend
    finally:
        backend.close()


def test_the_demo_is_the_simulators_run(demo: DemoBackend) -> None:
    """Left alone, the demo's first week reports what run_experiment reports."""
    from ctxmem.sim import run_experiment

    run = run_experiment(1, seed=3, reasoner="probabilistic")
    expected = [(r.logical_day, r.missing) for r in run.reports if r.week == 1]
    got = []
    for _ in range(demo.scenario.days_per_week):
        report = demo.next_day()["report"]
        if report is not None:
            got.append((report["day"], tuple(sorted(report["missing"]))))
    assert got == expected
    visits = [c for w, _, c in run.visits if w == 1]
    seen = [e.payload["context"] for e in demo.reminder.history(kind="observe")]
    assert seen == visits


def test_after_the_sixth_day_the_household_shops(demo: DemoBackend) -> None:
    for _ in range(6):
        demo.next_day()
    assert demo.status()["list"]["missing"]  # the week's list stays until the next visit
    visit = demo.next_visit()
    assert (visit["week"], visit["day_of_week"]) == (2, 1)
    status = demo.status()
    assert status["list"] == {
        "day": None,
        "missing": [],
        "to_buy": [],
        "in_storage": [],
        "unchecked": [],
    }
    assert status["demo"]["week"] == 2
    assert "cereal" in demo.world.objects("kitchen")  # gone on day 2, bought at the weekend


def test_a_reset_restocks_the_simulated_home(demo: DemoBackend) -> None:
    demo.next_day()
    demo.next_day()  # cereal went on day 2 of week 1
    assert "cereal" not in demo.world.objects("kitchen")
    demo.reset()
    assert "cereal" in demo.world.objects("kitchen")


def test_each_visit_draws_its_picture(demo: DemoBackend) -> None:
    first = demo.camera_jpeg()
    assert first is not None and first[:2] == b"\xff\xd8"
    demo.next_visit()
    assert demo.camera_jpeg() not in (None, first)


def test_the_demo_publishes_views_reports_and_the_list(demo: DemoBackend) -> None:
    sub = demo.events.subscribe()
    demo.next_day()
    demo.next_day()
    names = []
    while (event := sub.get(0.2)) is not None:
        names.append(event.name)
    assert names.count("view") == 6 and "report" in names and "list" in names


def test_the_demos_robot(demo: DemoBackend) -> None:
    assert demo.goto("kitchen") == {"arrived": True, "at": "kitchen"}
    with pytest.raises(ValidationError, match="'context'"):
        demo.goto("attic")
    with pytest.raises(ValidationError, match="'linear'"):
        demo.drive(float("inf"), 0.0)
    demo.drive(0.3, 0.0)
    assert demo.robot_state()["busy"] is True
    demo.stop()
    assert demo.robot_state()["busy"] is False


def test_the_demos_folder_is_deleted_on_close() -> None:
    backend = DemoBackend()
    folder = backend._folder
    assert (folder / "demo.db").is_file()
    backend.close()
    backend.close()  # twice is fine
    assert not folder.exists()


# -- a database ----------------------------------------------------------------------------
def test_what_another_process_records_is_published(tmp_path: Path) -> None:
    db = taught_database(tmp_path / "home.db")
    backend = DatabaseBackend(db, poll_interval=0.05)
    backend.start()
    try:
        sub = backend.events.subscribe()
        with GroceryReminder.open(db) as patrol:
            patrol.observe([D("apple")], "kitchen", day=1)
            patrol.end_day(1)
            patrol.observe([D("book")], "office", day=2)
            patrol.end_day(2)
        got: list[tuple[str, dict[str, object]]] = []
        while not any(name == "report" for name, _ in got):
            event = sub.get(10.0)
            assert event is not None, got
            got.append((event.name, event.data))
        assert ("view", {"day": 1, "context": "kitchen", "labels": ["apple"]}) in got
        assert (
            "report",
            {
                "day": 2,
                "missing": ["milk"],
                "to_buy": ["milk"],
                "in_storage": [],
                "unchecked": [],
            },
        ) in got
        assert backend.status()["list"]["missing"] == ["milk"]
        assert backend.status()["day"] == 2  # no clock kept: the last day recorded
    finally:
        backend.close()


def test_today_follows_the_clock_the_database_keeps(tmp_path: Path) -> None:
    from ctxmem.robot.clock import Clock
    from ctxmem.robot.runtime import keep_clock

    db = taught_database(tmp_path / "home.db")
    with GroceryReminder.open(db) as r:
        start = (datetime.now(UTC) - timedelta(days=3)).date()
        keep_clock(r, Clock(start, timezone="UTC", day_change=datetime.min.time()))
    with DatabaseBackend(db) as backend:
        assert backend.status()["day"] == 4


class _Camera:
    def __init__(self) -> None:
        self.dark = False
        self.t = datetime.now(UTC)

    def frame(self, timeout: float) -> Frame | None:
        if self.dark:
            return None
        self.t += timedelta(seconds=1)
        return Frame(np.full((30, 40, 3), 200, np.uint8), self.t)


class _Navigator:
    def __init__(self) -> None:
        self.goals: list[str] = []
        self.speeds: list[tuple[float, float]] = []
        self.hold = threading.Event()
        self.hold.set()
        self.moving = threading.Event()

    def go_to(self, context: str) -> bool:
        self.moving.set()
        self.hold.wait(10)
        self.goals.append(context)
        return context != "office"

    def drive(self, linear: float, angular: float) -> None:
        self.speeds.append((linear, angular))

    def stop(self) -> None:
        self.speeds.append((0.0, 0.0))


@pytest.fixture
def robot_backend(tmp_path: Path) -> Iterator[tuple[DatabaseBackend, _Camera, _Navigator]]:
    camera, navigator = _Camera(), _Navigator()
    closed: list[bool] = []
    robot = RobotConnection(camera, navigator, close=lambda: closed.append(True))
    backend = DatabaseBackend(
        taught_database(tmp_path / "home.db"), robot=robot, perceiver=perceive
    )
    try:
        yield backend, camera, navigator
    finally:
        backend.close()
        assert closed == [True]


def test_a_robot_teaches_from_its_camera_and_shows_it(
    robot_backend: tuple[DatabaseBackend, _Camera, _Navigator],
) -> None:
    backend, camera, _ = robot_backend
    out = backend.teach("kitchen")
    assert out["views"] == 4 and out["detections"][0]["label"] == "milk"
    assert backend.camera_jpeg() is not None
    camera.dark = True
    with pytest.raises(RobotError, match="no picture"):
        backend.teach("kitchen")
    assert backend.reminder.ltcm.n_examples()["kitchen"] == 4


def test_a_robot_moves_drives_and_stops(
    robot_backend: tuple[DatabaseBackend, _Camera, _Navigator],
) -> None:
    backend, _, navigator = robot_backend
    assert backend.robot_state() == {
        "connected": True,
        "can_move": True,
        "can_drive": True,
        "at": None,
        "busy": False,
    }
    assert backend.goto("kitchen") == {"arrived": True, "at": "kitchen"}
    assert backend.goto("office") == {"arrived": False, "at": None}
    backend.drive(0.5, 1.0)
    assert backend.robot_state()["busy"] is True
    backend.stop()
    assert navigator.speeds == [(0.5, 1.0), (0.0, 0.0)]
    assert backend.robot_state()["busy"] is False
    with pytest.raises(ValidationError, match="'angular'"):
        backend.drive(0.0, 3.0)
    assert navigator.speeds == [(0.5, 1.0), (0.0, 0.0)]


def test_a_second_goal_while_moving_is_refused(
    robot_backend: tuple[DatabaseBackend, _Camera, _Navigator],
) -> None:
    backend, _, navigator = robot_backend
    navigator.hold.clear()
    first = threading.Thread(target=backend.goto, args=("kitchen",))
    first.start()
    assert navigator.moving.wait(10)
    assert backend.robot_state()["busy"] is True
    with pytest.raises(BusyError):
        backend.goto("kitchen")
    navigator.hold.set()
    first.join(10)
    assert navigator.goals == ["kitchen"]


def test_a_robot_without_poses_cannot_move(tmp_path: Path) -> None:
    robot = RobotConnection(_Camera(), None)
    with DatabaseBackend(taught_database(tmp_path / "h.db"), robot=robot) as backend:
        assert backend.robot_state()["can_move"] is False
        with pytest.raises(RobotError, match="--poses"):
            backend.goto("kitchen")
        assert backend.camera_jpeg() is not None  # the camera still shows


def test_a_perceiver_that_returns_no_detections_teaches_nothing(tmp_path: Path) -> None:
    db = taught_database(tmp_path / "h.db")
    with DatabaseBackend(db, perceiver=lambda frame: "milk") as backend:
        with pytest.raises(ValidationError, match="perceiver"):
            backend.teach("kitchen", np.zeros((4, 4, 3), np.uint8))
        assert backend.reminder.ltcm.n_examples()["kitchen"] == 3


def test_the_users_list_is_checked_before_it_is_recorded(tmp_path: Path) -> None:
    db = taught_database(tmp_path / "h.db")
    with DatabaseBackend(db) as backend:
        before = backend.reminder.last_seq
        many = [str(i) for i in range(1001)]
        for bad in ("milk", ["milk", 3], ["x" * 201], ["tab\there"], many):
            with pytest.raises(ValidationError, match="'items'"):
                backend.user_list(bad)  # type: ignore[arg-type]
        assert backend.reminder.last_seq == before


def test_a_backend_refuses_a_file_that_is_no_database(tmp_path: Path) -> None:
    from ctxmem.exceptions import StoreError

    f = tmp_path / "notes.txt"
    f.write_text("shopping: milk", encoding="utf-8")
    with pytest.raises(StoreError, match="not a ctxmem database"):
        DatabaseBackend(f)
    assert f.read_text(encoding="utf-8") == "shopping: milk"


# -- pictures --------------------------------------------------------------------------------
def test_a_view_is_drawn_with_its_boxes() -> None:
    plain = render_view("kitchen", ["milk", "apple"], [])
    boxed = render_view("kitchen", ["milk", "apple"], [D("milk"), D("bread")])
    assert plain.shape == (VIEW_SIZE[1], VIEW_SIZE[0], 3) and plain.dtype == np.uint8
    assert (plain != boxed).any()
    same = render_view("kitchen", ["milk", "apple"], [D("milk"), D("bread")])
    assert (same == boxed).all()  # the same view, the same picture


def test_many_objects_and_clutter_still_fit() -> None:
    objects = [f"thing {i}" for i in range(14)]
    img = render_view("pantry", objects, [D("x", 0.5)] * 20, caption="day 1 · visit 1")
    assert img.shape == (VIEW_SIZE[1], VIEW_SIZE[0], 3)


def test_boxes_on_a_frame_leave_the_frame_alone() -> None:
    frame = np.zeros((60, 80, 3), np.uint8)
    out = draw_detections(frame, [D("cup", 0.8, (5.0, 5.0, 40.0, 50.0)), D("plate", 0.6)])
    assert not frame.any() and out.any() and out.shape == frame.shape


def test_a_jpeg_round_trip() -> None:
    from io import BytesIO

    from PIL import Image

    data = encode_jpeg(np.full((20, 30, 3), 128, np.uint8))
    with Image.open(BytesIO(data)) as img:
        assert img.format == "JPEG" and img.size == (30, 20)


@pytest.mark.parametrize(
    "bad", [np.zeros((4, 4), np.uint8), np.zeros((4, 4, 3), np.float32), "picture"]
)
def test_a_picture_must_be_rgb_bytes(bad: object) -> None:
    with pytest.raises(ShapeError, match="'image'"):
        encode_jpeg(bad)  # type: ignore[arg-type]
    with pytest.raises(ShapeError, match="'image'"):
        draw_detections(bad, [])  # type: ignore[arg-type]


def test_a_view_needs_detections() -> None:
    with pytest.raises(ValidationError, match="'detections'"):
        render_view("kitchen", ["milk"], ["milk"])  # type: ignore[list-item]
    with pytest.raises(ValidationError, match="'objects'"):
        render_view("kitchen", "milk", [])


def test_a_photo_of_a_place_the_demo_home_lacks_is_refused() -> None:
    with DemoBackend(perceiver=perceive) as backend:
        with pytest.raises(UnknownContextError, match="attic"):
            backend.teach("attic", np.zeros((8, 8, 3), np.uint8))
        assert "attic" not in backend.reminder.contexts
        out = backend.teach("kitchen", np.full((8, 8, 3), 255, np.uint8))
        assert out["views"] == 6 and out["detections"][0]["label"] == "milk"
        backend.next_day()  # the patrol goes on over the simulated home's places
