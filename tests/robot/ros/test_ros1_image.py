"""The ROS 1 binding without ROS: images from hand-built messages, and the late import."""

from __future__ import annotations

import importlib.util
import socket
import subprocess
import sys
import sysconfig
from datetime import UTC, datetime
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from tests.fresh_python import imported

from ctxmem.exceptions import MissingDependencyError, RobotError, ShapeError, ValidationError
from ctxmem.robot import Frame, Pose
from ctxmem.robot.ros1 import (
    APT_COMMAND,
    DEBIAN_PACKAGES,
    ENCODINGS,
    LINKS_FOLDER,
    MoveBaseNavigator,
    RosCamera,
    image_to_array,
    link_commands,
    probe_master,
)

# The channel order each encoding stores, and whether it has alpha (written independently of
# the module's table, so a wrong entry there fails here).
LAYOUT = {
    "rgb8": ("rgb", 1),
    "bgr8": ("bgr", 1),
    "rgba8": ("rgba", 1),
    "bgra8": ("bgra", 1),
    "mono8": ("m", 1),
    "rgb16": ("rgb", 2),
    "bgr16": ("bgr", 2),
    "rgba16": ("rgba", 2),
    "bgra16": ("bgra", 2),
    "mono16": ("m", 2),
}


def message(height: int, width: int, encoding: str, data: Any, step: int, big: int = 0) -> Any:
    return SimpleNamespace(
        height=height, width=width, encoding=encoding, is_bigendian=big, step=step, data=data
    )


def encode(rgb: np.ndarray, encoding: str, padding: int, big: bool, low: int) -> Any:
    """``rgb`` as a message of ``encoding``; 16-bit channels get ``low`` as their low byte."""
    order, depth = LAYOUT[encoding]
    h, w, _ = rgb.shape
    if order == "m":
        rgb = np.repeat(rgb[:, :, :1], 3, axis=2)  # grey: the expected image repeats it
        planes = [rgb[:, :, 0]]
    else:
        alpha = np.full((h, w), 77, np.uint8)
        planes = [
            {"r": rgb[:, :, 0], "g": rgb[:, :, 1], "b": rgb[:, :, 2], "a": alpha}[c] for c in order
        ]
    pixels = np.stack(planes, axis=2)
    if depth == 2:
        wide = pixels.astype(np.uint16) * 256 + low
        raw = wide.astype(">u2" if big else "<u2").view(np.uint8).reshape(h, -1)
    else:
        raw = pixels.reshape(h, -1)
    rows = np.concatenate([raw, np.full((h, padding), 0xEE, np.uint8)], axis=1)
    return message(h, w, encoding, rows.tobytes(), rows.shape[1], int(big)), rgb


def test_the_encodings_are_the_documented_ones() -> None:
    assert set(ENCODINGS) == set(LAYOUT)


@given(
    rgb=hnp.arrays(
        np.uint8,
        hnp.array_shapes(min_dims=3, max_dims=3, max_side=6).map(lambda s: (s[0], s[1], 3)),
    ),
    encoding=st.sampled_from(sorted(LAYOUT)),
    padding=st.integers(0, 9),
    big=st.booleans(),
    low=st.integers(0, 255),
)
def test_every_encoding_padding_and_byte_order_reads_back_as_rgb(
    rgb: np.ndarray, encoding: str, padding: int, big: bool, low: int
) -> None:
    msg, expected = encode(rgb, encoding, padding, big, low)
    image = image_to_array(msg)
    assert image.dtype == np.uint8
    assert image.shape == expected.shape
    np.testing.assert_array_equal(image, expected)
    Frame(image, datetime.now(UTC))  # what a camera hands the patrol loop


def test_a_hand_built_bgr8_image_with_padded_rows() -> None:
    # 2 x 2 pixels, 3 bytes of padding per row: blue, green / red, white.
    data = bytes([255, 0, 0, 0, 255, 0, 9, 9, 9, 0, 0, 255, 255, 255, 255, 9, 9, 9])
    image = image_to_array(message(2, 2, "bgr8", data, 9))
    assert image.tolist() == [[[0, 0, 255], [0, 255, 0]], [[255, 0, 0], [255, 255, 255]]]
    assert image.flags.writeable  # a copy, not a view of the message's bytes


def test_sixteen_bit_channels_honour_the_byte_order() -> None:
    data = bytes([0x12, 0x34])
    assert image_to_array(message(1, 1, "mono16", data, 2, big=1)).tolist() == [[[0x12] * 3]]
    assert image_to_array(message(1, 1, "mono16", data, 2, big=0)).tolist() == [[[0x34] * 3]]


def test_alpha_is_dropped_and_grey_repeated() -> None:
    assert image_to_array(message(1, 1, "rgba8", bytes([1, 2, 3, 4]), 4)).tolist() == [[[1, 2, 3]]]
    assert image_to_array(message(1, 1, "bgra8", bytes([1, 2, 3, 4]), 4)).tolist() == [[[3, 2, 1]]]
    assert image_to_array(message(1, 2, "mono8", [7, 200], 2)).tolist() == [
        [[7, 7, 7], [200, 200, 200]]
    ]


@pytest.mark.parametrize("encoding", ["yuv422", "32FC1", "bayer_rggb8", "", None, 3])
def test_an_unknown_encoding_is_refused(encoding: Any) -> None:
    with pytest.raises(ValidationError, match="'encoding' parameter of the image message must be"):
        image_to_array(message(1, 1, encoding, bytes(3), 3))


@pytest.mark.parametrize(
    ("height", "width", "step", "size", "name"),
    [
        (2, 2, 6, 11, "data"),  # a byte short
        (2, 2, 6, 13, "data"),  # a byte too many
        (2, 2, 5, 10, "step"),  # a row is 6 bytes
        (0, 2, 6, 0, "height"),
        (2, -1, 6, 12, "width"),
        (2, True, 6, 12, "width"),
        (2, 2, None, 12, "step"),
    ],
)
def test_sizes_that_disagree_are_refused(
    height: Any, width: Any, step: Any, size: int, name: str
) -> None:
    with pytest.raises(ShapeError, match=f"'{name}' parameter of the image message"):
        image_to_array(message(height, width, "rgb8", bytes(size), step))


def test_data_that_is_not_bytes_is_refused() -> None:
    with pytest.raises(ValidationError, match="'data' parameter of the image message must be"):
        image_to_array(message(1, 1, "rgb8", "abc", 3))


@pytest.mark.skipif(
    importlib.util.find_spec("sensor_msgs") is None, reason="sensor_msgs (ROS 1) is not installed"
)
def test_a_real_sensor_msgs_image() -> None:
    from sensor_msgs.msg import Image

    msg = Image(height=1, width=2, encoding="rgb8", is_bigendian=0, step=8)
    msg.data = bytes([1, 2, 3, 4, 5, 6, 0, 0])
    assert image_to_array(msg).tolist() == [[[1, 2, 3], [4, 5, 6]]]


# -- without ROS ---------------------------------------------------------------------------
def test_importing_the_robot_package_and_the_binding_imports_no_ros() -> None:
    code = "import ctxmem.robot, ctxmem.robot.ros1"
    assert imported(code, ("rospy", "actionlib", "genpy", "sensor_msgs")) == []


def test_without_ros_the_binding_names_the_apt_command(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "rospy", None)  # import rospy now raises ImportError
    with pytest.raises(MissingDependencyError, match="apt-get install") as info:
        RosCamera()
    assert APT_COMMAND in str(info.value)
    with pytest.raises(MissingDependencyError, match="rospy"):
        MoveBaseNavigator({"kitchen": Pose(0.0, 0.0, 0.0)})


def test_without_ros_the_hint_is_the_guides_recipe_for_this_environment(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.setitem(sys.modules, "rospy", None)
    with pytest.raises(MissingDependencyError) as info:
        RosCamera()
    message = str(info.value)
    assert "$VIRTUAL_ENV" not in message
    assert f"echo {DEBIAN_PACKAGES} >" not in message  # the .pth the guide forbids
    if sys.prefix == sys.base_prefix:
        assert "links" not in message  # Debian's own python3 sees the packages
        return
    commands = link_commands(sys.prefix, sysconfig.get_paths()["purelib"])
    assert message.endswith(commands)
    # the guide gives the same commands
    guide = (Path(__file__).parents[3] / "docs" / "robot.md").read_text(encoding="utf-8")
    for part in ('mkdir -p "$links"', f"for entry in {DEBIAN_PACKAGES}/*; do", 'ln -sf "$entry"'):
        assert part in guide and part in commands
    assert "*.dist-info | *.egg-info | *.pth | __pycache__) ;;" in guide
    # run in a stand-in environment, they link the modules and name the folder in a .pth
    venv = tmp_path / "venv"
    site = Path(str(sysconfig.get_paths()["purelib"]).replace(sys.prefix, str(venv), 1))
    site.mkdir(parents=True)
    subprocess.run(["bash", "-c", commands.replace(sys.prefix, str(venv))], check=True)
    links = venv / LINKS_FOLDER
    assert (site / f"{LINKS_FOLDER}.pth").read_text(encoding="utf-8").strip() == str(links)
    debian = Path(DEBIAN_PACKAGES)
    if debian.is_dir():
        linked = {p.name for p in links.iterdir()}
        assert linked and all(not n.endswith(("-info", ".pth")) for n in linked)
        assert all((links / n).resolve() == (debian / n).resolve() for n in linked)


def test_bad_arguments_are_refused_before_ros_is_needed() -> None:
    with pytest.raises(ValidationError, match="'topic' parameter of RosCamera"):
        RosCamera("")
    with pytest.raises(ValidationError, match="'poses' parameter of MoveBaseNavigator"):
        MoveBaseNavigator({})
    with pytest.raises(ValidationError, match="'master_uri' parameter of probe_master"):
        probe_master("localhost:11311")
    with pytest.raises(ValidationError, match="'timeout' parameter of probe_master"):
        probe_master("http://127.0.0.1:1", timeout=0)


def test_probing_a_port_where_no_master_listens_is_a_robot_error() -> None:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]  # closed again when the block ends: nothing listens
    with pytest.raises(RobotError, match=f"No ROS master answers at http://127.0.0.1:{port}"):
        probe_master(f"http://127.0.0.1:{port}", timeout=1.0)
