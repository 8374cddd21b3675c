"""Offline replay of ROS 1 and ROS 2 bags the tests write themselves with rosbags."""

from __future__ import annotations

import json
from collections.abc import Sequence
from datetime import UTC, date, datetime, timedelta
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from ctxmem.encoding import Detection
from ctxmem.exceptions import (
    NotFittedError,
    ShapeError,
    UnknownContextError,
    ValidationError,
)
from ctxmem.robot.clock import Clock, catch_up
from ctxmem.robot.fetch_adapter import Frame
from ctxmem.robot.replay import (
    ContextRange,
    image_to_array,
    load_context_ranges,
    replay_bag,
)
from ctxmem.runtime import GroceryReminder

rosbags = pytest.importorskip(
    "rosbags", reason="bag replay needs rosbags (pip install ctxmem[replay])"
)
from rosbags.rosbag1 import Writer as Writer1  # noqa: E402
from rosbags.rosbag2 import Writer as Writer2  # noqa: E402
from rosbags.typesys import Stores, get_typestore  # noqa: E402

CAMERA = "/head_camera/rgb/image_raw"
CONTEXT = "/ctxmem/context"
COLOURS = {"milk": (250, 10, 10), "apple": (10, 250, 10), "bread": (10, 10, 250)}
T0 = datetime(2026, 3, 1, 9, tzinfo=UTC)


def render(labels: Sequence[str], size: int = 12) -> np.ndarray[Any, Any]:
    """An RGB frame with one coloured square per object on grey."""
    img = np.full((size, size, 3), 128, np.uint8)
    for i, label in enumerate(labels):
        img[1 + 3 * i : 3 + 3 * i, 2:5] = COLOURS[label]
    return img


def perceive(frame: Frame) -> list[Detection]:
    """Decode the objects of a rendered frame from its colours."""
    flat = frame.image.reshape(-1, 3)
    return [
        Detection(label) for label, rgb in COLOURS.items() if (flat == np.array(rgb)).all(1).any()
    ]


def household(**params: Any) -> GroceryReminder:
    """A taught household; the paper's product rule unless ``reasoner`` is given."""
    params.setdefault("reasoner", "product")
    r = GroceryReminder(storage=(), **params)
    _teach(r)
    return r


def _teach(r: GroceryReminder) -> None:
    for _ in range(3):
        r.teach("kitchen", [Detection("milk"), Detection("apple")])
        r.teach("table", [Detection("bread")])
    r.learn_contexts()


def clock() -> Clock:
    return Clock(date(2026, 3, 1), timezone="UTC")


def observed(r: GroceryReminder) -> list[tuple[str, int, list[float]]]:
    return [(o.context, o.day, o.lv.tolist()) for o in r.stcm.observations]


def ns(t: datetime) -> int:
    return round((t - datetime(1970, 1, 1, tzinfo=UTC)).total_seconds() * 1e9)


# A bag's events: (time, "context", name) or (time, "frame", labels[, encoding]).
Event = tuple[Any, ...]


def script() -> list[Event]:
    """Five days: milk is gone from the kitchen after day 1."""
    events: list[Event] = []
    for day, kitchen in enumerate([["milk", "apple"]] + [["apple"]] * 4):
        t = T0 + timedelta(days=day)
        events += [
            (t, "context", "kitchen"),
            (t + timedelta(seconds=0.5), "frame", ["milk", "apple", "bread"]),  # not settled
            (t + timedelta(seconds=1.5), "frame", kitchen),
            (t + timedelta(seconds=2.0), "frame", kitchen),
            (t + timedelta(seconds=3.0), "context", ""),
            (t + timedelta(seconds=4.0), "frame", ["bread"]),  # moving
            (t + timedelta(seconds=10.0), "context", "table"),
            (t + timedelta(seconds=12.0), "frame", ["bread"]),
        ]
    return events


def kitchen_frames(events: Sequence[Event], day: int) -> list[datetime]:
    """The stamps of the frames of the ``day``-th kitchen stay (from 0) taken after it
    settled: those between its context message and the next one, but the first."""
    stays: list[list[datetime]] = []
    inside = False
    for t, kind, value in events:
        if kind == "context":
            inside = value == "kitchen"
            if inside:
                stays.append([])
        elif inside:
            stays[-1].append(t)
    return stays[day][1:]  # the first frame of a stay is taken before the camera settled


def image_msg(typestore: Any, t: datetime, labels: Sequence[str], encoding: str, pad: int) -> Any:
    types = typestore.types
    rgb = render(labels)
    h, w, _ = rgb.shape
    if encoding == "bgr8":
        pixels = rgb[:, :, ::-1]
    elif encoding == "rgba8":
        pixels = np.concatenate([rgb, np.full((h, w, 1), 255, np.uint8)], axis=2)
    else:  # rgb8, or an encoding replay refuses (the bytes do not matter then)
        pixels = rgb
    rows = pixels.reshape(h, -1)
    step = rows.shape[1] + pad
    data = np.zeros((h, step), np.uint8)
    data[:, : rows.shape[1]] = rows
    secs, nanos = divmod(ns(t), 1_000_000_000)
    stamp = types["builtin_interfaces/msg/Time"](sec=secs, nanosec=nanos)
    header_type = types["std_msgs/msg/Header"]
    fields = header_type.__dataclass_fields__
    header = (
        header_type(seq=0, stamp=stamp, frame_id="head_camera_rgb_optical_frame")
        if "seq" in fields
        else header_type(stamp=stamp, frame_id="head_camera_rgb_optical_frame")
    )
    return types["sensor_msgs/msg/Image"](
        header=header,
        height=h,
        width=w,
        encoding=encoding,
        is_bigendian=0,
        step=step,
        data=data.reshape(-1),
    )


def write_bag(
    path: Path,
    events: Sequence[Event],
    ros: int = 1,
    encoding: str = "rgb8",
    pad: int = 3,
    context_topic: bool = True,
) -> Path:
    """Write ``events`` as a ROS 1 ``.bag`` or a ROS 2 bag folder; its path."""
    if ros == 1:
        typestore = get_typestore(Stores.ROS1_NOETIC)
        writer: Any = Writer1(path)
        serialize = typestore.serialize_ros1
    else:
        typestore = get_typestore(Stores.ROS2_HUMBLE)
        writer = Writer2(path, version=9)
        serialize = typestore.serialize_cdr
    with writer:
        cam = writer.add_connection(CAMERA, "sensor_msgs/msg/Image", typestore=typestore)
        ctx = (
            writer.add_connection(CONTEXT, "std_msgs/msg/String", typestore=typestore)
            if context_topic
            else None
        )
        for event in events:
            t, kind, value = event[:3]
            if kind == "context":
                if ctx is not None:
                    msg = typestore.types["std_msgs/msg/String"](data=value)
                    writer.write(ctx, ns(t), serialize(msg, "std_msgs/msg/String"))
            else:
                enc = event[3] if len(event) > 3 else encoding
                msg = image_msg(typestore, t, value, enc, pad)
                writer.write(cam, ns(t), serialize(msg, "sensor_msgs/msg/Image"))
    return path


def bag_path(tmp_path: Path, ros: int) -> Path:
    return tmp_path / ("run.bag" if ros == 1 else "run")


def live(events: Sequence[Event]) -> tuple[GroceryReminder, list[Any]]:
    """What a live patrol with frames=2, settle=1 s would have observed, by hand."""
    r = household()
    c = clock()
    reports: list[Any] = []
    for day, views in enumerate([["milk", "apple"]] + [["apple"]] * 4, start=1):
        t = T0 + timedelta(days=day - 1)
        reports += catch_up(r, c, t + timedelta(seconds=1.5))
        r.observe([Detection(x) for x in views], "kitchen", day)
        reports += catch_up(r, c, t + timedelta(seconds=12))
        r.observe([Detection("bread")], "table", day)
    return r, reports


# -- replay ------------------------------------------------------------------------------
@pytest.mark.parametrize("ros", [1, 2])
def test_replay_observes_what_a_live_patrol_would(tmp_path: Path, ros: int) -> None:
    events = script()
    bag = write_bag(bag_path(tmp_path, ros), events, ros=ros)
    r = household()
    report = replay_bag(bag, r, perceive, clock=clock(), context_topic=CONTEXT, frames=2)
    assert report.frames_read == 25
    assert report.moving_frames == 10  # one before settling and one while moving, a day
    assert report.frames_used == 15  # two kitchen frames and one table frame a day
    assert [(v.context, v.day, v.frames) for v in report.visits] == [
        (c, day, n) for day in range(1, 6) for c, n in (("kitchen", 2), ("table", 1))
    ]
    assert [d.label for d in report.visits[0].view] == ["milk", "apple"]
    assert report.days == (1, 5)
    reference, reference_reports = live(events)
    assert report.reports == reference_reports
    assert [(rep.day, rep.missing) for rep in report.reports] == [(2, ()), (4, ("milk",))]
    assert observed(r) == observed(reference)
    assert r.last_closed_day == 4  # day 5 stays open, as on the robot


def test_replay_into_a_database_records_every_call(tmp_path: Path) -> None:
    bag = write_bag(tmp_path / "run.bag", script())
    db = tmp_path / "memory.db"
    with GroceryReminder.open(db, storage=(), reasoner="product") as r:
        _teach(r)
        report = replay_bag(bag, r, perceive, clock=clock(), context_topic=CONTEXT, frames=2)
    with GroceryReminder.open(db, storage=()) as again:
        kinds = [e.kind for e in again.history()]
        assert kinds.count("observe") == 10
        assert again.report == report.reports[-1]
        assert again.last_closed_day == 4


@pytest.mark.parametrize("ros", [1, 2])
def test_encodings_and_row_padding_read_the_same(tmp_path: Path, ros: int) -> None:
    reports = []
    for i, (encoding, pad) in enumerate((("rgb8", 0), ("bgr8", 5), ("rgba8", 2))):
        bag = write_bag(tmp_path / f"{i}{'.bag' if ros == 1 else ''}", script(), ros, encoding, pad)
        reports.append(
            replay_bag(
                bag, household(), perceive, clock=clock(), context_topic=CONTEXT, frames=2
            ).reports
        )
    assert reports[0] == reports[1] == reports[2]
    assert reports[0][-1].missing == ("milk",)


def test_one_frame_per_visit_by_default_and_progress(tmp_path: Path) -> None:
    bag = write_bag(tmp_path / "run.bag", script())
    calls: list[tuple[int, int]] = []
    report = replay_bag(
        bag,
        household(),
        perceive,
        clock=clock(),
        context_topic=CONTEXT,
        progress=lambda done, total: calls.append((done, total)),
    )
    assert [v.frames for v in report.visits] == [1] * 10
    assert calls == [(i, 25) for i in range(1, 26)]


def test_a_contexts_file_of_time_ranges(tmp_path: Path) -> None:
    bag = write_bag(tmp_path / "run.bag", script(), context_topic=False)
    ranges = []
    for day in range(5):
        t = T0 + timedelta(days=day)
        ranges.append(
            {
                "context": "kitchen",
                "start": t.isoformat(),
                "end": (t + timedelta(seconds=3)).isoformat(),
            }
        )
        start = day * 86400 + 10.0  # seconds from the start of the bag (its first message: T0)
        ranges.append({"context": "table", "start": start, "end": start + 5})
    file = tmp_path / "contexts.json"
    file.write_text(json.dumps(ranges))
    assert load_context_ranges(file)[1] == ContextRange("table", 10.0, 15.0)
    r = household()
    report = replay_bag(bag, r, perceive, clock=clock(), contexts=file, frames=2)
    reference, reference_reports = live(script())
    assert report.reports == reference_reports
    assert observed(r) == observed(reference)


def test_header_stamp_zero_falls_back_to_the_bag_time(tmp_path: Path) -> None:
    typestore = get_typestore(Stores.ROS1_NOETIC)
    path = tmp_path / "zero.bag"
    with Writer1(path) as writer:
        cam = writer.add_connection(CAMERA, "sensor_msgs/msg/Image", typestore=typestore)
        ctx = writer.add_connection(CONTEXT, "std_msgs/msg/String", typestore=typestore)
        msg = typestore.types["std_msgs/msg/String"](data="kitchen")
        writer.write(ctx, ns(T0), typestore.serialize_ros1(msg, "std_msgs/msg/String"))
        img = image_msg(typestore, datetime(1970, 1, 1, tzinfo=UTC), ["milk"], "rgb8", 0)
        t = T0 + timedelta(seconds=2)
        writer.write(cam, ns(t), typestore.serialize_ros1(img, "sensor_msgs/msg/Image"))
    report = replay_bag(path, household(), perceive, clock=clock(), context_topic=CONTEXT)
    assert [(v.context, v.time) for v in report.visits] == [("kitchen", t)]


def test_a_storage_context_is_what_reports_look_into(tmp_path: Path) -> None:
    def storage_household() -> GroceryReminder:
        r = GroceryReminder(storage=("pantry",))
        for _ in range(3):
            r.teach("kitchen", [Detection("milk"), Detection("apple")])
            r.teach("pantry", [Detection("milk"), Detection("bread")])
        r.learn_contexts()
        return r

    events = [e for e in script() if "table" not in e and e[2] != ["bread"]]
    events.insert(0, (T0 - timedelta(hours=1), "context", "pantry"))
    events.insert(1, (T0 - timedelta(hours=1, seconds=-2), "frame", ["milk"]))
    bag = write_bag(tmp_path / "run.bag", events)
    report = replay_bag(
        bag, storage_household(), perceive, clock=clock(), context_topic=CONTEXT, frames=2
    )
    assert report.visits[0].context == "pantry"
    assert report.reports[-1].item("milk") is not None
    assert report.reports[-1].in_storage == ("milk",)
    assert report.reports[-1].missing == ()


# -- bad input ---------------------------------------------------------------------------
@pytest.fixture()
def durable(tmp_path: Path) -> Any:
    with GroceryReminder.open(tmp_path / "memory.db", storage=()) as r:
        _teach(r)
        yield r


def _untouched(r: Any, before: int) -> None:
    assert len(r.history()) == before
    assert observed(r) == []


@pytest.mark.parametrize("ros", [1, 2])
def test_a_bag_without_the_topic_lists_the_topics_it_has(
    tmp_path: Path, ros: int, durable: Any
) -> None:
    bag = write_bag(bag_path(tmp_path, ros), script(), ros=ros)
    before = len(durable.history())
    with pytest.raises(
        ValidationError, match=r"which has: /ctxmem/context \(std_msgs/msg/String\)"
    ):
        replay_bag(bag, durable, perceive, camera_topic="/camera", context_topic=CONTEXT)
    with pytest.raises(ValidationError, match="'/nowhere'"):
        replay_bag(bag, durable, perceive, context_topic="/nowhere")
    with pytest.raises(ValidationError, match="of type sensor_msgs/msg/Image"):
        replay_bag(bag, durable, perceive, context_topic=CAMERA)
    _untouched(durable, before)


def test_frames_of_another_encoding_are_refused_before_any_write(
    tmp_path: Path, durable: Any
) -> None:
    events = script()
    events.append((T0 + timedelta(days=4, seconds=13), "frame", ["bread"], "32FC1"))
    bag = write_bag(tmp_path / "run.bag", events)
    before = len(durable.history())
    with pytest.raises(
        ValidationError, match=r"camera topic '/head_camera/rgb/image_raw'.*'32FC1'"
    ):
        replay_bag(bag, durable, perceive, clock=clock(), context_topic=CONTEXT)
    _untouched(durable, before)


def test_an_unknown_context_on_the_topic_is_refused(tmp_path: Path, durable: Any) -> None:
    events = script()
    events.append((T0 + timedelta(days=4, seconds=20), "context", "garage"))
    bag = write_bag(tmp_path / "run.bag", events)
    before = len(durable.history())
    with pytest.raises(UnknownContextError, match="Got 'garage'"):
        replay_bag(bag, durable, perceive, clock=clock(), context_topic=CONTEXT)
    _untouched(durable, before)


@pytest.mark.parametrize(
    ("entries", "match"),
    [
        ({"context": "kitchen"}, "must hold a list"),
        ([{"context": "kitchen", "start": 0}], r"entry \[0\] as an object with exactly the keys"),
        ([{"context": " ", "start": 0, "end": 1}], r"\[0\].context as a non-blank"),
        ([{"context": "kitchen", "start": "9 am", "end": 1}], r"\[0\].start as an ISO 8601"),
        (
            [{"context": "kitchen", "start": "2026-03-01T09:00:00", "end": 1}],
            r"\[0\].start as an ISO 8601",
        ),
        ([{"context": "kitchen", "start": -1, "end": 1}], r"\[0\].start"),
        ([{"context": "kitchen", "start": 5, "end": 1}], r"\[0\].end after \[0\].start"),
        (
            [
                {"context": "kitchen", "start": 0, "end": 5},
                {"context": "table", "start": 4, "end": 8},
            ],
            r"do not overlap. Got \[0\] \(kitchen\) and \[1\] \(table\)",
        ),
    ],
)
def test_malformed_contexts_files_are_refused(
    tmp_path: Path, entries: Any, match: str, durable: Any
) -> None:
    bag = write_bag(tmp_path / "run.bag", script(), context_topic=False)
    file = tmp_path / "contexts.json"
    file.write_text(json.dumps(entries))
    before = len(durable.history())
    with pytest.raises(ValidationError, match=match) as info:
        replay_bag(bag, durable, perceive, clock=clock(), contexts=file)
    assert "contexts.json" in str(info.value)
    _untouched(durable, before)


def test_contexts_of_both_kinds_overlapping_are_refused_once_the_bag_is_open(
    tmp_path: Path, durable: Any
) -> None:
    bag = write_bag(tmp_path / "run.bag", script(), context_topic=False)
    file = tmp_path / "contexts.json"
    end = (T0 + timedelta(seconds=5)).isoformat()
    file.write_text(
        json.dumps(
            [
                {"context": "kitchen", "start": T0.isoformat(), "end": end},
                {"context": "table", "start": 3, "end": 8},
            ]
        )
    )
    load_context_ranges(file)  # cannot tell before the bag's start is known
    with pytest.raises(ValidationError, match="do not overlap"):
        replay_bag(bag, durable, perceive, clock=clock(), contexts=file)
    _untouched(durable, len(durable.history()))


def test_a_contexts_file_naming_an_unknown_context(tmp_path: Path, durable: Any) -> None:
    bag = write_bag(tmp_path / "run.bag", script(), context_topic=False)
    file = tmp_path / "contexts.json"
    file.write_text(json.dumps([{"context": "garage", "start": 0, "end": 1}]))
    with pytest.raises(UnknownContextError, match=r"contexts.json.*\[0\].context. Got 'garage'"):
        replay_bag(bag, durable, perceive, clock=clock(), contexts=file)


def test_arguments_are_checked(tmp_path: Path) -> None:
    bag = write_bag(tmp_path / "run.bag", script())
    with pytest.raises(ValidationError, match="exactly one of them"):
        replay_bag(bag, household(), perceive)
    with pytest.raises(ValidationError, match="exactly one of them"):
        replay_bag(bag, household(), perceive, context_topic=CONTEXT, contexts=[])
    with pytest.raises(NotFittedError):
        replay_bag(bag, GroceryReminder(storage=()), perceive, context_topic=CONTEXT)
    with pytest.raises(ValidationError, match="an existing bag"):
        replay_bag(tmp_path / "none.bag", household(), perceive, context_topic=CONTEXT)
    (tmp_path / "junk.bag").write_bytes(b"not a bag")
    with pytest.raises(ValidationError, match="cannot be read"):
        replay_bag(tmp_path / "junk.bag", household(), perceive, context_topic=CONTEXT)


def test_a_bag_before_what_the_reminder_holds_is_refused(tmp_path: Path, durable: Any) -> None:
    durable.observe([Detection("apple")], "kitchen", 5)
    bag = write_bag(tmp_path / "run.bag", script())
    before = len(durable.history())
    with pytest.raises(ValidationError, match="must begin after what the reminder already holds"):
        replay_bag(bag, durable, perceive, clock=clock(), context_topic=CONTEXT)
    assert len(durable.history()) == before


def test_a_clock_starting_after_the_bag_is_refused(tmp_path: Path) -> None:
    bag = write_bag(tmp_path / "run.bag", script())
    late = Clock(date(2026, 3, 3), timezone="UTC")
    r = household()
    with pytest.raises(ValidationError, match="'clock' parameter of replay_bag must begin"):
        replay_bag(bag, r, perceive, clock=late, context_topic=CONTEXT)
    assert observed(r) == []


def test_a_stay_whose_every_frame_fails_is_counted_and_skipped(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    bag = write_bag(tmp_path / "run.bag", script())

    def flaky(frame: Frame) -> list[Detection]:
        if (frame.image == np.array(COLOURS["bread"])).all(2).any():
            raise RuntimeError("the detector crashed")
        return perceive(frame)

    with caplog.at_level("WARNING", logger="ctxmem.robot"):
        report = replay_bag(bag, household(), flaky, clock=clock(), context_topic=CONTEXT)
    assert report.failures == {"perception_error": 5, "no_view": 5}  # the table's one frame
    assert [v.context for v in report.visits] == ["kitchen"] * 5
    assert sum("no view of 'table'" in r.getMessage() for r in caplog.records) == 5


def test_a_frame_the_perceiver_fails_on_is_followed_by_the_stays_next(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    events = script()
    bag = write_bag(tmp_path / "run.bag", events)
    # each kitchen stay's settled frames, in order: the perceiver fails on the first of each
    settled = [kitchen_frames(events, day) for day in range(5)]
    first = {frames[0] for frames in settled}

    def fails_first(frame: Frame) -> list[Detection]:
        if frame.timestamp in first:
            raise RuntimeError("the detector crashed")
        return perceive(frame)

    r = household()
    with caplog.at_level("WARNING", logger="ctxmem.robot"):
        report = replay_bag(bag, r, fails_first, clock=clock(), context_topic=CONTEXT)
    kitchen = [v for v in report.visits if v.context == "kitchen"]
    # each kitchen stay is observed from its second frame, as the live loop tries the next one
    assert [v.time for v in kitchen] == [frames[1] for frames in settled]
    assert [v.frames for v in kitchen] == [1] * 5
    assert [sorted(d.label for d in v.view) for v in kitchen] == [["apple", "milk"]] + [
        ["apple"]
    ] * 4
    assert report.failures == {"perception_error": 5}
    failed = [r for r in caplog.records if "perception failed at 'kitchen'" in r.getMessage()]
    assert len(failed) == 5 and all(r.levelname == "WARNING" for r in failed)
    assert observed(r) == observed(live(script())[0])  # what a live patrol would have seen


# -- images ------------------------------------------------------------------------------
@given(
    h=st.integers(1, 5),
    w=st.integers(1, 5),
    pad=st.integers(0, 4),
    encoding=st.sampled_from(["rgb8", "bgr8", "rgba8", "bgra8", "mono8", "rgb16", "mono16"]),
    big=st.booleans(),
    seed=st.integers(0, 2**16),
)
def test_image_to_array_round_trip(
    h: int, w: int, pad: int, encoding: str, big: bool, seed: int
) -> None:
    rng = np.random.default_rng(seed)
    rgb = rng.integers(0, 256, (h, w, 3), dtype=np.uint8)
    if encoding.startswith("mono"):
        rgb[:, :, 1] = rgb[:, :, 2] = rgb[:, :, 0]
    order = {"rgb": [0, 1, 2], "bgr": [2, 1, 0], "rgba": [0, 1, 2], "bgra": [2, 1, 0]}
    kind = encoding.rstrip("816")
    channels = rgb[:, :, :1] if kind == "mono" else rgb[:, :, order[kind]]
    if kind in ("rgba", "bgra"):
        channels = np.concatenate([channels, np.full((h, w, 1), 7, np.uint8)], axis=2)
    if encoding.endswith("16"):
        low = rng.integers(0, 256, channels.shape, dtype=np.uint8)
        pair = (channels, low) if big else (low, channels)
        channels = np.stack(pair, axis=-1)
    rows = channels.reshape(h, -1)
    data = np.concatenate([rows, np.full((h, pad), 99, np.uint8)], axis=1)
    out = image_to_array(data.tobytes(), h, w, encoding, data.shape[1], big)
    assert out.dtype == np.uint8
    np.testing.assert_array_equal(out, rgb)


def test_image_to_array_refuses_bad_fields() -> None:
    with pytest.raises(ValidationError, match="'encoding'.*Got '32FC1'"):
        image_to_array(b"\0" * 16, 2, 2, "32FC1", 8)
    with pytest.raises(ShapeError, match="'step'.*at least 6 bytes"):
        image_to_array(b"\0" * 16, 2, 2, "rgb8", 5)
    with pytest.raises(ShapeError, match="'data'.*at least 12 bytes"):
        image_to_array(b"\0" * 11, 2, 2, "rgb8", 6)
    with pytest.raises(ValidationError, match="'height'"):
        image_to_array(b"", 0, 2, "rgb8", 6)
    # the last row's padding may be left out
    out = image_to_array(bytes(range(6)) + b"\0\0" + bytes(range(6)), 2, 2, "rgb8", 8)
    assert out[1, 1].tolist() == [3, 4, 5]


# -- the command -------------------------------------------------------------------------
PERCEIVER_MODULE = """
import numpy as np
from ctxmem.encoding import Detection

COLOURS = {"milk": (250, 10, 10), "apple": (10, 250, 10), "bread": (10, 10, 250)}


def perceive(frame):
    flat = frame.image.reshape(-1, 3)
    return [Detection(k) for k, rgb in COLOURS.items() if (flat == np.array(rgb)).all(1).any()]


NOT_CALLABLE = 3
"""


@pytest.fixture()
def command(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> tuple[Path, Path]:
    (tmp_path / "replay_perceiver.py").write_text(PERCEIVER_MODULE)
    monkeypatch.syspath_prepend(str(tmp_path))
    db = tmp_path / "memory.db"
    with GroceryReminder.open(db, storage=(), reasoner="product") as r:
        _teach(r)
    return write_bag(tmp_path / "run.bag", script()), db


def test_the_replay_command(command: tuple[Path, Path], capsys: pytest.CaptureFixture[str]) -> None:
    from ctxmem.cli import main

    bag, db = command
    args = [str(bag), "--db", str(db), "--context-topic", CONTEXT, "--start", "2026-03-01"]
    args += ["--timezone", "UTC", "--perceiver", "replay_perceiver:perceive", "--frames", "2"]
    assert main(["replay", *args, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["frames_read"] == 25
    assert out["reports"] == [
        {"day": 2, "missing": [], "in_storage": []},
        {"day": 4, "missing": ["milk"], "in_storage": []},
    ]
    with GroceryReminder.open(db) as r:
        assert r.last_closed_day == 4
        before = len(r.history())
    # the same bag again comes before what the database holds: refused, nothing written
    assert main(["replay", *args]) == 2
    err = capsys.readouterr().err
    assert "must begin after what the reminder already holds" in err
    assert err.count("\n") == 1
    with GroceryReminder.open(db) as r:
        assert len(r.history()) == before


@pytest.mark.parametrize(
    ("extra", "match"),
    [
        (["--perceiver", "replay_perceiver"], "must be MODULE:CALLABLE"),
        (["--perceiver", "no_such_module_here:f"], "an importable module"),
        (["--perceiver", "replay_perceiver:nothing"], "which it does not have"),
        (["--perceiver", "replay_perceiver:NOT_CALLABLE"], "which is not"),
        (["--perceiver", "replay_perceiver:perceive", "--camera-topic", "/x"], "which has:"),
        (
            ["--perceiver", "replay_perceiver:perceive", "--camera-topic", CONTEXT],
            "The '--camera-topic' option must name a sensor_msgs/msg/Image topic",
        ),
        (
            ["--perceiver", "replay_perceiver:perceive", "--start", "2026-03-02"],
            "The '--start' option (or the clock the database keeps) must begin no later than",
        ),
        (
            [
                "--perceiver",
                "replay_perceiver:perceive",
                "--start",
                "2026-03-01",
                "--timezone",
                "europe/london",
            ],
            "Got 'europe/london' instead. Did you mean 'Europe/London'?",
        ),
        (["--perceiver", "replay_perceiver:perceive", "--timezone", "UTC"], "'--start'"),
        (["--perceiver", "replay_perceiver:perceive", "--start", "1 March"], "YYYY-MM-DD"),
        (["--perceiver", "replay_perceiver:perceive", "--day-change", "4h"], "HH:MM"),
    ],
)
def test_the_replay_command_refuses_bad_input(
    command: tuple[Path, Path],
    capsys: pytest.CaptureFixture[str],
    extra: list[str],
    match: str,
) -> None:
    from ctxmem.cli import main

    bag, db = command
    assert main(["replay", str(bag), "--db", str(db), "--context-topic", CONTEXT, *extra]) == 2
    err = capsys.readouterr().err
    assert match in err
    assert "replay_bag" not in err and "parameter" not in err  # the command line's names
    with GroceryReminder.open(db) as r:
        assert observed(r) == []


def test_the_replay_command_needs_an_existing_database(
    command: tuple[Path, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    from ctxmem.cli import main

    bag, db = command
    missing = db.parent / "none.db"
    args = ["replay", str(bag), "--db", str(missing), "--context-topic", CONTEXT]
    assert main([*args, "--perceiver", "replay_perceiver:perceive"]) == 2
    assert "database file of a taught reminder" in capsys.readouterr().err
    assert not missing.exists()


def test_the_replay_command_needs_a_database_that_learned(
    command: tuple[Path, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    from ctxmem.cli import main

    bag, _ = command
    db = bag.parent / "untaught.db"
    with GroceryReminder.open(db, storage=()) as r:
        r.teach("kitchen", [Detection("milk")])
    args = ["replay", str(bag), "--db", str(db), "--context-topic", CONTEXT]
    assert main([*args, "--perceiver", "replay_perceiver:perceive"]) == 2
    assert f"then run 'ctxmem learn --db {db}'" in capsys.readouterr().err


def test_the_progress_bar_redraws_per_percent() -> None:
    import io

    from ctxmem.cli.robot import _ProgressBar

    stream = io.StringIO()
    bar = _ProgressBar(stream)
    for done in (1, 1, 2, 4):
        bar(done, 4)
    bar.close()
    lines = stream.getvalue().split("\r")[1:]
    assert [line.split("]")[1].split()[0] for line in lines] == ["25%", "50%", "100%\n"[:4]]
    assert stream.getvalue().endswith("4/4 frames\n")


def test_the_replay_command_keeps_the_clock_of_the_first_bag(
    command: tuple[Path, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    from ctxmem.cli import main

    bag, db = command
    args = [str(bag), "--db", str(db), "--context-topic", CONTEXT]
    args += ["--perceiver", "replay_perceiver:perceive", "--frames", "2"]
    assert main(["replay", *args, "--json"]) == 0  # day 1: the day of the bag's first frame
    first = json.loads(capsys.readouterr().out)
    with GroceryReminder.open(db) as r:
        kept = r.setting("clock")
        n = len(r.history())
    assert kept is not None and kept["day_change"] == "04:00"
    assert first["days"][0] == 1
    # a later bag with another day 1 is refused before anything is written
    assert main(["replay", *args, "--start", "2020-01-01"]) == 2
    assert "The '--start' option of the clock of" in capsys.readouterr().err
    with GroceryReminder.open(db) as r:
        assert len(r.history()) == n
        assert r.setting("clock") == kept
