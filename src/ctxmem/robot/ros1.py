"""The ROS 1 binding: a Fetch's head camera and ``move_base`` behind ctxmem's robot protocols.

:func:`connect` probes the ROS master and starts this process's node;
:class:`RosCamera` is a :class:`~ctxmem.robot.Camera` over a
``sensor_msgs/Image`` topic, and :class:`MoveBaseNavigator` a
:class:`~ctxmem.robot.Navigator` (and :class:`~ctxmem.robot.ManualControl`)
over the ``move_base`` action and ``/cmd_vel``. :func:`image_to_array` turns
an image message into an RGB array without ``cv_bridge``.

ROS 1's Python packages are not on PyPI. On Debian 12 they come from apt::

    sudo apt-get install -y --no-install-recommends ros-core python3-rospy \\
        python3-sensor-msgs python3-geometry-msgs python3-actionlib \\
        python3-move-base-msgs python3-genpy

and a virtual environment sees them through a folder of links to their modules,
named in a ``.pth`` file (:func:`link_commands`; see the "ROS 1" section of the
robot guide). Importing this module needs no ROS; its classes and
:func:`connect` raise :class:`~ctxmem.exceptions.MissingDependencyError`, which
names those commands for the running interpreter, when ROS is absent.
"""

from __future__ import annotations

import contextlib
import importlib
import logging
import math
import os
import sys
import sysconfig
import threading
import time
import types
import xmlrpc.client
from collections.abc import Callable, Iterator, Mapping
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from ctxmem._validation import check_int, check_number, must
from ctxmem.exceptions import (
    MissingDependencyError,
    RobotError,
    ShapeError,
    UnknownContextError,
    ValidationError,
)
from ctxmem.robot.fetch_adapter import DEFAULT_CAMERA_TOPIC, Frame, Pose, load_poses
from ctxmem.robot.replay import IMAGE_ENCODINGS
from ctxmem.robot.replay import image_to_array as fields_to_array

__all__ = [
    "APT_COMMAND",
    "DEBIAN_PACKAGES",
    "DEFAULT_CAMERA_TOPIC",
    "ENCODINGS",
    "LINKS_FOLDER",
    "MoveBaseNavigator",
    "RosCamera",
    "connect",
    "image_to_array",
    "link_commands",
    "probe_master",
    "ros_now",
]

logger = logging.getLogger("ctxmem.robot")

#: The command that installs ROS 1's Python packages on Debian 12.
APT_COMMAND = (
    "apt-get install -y --no-install-recommends ros-core python3-rospy python3-sensor-msgs "
    "python3-geometry-msgs python3-actionlib python3-move-base-msgs python3-genpy"
)


#: Encodings :func:`image_to_array` reads: channels, bytes per channel, and the RGB order.
ENCODINGS = IMAGE_ENCODINGS  # the one table, shared with bag replay

_GOAL_STATES = {
    0: "pending",
    1: "active",
    2: "preempted",
    3: "succeeded",
    4: "aborted",
    5: "rejected",
    6: "preempting",
    7: "recalling",
    8: "recalled",
    9: "lost",
}
_SUCCEEDED = 3


#: Where Debian installs ROS 1's Python packages.
DEBIAN_PACKAGES = "/usr/lib/python3/dist-packages"
#: The folder of links to them in a virtual environment, and its ``.pth`` file.
LINKS_FOLDER = "ros1-debian-packages"


def link_commands(prefix: str | os.PathLike[str], purelib: str | os.PathLike[str]) -> str:
    """The shell commands that let the environment at ``prefix`` see Debian's ROS packages.

    The robot guide's recipe: link the modules of :data:`DEBIAN_PACKAGES` (not their
    ``*-info`` metadata, so pip never takes them for its own) into ``prefix``'s
    :data:`LINKS_FOLDER`, and name that folder in a ``.pth`` file of ``purelib`` (the
    environment's site-packages), which appends it to the end of ``sys.path``.
    """
    links = Path(prefix) / LINKS_FOLDER
    return (
        f'links="{links}"; mkdir -p "$links"; for entry in {DEBIAN_PACKAGES}/*; do '
        'case "$(basename "$entry")" in *.dist-info | *.egg-info | *.pth | __pycache__) ;; '
        '*) ln -sf "$entry" "$links/" ;; esac; done; '
        f'echo "$links" > "{Path(purelib) / LINKS_FOLDER}.pth"'
    )


def _install_hint() -> str:
    """How to install ROS 1's Python packages for the interpreter that runs now."""
    hint = f"On Debian 12: sudo {APT_COMMAND}"
    if sys.prefix == sys.base_prefix:
        return hint  # not a virtual environment: Debian's python3 sees them as they are
    purelib = sysconfig.get_paths()["purelib"]
    return (
        f"{hint}; then let this virtual environment ({sys.prefix}) see them, as the robot "
        f"guide says (never with a .pth naming {DEBIAN_PACKAGES} itself): "
        f"{link_commands(sys.prefix, purelib)}"
    )


# -- ROS, imported late --------------------------------------------------------------------
def _ros() -> types.SimpleNamespace:
    """ROS 1's modules, or MissingDependencyError naming the commands that install them."""
    try:
        return types.SimpleNamespace(
            rospy=importlib.import_module("rospy"),
            actionlib=importlib.import_module("actionlib"),
            Image=importlib.import_module("sensor_msgs.msg").Image,
            geometry=importlib.import_module("geometry_msgs.msg"),
            move_base=importlib.import_module("move_base_msgs.msg"),
        )
    except ImportError as e:
        raise MissingDependencyError(
            f"The ROS 1 binding needs ROS 1's Python packages ({e.name or e} is missing), which "
            f"pip cannot install. {_install_hint()}"
        ) from e


# -- images --------------------------------------------------------------------------------
def image_to_array(msg: Any) -> np.ndarray[Any, Any]:
    """The RGB image of a ``sensor_msgs/Image`` message, without ``cv_bridge``.

    Honours ``encoding`` (one of :data:`ENCODINGS`: ``rgb8``, ``bgr8``,
    ``rgba8``, ``bgra8``, ``mono8`` and their 16-bit forms, which keep their
    high byte), ``is_bigendian`` (for 16-bit channels) and row padding
    (``step``, bytes per row, may exceed ``width`` × pixel size). Alpha is
    dropped and grey is repeated into three channels.

    Parameters
    ----------
    msg : sensor_msgs.msg.Image or any object with its fields
        ``height``, ``width``, ``encoding``, ``is_bigendian``, ``step``, ``data`` (bytes).

    Returns
    -------
    numpy.ndarray
        Shape ``(height, width, 3)``, ``uint8``, a copy (the message's buffer is not kept).

    Raises
    ------
    ValidationError
        The encoding is not one of :data:`ENCODINGS`.
    ShapeError
        The sizes disagree: ``height`` or ``width`` below 1, ``step`` shorter
        than a row, or ``data`` not ``step × height`` bytes.
    """
    owner = "the image message"
    encoding = getattr(msg, "encoding", None)
    if not isinstance(encoding, str) or encoding.lower() not in ENCODINGS:
        shown = ", ".join(ENCODINGS)
        raise ValidationError(
            must("encoding", owner, f"one of {shown} (convert it on the robot)", encoding)
        )
    channels, depth, _ = ENCODINGS[encoding.lower()]
    height = getattr(msg, "height", None)
    width = getattr(msg, "width", None)
    step = getattr(msg, "step", None)
    for name, value in (("height", height), ("width", width)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ShapeError(must(name, owner, "a whole number of at least 1", value))
    height, width = int(height), int(width)  # type: ignore[arg-type]  # checked just above
    row = width * channels * depth
    if isinstance(step, bool) or not isinstance(step, int) or step < row:
        raise ShapeError(
            must("step", owner, f"at least width x pixel size = {row} bytes per row", step)
        )
    data = getattr(msg, "data", None)
    if isinstance(data, list | tuple):  # rospy hands uint8[] as bytes; a hand-built one may not
        try:
            data = bytes(data)
        except (TypeError, ValueError):
            raise ValidationError(must("data", owner, "bytes", data)) from None
    if not isinstance(data, bytes | bytearray | memoryview):
        raise ValidationError(must("data", owner, "bytes", data))
    size = memoryview(data).nbytes
    if size != step * height:
        raise ShapeError(
            must("data", owner, f"step x height = {step * height} bytes", f"{size} bytes")
        )
    # The message is checked; the pixels are read by the one conversion bag replay uses too.
    return fields_to_array(
        data, height, width, encoding.lower(), step, bool(getattr(msg, "is_bigendian", 0))
    )


def _stamp_to_datetime(stamp: Any) -> datetime | None:
    """An aware UTC datetime from a ROS time, or None for the zero (unset) stamp."""
    secs = int(getattr(stamp, "secs", 0))
    nsecs = int(getattr(stamp, "nsecs", 0))
    if secs == 0 and nsecs == 0:
        return None
    return datetime.fromtimestamp(secs + nsecs / 1e9, UTC)


def ros_now() -> datetime:
    """ROS time now as an aware UTC datetime (the clock that stamps the camera's frames).

    Pass it as :class:`~ctxmem.robot.PatrolLoop`'s ``now``; it is the wall
    clock unless ``/use_sim_time`` is set (a simulator's or a bag's time).
    """
    t = _ros().rospy.get_rostime()
    out = _stamp_to_datetime(t)
    return datetime.now(UTC) if out is None else out


# -- the master and the node ---------------------------------------------------------------
class _TimeoutTransport(xmlrpc.client.Transport):
    def __init__(self, timeout: float) -> None:
        super().__init__()
        self._timeout = timeout

    def make_connection(self, host: Any) -> Any:
        conn = super().make_connection(host)
        conn.timeout = self._timeout
        return conn


def _master_uri(master_uri: str | None, owner: str) -> str:
    uri = os.environ.get("ROS_MASTER_URI") if master_uri is None else master_uri
    if uri is None:
        uri = "http://localhost:11311"
    if not isinstance(uri, str) or not uri.startswith(("http://", "https://")):
        raise ValidationError(
            must("master_uri", owner, "an http:// URI such as http://localhost:11311", uri)
        )
    return uri


def probe_master(master_uri: str | None = None, timeout: float = 3.0) -> int:
    """The process id of the ROS master at ``master_uri``, asked with a time limit.

    Parameters
    ----------
    master_uri : str, optional
        Default ``$ROS_MASTER_URI``, else ``http://localhost:11311``.
    timeout : float, default 3.0
        Seconds to wait for the answer.

    Raises
    ------
    RobotError
        No master answers at ``master_uri`` within ``timeout`` seconds.
    ValidationError
        ``master_uri`` is not an http URI, or ``timeout`` is not positive.
    """
    owner = "probe_master"
    uri = _master_uri(master_uri, owner)
    timeout = check_number(timeout, "timeout", owner, low=0.0, low_inclusive=False)
    proxy = xmlrpc.client.ServerProxy(uri, transport=_TimeoutTransport(timeout))
    try:
        answer: Any = proxy.getPid("/ctxmem_probe")
        code, message, pid = answer
    except (OSError, xmlrpc.client.Error, ValueError, TypeError) as e:
        raise RobotError(
            f"No ROS master answers at {uri} within {timeout:g} s ({e}). Start one "
            "(roscore, or rosmaster --core -p PORT) or set ROS_MASTER_URI to the robot's."
        ) from None
    if code != 1:
        raise RobotError(f"The ROS master at {uri} refused getPid: {message}")
    return int(pid)


@contextlib.contextmanager
def _ctxmem_logging_kept() -> Iterator[None]:
    """ctxmem's loggers as they were before the block, whatever it did to Python's logging.

    ``rospy.init_node`` configures logging from ROS's ``python_logging.conf`` (rospy 1.15:
    ``rosgraph.roslogging.configure_logging``, a ``logging.config.fileConfig``): the root
    logger's handlers are replaced by the node's log file in ``$ROS_LOG_DIR``, and a YAML
    configuration disables every logger it does not name. The handlers, level and switches of
    ``ctxmem`` and its children (the stderr of ``ctxmem patrol``, say) are put back after it.
    """
    manager = logging.Logger.manager
    names = ["ctxmem", *(n for n in manager.loggerDict if n.startswith("ctxmem."))]
    kept = []
    for name in names:
        log = logging.getLogger(name)
        kept.append((log, list(log.handlers), log.level, log.propagate, log.disabled))
    try:
        yield
    finally:
        for log, handlers, level, propagate, disabled in kept:
            for handler in handlers:
                if handler not in log.handlers:
                    log.addHandler(handler)
            log.setLevel(level)
            log.propagate, log.disabled = propagate, disabled


_node_lock = threading.Lock()
_node: tuple[str, str] | None = None  # (node name asked for, master URI) once started


def connect(
    master_uri: str | None = None,
    node_name: str = "ctxmem",
    *,
    timeout: float = 3.0,
    anonymous: bool = False,
) -> str:
    """Start this process's ROS node, once the master is known to answer.

    ``rospy.init_node`` blocks for ever when no master runs, so the master is
    probed first (:func:`probe_master`). A process has one node: calling
    again with the same name and master returns at once. The node leaves
    SIGINT and SIGTERM to the program (``disable_signals``), so
    :func:`~ctxmem.robot.install_stop_handlers` can end a patrol cleanly, and
    it can be started from any thread.

    Parameters
    ----------
    master_uri : str, optional
        Default ``$ROS_MASTER_URI``, else ``http://localhost:11311``. It is
        written to ``ROS_MASTER_URI`` for rospy.
    node_name : str, default "ctxmem"
    timeout : float, default 3.0
        Seconds to wait for the master's answer.
    anonymous : bool, default False
        Append a random suffix to the node's name (several ctxmem processes on one master).

    Returns
    -------
    str
        The node's full name (``/ctxmem``).

    Raises
    ------
    MissingDependencyError
        ROS 1's Python packages are not installed (the message gives the apt command).
    RobotError
        No master answers, or this process already runs a node of another name or master.
    ValidationError
        A bad argument.
    """
    global _node
    owner = "connect"
    uri = _master_uri(master_uri, owner)
    if not isinstance(node_name, str) or not node_name.strip() or "/" in node_name:
        raise ValidationError(must("node_name", owner, "a non-blank name without '/'", node_name))
    ros = _ros()
    with _node_lock:
        if _node is not None:
            if _node != (node_name, uri):
                raise RobotError(
                    f"This process already runs the ROS node {_node[0]!r} on {_node[1]}; "
                    f"a process has one node, so it cannot also start {node_name!r} on {uri}."
                )
            return str(ros.rospy.get_name())
        if ros.rospy.core.is_initialized():  # the program started its node itself
            _node = (node_name, uri)
            return str(ros.rospy.get_name())
        probe_master(uri, timeout)
        os.environ["ROS_MASTER_URI"] = uri
        with _ctxmem_logging_kept():
            ros.rospy.init_node(node_name, anonymous=bool(anonymous), disable_signals=True)
        _node = (node_name, uri)
        logger.info("ROS node %s started on %s", ros.rospy.get_name(), uri)
        return str(ros.rospy.get_name())


# -- the camera ----------------------------------------------------------------------------
class RosCamera:
    """A :class:`~ctxmem.robot.Camera` over a ``sensor_msgs/Image`` topic.

    The subscriber's callback only stores the latest message under a lock;
    :meth:`frame` converts it (:func:`image_to_array`). Call :func:`connect`
    first.

    Parameters
    ----------
    topic : str, default "/head_camera/rgb/image_raw"
    buff_size : int, default 64 MiB
        The subscriber's receive buffer: larger than a few images, so that the
        newest is never stuck behind older ones (``queue_size`` is 1).

    Notes
    -----
    A frame's timestamp is its header's stamp (when the image was taken);
    a message with a zero stamp gets the ROS time it was received.
    """

    def __init__(self, topic: str = DEFAULT_CAMERA_TOPIC, *, buff_size: int = 64 << 20) -> None:
        owner = "RosCamera"
        if not isinstance(topic, str) or not topic.strip():
            raise ValidationError(must("topic", owner, "a non-blank topic name", topic))
        buff_size = check_int(buff_size, "buff_size", owner, low=1 << 16)
        ros = _ros()
        self.topic = topic
        self._rospy = ros.rospy
        self._cond = threading.Condition()
        self._msg: Any = None
        self._received: datetime | None = None
        self._count = 0
        self._subscriber = ros.rospy.Subscriber(
            topic, ros.Image, self._on_image, queue_size=1, buff_size=buff_size
        )

    def _on_image(self, msg: Any) -> None:
        received = _stamp_to_datetime(self._rospy.get_rostime()) or datetime.now(UTC)
        with self._cond:
            self._msg, self._received = msg, received
            self._count += 1
            self._cond.notify_all()

    def _newer_than(self, count: int) -> Callable[[], bool]:
        return lambda: self._count > count

    @property
    def received(self) -> int:
        """How many images arrived so far."""
        with self._cond:
            return self._count

    def frame(self, timeout: float) -> Frame | None:
        """The first image taken after this call, or ``None`` after ``timeout`` seconds.

        An image counts when it arrives after the call and its stamp is not
        earlier than the call (ROS time): one taken before and still in flight
        is skipped. When only such images came within ``timeout``, the newest
        is returned, so its stamp tells the patrol loop it is old (this
        happens for every frame when the camera's clock runs behind this
        computer's: keep the robot's clocks in sync).

        Raises
        ------
        ValidationError, ShapeError
            The image's encoding or sizes cannot be read (:func:`image_to_array`).
        """
        timeout = check_number(timeout, "timeout", "RosCamera.frame", low=0.0)
        called = _stamp_to_datetime(self._rospy.get_rostime())
        deadline = time.monotonic() + timeout
        with self._cond:
            seen = self._count
            msg: Any = None
            received: datetime | None = None
            while True:
                left = deadline - time.monotonic()
                if not self._cond.wait_for(self._newer_than(seen), max(left, 0.0)):
                    break
                seen = self._count
                msg, received = self._msg, self._received
                stamp = _stamp_to_datetime(getattr(getattr(msg, "header", None), "stamp", None))
                if stamp is None or called is None or stamp >= called:
                    break
        if msg is None or received is None:
            return None
        image = image_to_array(msg)
        stamp = _stamp_to_datetime(getattr(getattr(msg, "header", None), "stamp", None))
        return Frame(image, received if stamp is None else stamp)

    def close(self) -> None:
        """Unsubscribe."""
        self._subscriber.unregister()


# -- navigation ----------------------------------------------------------------------------
class MoveBaseNavigator:
    """A :class:`~ctxmem.robot.Navigator` over ``move_base``, with manual control over ``/cmd_vel``.

    ``go_to(context)`` sends the context's named pose as a ``MoveBaseGoal``
    and waits for the result: ``True`` when the goal succeeded; ``False``,
    logged, when it was aborted, rejected or preempted, when no action server
    answered within ``server_timeout``, or after ``timeout`` seconds (the
    goal is then cancelled). ``stop()`` cancels every goal and sends a zero
    velocity; ``drive`` publishes a ``geometry_msgs/Twist``. Call
    :func:`connect` first.

    Parameters
    ----------
    poses : mapping of str to Pose, or path
        Each context's pose, or a poses file (:func:`~ctxmem.robot.load_poses`).
    action : str, default "move_base"
        The action server's name.
    cmd_vel : str, default "/cmd_vel"
        The velocity topic for :meth:`drive` and :meth:`stop`.
    timeout : float, default 120.0
        Seconds a goal may take.
    server_timeout : float, default 5.0
        Seconds to wait for the action server before a goal.
    """

    def __init__(
        self,
        poses: Mapping[str, Pose] | str | os.PathLike[str],
        *,
        action: str = "move_base",
        cmd_vel: str = "/cmd_vel",
        timeout: float = 120.0,
        server_timeout: float = 5.0,
    ) -> None:
        owner = "MoveBaseNavigator"
        if isinstance(poses, str | os.PathLike):
            poses = load_poses(Path(os.fspath(poses)))
        if not isinstance(poses, Mapping) or not poses:
            raise ValidationError(must("poses", owner, "a mapping of contexts to Poses", poses))
        for name, pose in poses.items():
            if not isinstance(pose, Pose):
                raise ValidationError(must(f"poses.{name}", owner, "a Pose", pose))
        for name, value in (("action", action), ("cmd_vel", cmd_vel)):
            if not isinstance(value, str) or not value.strip():
                raise ValidationError(must(name, owner, "a non-blank name", value))
        self.timeout = check_number(timeout, "timeout", owner, low=0.0, low_inclusive=False)
        self.server_timeout = check_number(
            server_timeout, "server_timeout", owner, low=0.0, low_inclusive=False
        )
        ros = _ros()
        self.poses = dict(poses)
        self._ros = ros
        self._client = ros.actionlib.SimpleActionClient(action, ros.move_base.MoveBaseAction)
        self._cmd_vel = ros.rospy.Publisher(cmd_vel, ros.geometry.Twist, queue_size=1)
        self.action = action

    def _goal(self, pose: Pose) -> Any:
        goal = self._ros.move_base.MoveBaseGoal()
        target = goal.target_pose
        target.header.frame_id = pose.frame
        target.header.stamp = self._ros.rospy.Time.now()
        target.pose.position.x = pose.x
        target.pose.position.y = pose.y
        target.pose.orientation.z = math.sin(pose.yaw / 2.0)  # a turn of yaw about z
        target.pose.orientation.w = math.cos(pose.yaw / 2.0)
        return goal

    def go_to(self, context: str) -> bool:
        """Drive to ``context``'s pose; whether the robot arrived.

        Raises
        ------
        UnknownContextError
            ``context`` has no pose.
        """
        if context not in self.poses:
            shown = ", ".join(repr(c) for c in self.poses)
            raise UnknownContextError(
                must("context", "MoveBaseNavigator.go_to", f"one of {{{shown}}}", context)
            )
        duration = self._ros.rospy.Duration
        if not self._client.wait_for_server(duration.from_sec(self.server_timeout)):
            logger.warning(
                "no %r action server within %g s; not going to %r",
                self.action,
                self.server_timeout,
                context,
            )
            return False
        self._client.send_goal(self._goal(self.poses[context]))
        if not self._client.wait_for_result(duration.from_sec(self.timeout)):
            self._client.cancel_goal()
            logger.warning("going to %r took over %g s; goal cancelled", context, self.timeout)
            return False
        state = self._client.get_state()
        if state == _SUCCEEDED:
            return True
        logger.warning(
            "going to %r ended %s: %s",
            context,
            _GOAL_STATES.get(state, f"in state {state}"),
            self._client.get_goal_status_text() or "no reason given",
        )
        return False

    def drive(self, linear: float, angular: float) -> None:
        """Publish a velocity: ``linear`` m/s forward, ``angular`` rad/s about z."""
        owner = "MoveBaseNavigator.drive"
        lin = check_number(linear, "linear", owner)
        ang = check_number(angular, "angular", owner)
        twist = self._ros.geometry.Twist()
        twist.linear.x = lin
        twist.angular.z = ang
        self._cmd_vel.publish(twist)

    def stop(self) -> None:
        """Cancel every ``move_base`` goal and publish a zero velocity."""
        self._client.cancel_all_goals()
        self._cmd_vel.publish(self._ros.geometry.Twist())

    def __repr__(self) -> str:
        return f"MoveBaseNavigator(contexts={sorted(self.poses)}, action={self.action!r})"
