"""The fake household the ROS tests set up, and the perception that reads the fake camera.

``perceive`` is what ``ctxmem teach|patrol|run --perceiver fake_world:perceive`` loads
(with this folder on ``PYTHONPATH``): column ``i`` of a frame pure red means object ``i``
of :data:`VOCABULARY` is where the robot stands (the code of ``fake_camera.py``).
"""

from __future__ import annotations

from ctxmem.encoding import Detection
from ctxmem.robot import Frame

HOUSE = {
    "kitchen": ["milk", "apple", "cereal"],
    "home_office": ["book", "stapler"],
    "dining_area": ["plate"],
    "storage_space": ["cereal"],
}
VOCABULARY = sorted({o for objects in HOUSE.values() for o in objects})


def perceive(frame: Frame) -> list[Detection]:
    """The objects whose column of ``frame`` is pure red."""
    red = frame.image[0, :, 0]
    other = frame.image[0, :, 1:].max(axis=1)
    return [
        Detection(VOCABULARY[i], 0.9)
        for i in range(min(len(VOCABULARY), frame.image.shape[1]))
        if red[i] == 255 and other[i] == 0
    ]
