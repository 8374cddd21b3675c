"""RosCamera and MoveBaseNavigator against stand-ins for rospy and actionlib (no ROS needed).

The integration tests run them against a real master; these pin down each outcome of a goal
and each case of a frame, one at a time.
"""

from __future__ import annotations

import math
import threading
from datetime import UTC, datetime
from types import SimpleNamespace
from typing import Any

import pytest

import ctxmem.robot.ros1 as ros1
from ctxmem.exceptions import ShapeError, UnknownContextError, ValidationError
from ctxmem.robot import Camera, Frame, ManualControl, Navigator, Pose
from ctxmem.robot.ros1 import MoveBaseNavigator, RosCamera


class FakeRospy:
    def __init__(self) -> None:
        self.secs = 1000
        self.subscribers: list[dict[str, Any]] = []
        self.published: list[tuple[str, Any]] = []
        self.Time = SimpleNamespace(now=lambda: self.get_rostime())
        self.Duration = SimpleNamespace(from_sec=lambda s: s)

    def get_rostime(self) -> Any:
        return SimpleNamespace(secs=self.secs, nsecs=0)

    def Subscriber(self, topic: str, cls: Any, callback: Any, **kw: Any) -> Any:
        self.subscribers.append({"topic": topic, "callback": callback, **kw})
        return SimpleNamespace(unregister=lambda: self.subscribers.clear())

    def Publisher(self, topic: str, cls: Any, **kw: Any) -> Any:
        return SimpleNamespace(publish=lambda msg: self.published.append((topic, msg)))


class FakeClient:
    server = True
    finishes = True
    state = 3
    text = ""

    def __init__(self, action: str, cls: Any) -> None:
        self.action = action
        self.goals: list[Any] = []
        self.cancelled = 0
        self.cancelled_all = 0
        clients.append(self)

    def wait_for_server(self, timeout: float) -> bool:
        return self.server

    def send_goal(self, goal: Any) -> None:
        self.goals.append(goal)

    def wait_for_result(self, timeout: float) -> bool:
        return self.finishes

    def cancel_goal(self) -> None:
        self.cancelled += 1

    def cancel_all_goals(self) -> None:
        self.cancelled_all += 1

    def get_state(self) -> int:
        return self.state

    def get_goal_status_text(self) -> str:
        return self.text


clients: list[FakeClient] = []


def _goal() -> Any:
    point = SimpleNamespace(x=0.0, y=0.0, z=0.0)
    quat = SimpleNamespace(x=0.0, y=0.0, z=0.0, w=1.0)
    header = SimpleNamespace(frame_id="", stamp=None)
    return SimpleNamespace(
        target_pose=SimpleNamespace(
            header=header, pose=SimpleNamespace(position=point, orientation=quat)
        )
    )


def _twist() -> Any:
    return SimpleNamespace(linear=SimpleNamespace(x=0.0), angular=SimpleNamespace(z=0.0))


@pytest.fixture
def fake_ros(monkeypatch: pytest.MonkeyPatch) -> FakeRospy:
    rospy = FakeRospy()
    clients.clear()
    for name, value in vars(FakeClient).copy().items():
        if name in ("server", "finishes", "state", "text"):
            monkeypatch.setattr(FakeClient, name, value)
    ns = SimpleNamespace(
        rospy=rospy,
        actionlib=SimpleNamespace(SimpleActionClient=FakeClient),
        Image=object,
        geometry=SimpleNamespace(Twist=_twist),
        move_base=SimpleNamespace(MoveBaseAction=object, MoveBaseGoal=_goal),
    )
    monkeypatch.setattr(ros1, "_ros", lambda: ns)
    return rospy


def image(secs: int, red: int = 255, encoding: str = "rgb8") -> Any:
    return SimpleNamespace(
        header=SimpleNamespace(stamp=SimpleNamespace(secs=secs, nsecs=0)),
        height=1,
        width=1,
        encoding=encoding,
        is_bigendian=0,
        step=3,
        data=bytes([red, 0, 0]),
    )


def frame_while_delivering(
    fake_ros: FakeRospy, camera: RosCamera, messages: list[Any], timeout: float = 10.0
) -> Frame | None:
    """``camera.frame(timeout)``, with ``messages`` handed to the subscriber's callback once
    ``frame`` is waiting for them."""
    callback = fake_ros.subscribers[0]["callback"]

    def run() -> None:
        while True:
            with camera._cond:
                if camera._cond._waiters:  # type: ignore[attr-defined]
                    break
        for m in messages:
            callback(m)

    t = threading.Thread(target=run, daemon=True)
    t.start()
    try:
        return camera.frame(timeout)
    finally:
        t.join()


# -- the camera ----------------------------------------------------------------------------
def test_the_camera_subscribes_with_one_slot_and_a_large_buffer(fake_ros: FakeRospy) -> None:
    camera = RosCamera("/cam")
    assert isinstance(camera, Camera)
    (sub,) = fake_ros.subscribers
    assert sub["topic"] == "/cam"
    assert sub["queue_size"] == 1
    assert sub["buff_size"] >= 16 << 20
    camera.close()
    assert fake_ros.subscribers == []


def test_no_image_within_the_timeout_is_none(fake_ros: FakeRospy) -> None:
    camera = RosCamera()
    fake_ros.subscribers[0]["callback"](image(990))  # arrived before the call: not new
    assert camera.frame(0.05) is None


@pytest.mark.parametrize(
    ("messages", "timeout", "red", "secs"),
    [
        # an image taken before the call is skipped for the next
        pytest.param([image(999, red=10), image(1001, red=20)], 10.0, 20, 1001, id="skips-old"),
        # when only old images come, the newest is returned (the loop sees it is old)
        pytest.param([image(998, red=1), image(999, red=2)], 0.5, 2, 999, id="only-old"),
    ],
)
def test_the_frame_is_the_first_image_after_the_call_or_else_the_newest(
    fake_ros: FakeRospy, messages: list[Any], timeout: float, red: int, secs: int
) -> None:
    frame = frame_while_delivering(fake_ros, RosCamera(), messages, timeout)
    assert frame is not None
    assert frame.image.tolist() == [[[red, 0, 0]]]
    assert frame.timestamp == datetime.fromtimestamp(secs, UTC)


def test_an_image_without_a_stamp_gets_its_receive_time(fake_ros: FakeRospy) -> None:
    camera = RosCamera()
    frame = frame_while_delivering(fake_ros, camera, [image(0)])
    assert frame is not None
    assert frame.timestamp == datetime.fromtimestamp(fake_ros.secs, UTC)  # ROS time, received
    assert camera.received == 1


def test_an_unreadable_image_raises_from_frame_not_in_the_callback(fake_ros: FakeRospy) -> None:
    camera = RosCamera()
    with pytest.raises(ValidationError, match="'encoding' parameter of the image message"):
        frame_while_delivering(fake_ros, camera, [image(1001, encoding="yuv422")])
    bad = image(1001)
    bad.data = bytes(2)
    with pytest.raises(ShapeError, match="'data' parameter of the image message"):
        frame_while_delivering(fake_ros, camera, [bad])


def test_a_negative_timeout_is_refused(fake_ros: FakeRospy) -> None:
    with pytest.raises(ValidationError, match="'timeout' parameter of RosCamera.frame"):
        RosCamera().frame(-1.0)


# -- navigation ----------------------------------------------------------------------------
POSES = {"kitchen": Pose(1.5, -0.2, math.pi / 2), "pantry": Pose(4.0, 2.0, -1.0, "level2")}


def test_a_goal_is_the_context_pose_in_its_frame(fake_ros: FakeRospy) -> None:
    nav = MoveBaseNavigator(POSES, action="/fetch/move_base")
    assert isinstance(nav, Navigator)
    assert isinstance(nav, ManualControl)
    assert nav.go_to("kitchen") is True
    assert nav.go_to("pantry") is True
    (client,) = clients
    assert client.action == "/fetch/move_base"
    kitchen, pantry = (g.target_pose for g in client.goals)
    assert kitchen.header.frame_id == "map"
    assert pantry.header.frame_id == "level2"
    assert (kitchen.pose.position.x, kitchen.pose.position.y) == (1.5, -0.2)
    q = kitchen.pose.orientation
    assert 2 * math.atan2(q.z, q.w) == pytest.approx(math.pi / 2)
    assert q.z**2 + q.w**2 == pytest.approx(1.0)
    assert 2 * math.atan2(pantry.pose.orientation.z, pantry.pose.orientation.w) == pytest.approx(-1)


@pytest.mark.parametrize(("state", "name"), [(2, "preempted"), (4, "aborted"), (5, "rejected")])
def test_a_goal_that_did_not_succeed_is_false_and_logged(
    fake_ros: FakeRospy, caplog: pytest.LogCaptureFixture, state: int, name: str
) -> None:
    FakeClient.state, FakeClient.text = state, "no path"
    nav = MoveBaseNavigator(POSES)
    with caplog.at_level("WARNING", logger="ctxmem.robot"):
        assert nav.go_to("kitchen") is False
    assert f"going to 'kitchen' ended {name}: no path" in caplog.text


def test_a_goal_past_its_time_limit_is_cancelled_and_false(
    fake_ros: FakeRospy, caplog: pytest.LogCaptureFixture
) -> None:
    FakeClient.finishes = False
    nav = MoveBaseNavigator(POSES, timeout=3.0)
    with caplog.at_level("WARNING", logger="ctxmem.robot"):
        assert nav.go_to("kitchen") is False
    assert clients[0].cancelled == 1
    assert "took over 3 s; goal cancelled" in caplog.text


def test_no_action_server_sends_no_goal(fake_ros: FakeRospy) -> None:
    FakeClient.server = False
    nav = MoveBaseNavigator(POSES)
    assert nav.go_to("kitchen") is False
    assert clients[0].goals == []


def test_a_context_without_a_pose_is_unknown(fake_ros: FakeRospy) -> None:
    nav = MoveBaseNavigator(POSES)
    with pytest.raises(UnknownContextError, match="'context' parameter of MoveBaseNavigator"):
        nav.go_to("garage")
    assert clients[0].goals == []


def test_drive_publishes_a_twist_and_stop_cancels_and_halts(fake_ros: FakeRospy) -> None:
    nav = MoveBaseNavigator(POSES, cmd_vel="/base/cmd_vel")
    nav.drive(0.3, -0.4)
    nav.stop()
    (topic1, moving), (topic2, halted) = fake_ros.published
    assert topic1 == topic2 == "/base/cmd_vel"
    assert (moving.linear.x, moving.angular.z) == (0.3, -0.4)
    assert (halted.linear.x, halted.angular.z) == (0.0, 0.0)
    assert clients[0].cancelled_all == 1
    with pytest.raises(ValidationError, match="'linear' parameter of MoveBaseNavigator.drive"):
        nav.drive(float("nan"), 0.0)
    assert len(fake_ros.published) == 2


def test_a_poses_file_is_read_and_checked(fake_ros: FakeRospy, tmp_path: Any) -> None:
    path = tmp_path / "poses.json"
    path.write_text('{"kitchen": {"x": 1, "y": 2, "yaw": 0}}', encoding="utf-8")
    assert MoveBaseNavigator(path).poses == {"kitchen": Pose(1.0, 2.0, 0.0)}
    path.write_text('{"kitchen": {"x": 1, "y": 2, "yaw": "north"}}', encoding="utf-8")
    with pytest.raises(ValidationError, match="'kitchen.yaw' parameter of the poses file"):
        MoveBaseNavigator(path)
    with pytest.raises(ValidationError, match="'timeout' parameter of MoveBaseNavigator"):
        MoveBaseNavigator(POSES, timeout=0)
    with pytest.raises(ValidationError, match="'poses.x' parameter of MoveBaseNavigator"):
        MoveBaseNavigator({"x": (1, 2, 3)})  # type: ignore[dict-item]
