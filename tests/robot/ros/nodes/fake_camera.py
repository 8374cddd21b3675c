"""A fake head camera: publishes, as bgr8 images with padded rows, what the fake robot sees.

The world lives in ROS parameters the test sets: ``/fake_world/vocabulary`` (every object,
in column order), ``/fake_world/objects`` (each context's objects) and ``/fake_robot/at``
(where the robot stands; ``""`` while it moves, set by the fake move_base). Column ``i``
of an image is pure red when object ``i`` is where the robot stands, black otherwise.

Usage: python fake_camera.py TOPIC
"""

from __future__ import annotations

import sys

import rospy
from sensor_msgs.msg import Image

PADDING = 5  # bytes at the end of each row: the reader must honour ``step``
HEIGHT = 2


def render(vocabulary: list[str], present: list[str]) -> bytes:
    row = bytearray()
    for name in vocabulary:
        row += bytes((0, 0, 255)) if name in present else bytes((0, 0, 0))  # B, G, R
    row += bytes(PADDING)
    return bytes(row) * HEIGHT


def main() -> None:
    topic = sys.argv[1]
    rospy.init_node("fake_camera")
    pub = rospy.Publisher(topic, Image, queue_size=1)
    rate = rospy.Rate(30)
    while not rospy.is_shutdown():
        stamp = rospy.Time.now()  # before reading the world: the content is at least this new
        vocabulary = list(rospy.get_param("/fake_world/vocabulary", []))
        if vocabulary:
            at = rospy.get_param("/fake_robot/at", "")
            objects = rospy.get_param("/fake_world/objects", {})
            present = list(objects.get(at, [])) if at else []
            msg = Image()
            msg.header.stamp = stamp
            msg.header.frame_id = "head_camera_rgb_optical_frame"
            msg.height, msg.width = HEIGHT, len(vocabulary)
            msg.encoding = "bgr8"
            msg.is_bigendian = 0
            msg.step = 3 * len(vocabulary) + PADDING
            msg.data = render(vocabulary, present)
            pub.publish(msg)
        rate.sleep()


if __name__ == "__main__":
    main()
