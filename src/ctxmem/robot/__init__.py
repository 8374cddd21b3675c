"""The robot runtime: logical days from the wall clock, and the patrol loop on a real robot.

Nothing here imports a middleware: ROS and other bindings attach through small
protocols (a camera, a navigator, a perceiver), so this package imports with
numpy alone.
"""

from __future__ import annotations

__all__: list[str] = []
