"""What the GUI does, without HTTP: one durable reminder, its robot, its events.

A :class:`Backend` holds one durable :class:`~ctxmem.runtime.GroceryReminder` and does
everything the REST API offers (``ctxmem.gui.app`` only translates HTTP):

- :class:`DatabaseBackend` serves the database a patrol (``ctxmem run``) may be
  writing at the same time. A background thread applies what other processes
  recorded every half second, so the page shows it within a second or two. A
  robot (:class:`~ctxmem.robot.runtime.RobotConnection`) is optional: without
  one, teaching needs an uploaded photo and the robot's buttons are disabled.
- :class:`DemoBackend` is the paper's Exp. 1 household from the simulator
  (:mod:`ctxmem.sim`: its scenario, world, noise model and simulated robot, the
  real patrol loop), in a database of its own in a temporary folder, taught and
  learned at start. Each patrol visit's camera view is drawn as a picture
  (:func:`ctxmem.gui.render.render_view`); :meth:`DemoBackend.next_visit` and
  :meth:`DemoBackend.next_day` move the simulation on.

Both are thread-safe (one lock around the reminder) and publish what changes on
an :class:`EventBus`, which ``GET /api/events`` streams to each page.

This module gathers the backends' public names; each lives in a module of its own:
:mod:`ctxmem.gui.events` (the event bus), :mod:`ctxmem.gui.base` (the
:class:`Backend` base, its limits and :class:`BusyError`), :mod:`ctxmem.gui.database`
and :mod:`ctxmem.gui.demo` (whose docstring shows the demo at work).
"""

from __future__ import annotations

from ctxmem.gui import base, events
from ctxmem.gui.base import *  # noqa: F403  # the Backend base, its limits, BusyError
from ctxmem.gui.database import DatabaseBackend
from ctxmem.gui.demo import DemoBackend
from ctxmem.gui.events import *  # noqa: F403  # the event bus

__all__ = [*base.__all__, "DatabaseBackend", "DemoBackend", *events.__all__]
