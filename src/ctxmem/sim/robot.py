"""The simulated robot: drives a :class:`~ctxmem.household.GroceryReminder` end to end.

The robot holds a *camera* (a callable ``camera(context) -> detections``), a
patrol policy and the reminder — and nothing else. It has no reference to
the simulated world: whatever it knows about the household came through the
camera's noisy detections, exactly as on a real robot. The runner
(:mod:`ctxmem.sim.runner`) owns the world, builds the camera on top of it
and scores the robot's reports against the truth afterwards.

What the robot does, in the paper's order:

1. **teaching**: ``views_per_context`` camera views of every context the user
   names (patrolled and storage), then LTCM learning (SUSTAIN);
2. **each day**: ``visits_per_day`` visits, each to the context the patrol
   policy chooses from the robot's own knowledge, each view observed;
3. **end of day**: :meth:`GroceryReminder.end_day`, with the storage camera as
   ``look`` so the robot checks storage for spares when it reports;
4. **end of week**: hand over the list (and the comparison with the user's
   list when the user uploads one); after shopping, ``reset()``.

Teaching happens once, before the first week: the household's layout does
not change between weeks (each week starts again from the initial layout),
so the robot keeps what it learned and only empties its short-term memory
and list after shopping.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from ctxmem.encoding import Detection
from ctxmem.household import GroceryReminder
from ctxmem.patrol import PatrolPolicy
from ctxmem.predict import MissingReport

__all__ = ["Camera", "SimulatedRobot"]

#: What the robot's camera gives for a view of a context.
Camera = Callable[[str], Sequence[Detection]]


class SimulatedRobot:
    """A robot that only sees through its camera.

    Parameters
    ----------
    reminder : GroceryReminder
        The runtime under test (a fresh, untaught one).
    camera : callable
        ``camera(context)`` returns the detections of one view of ``context``.
    patrol : PatrolPolicy
        Chooses each visit's context from the robot's knowledge.
    rng : numpy.random.Generator
        Handed to the patrol policy (its only source of randomness).
    storage_camera : callable, optional
        The camera used when the robot looks into a storage context at report
        time (default: ``camera``); separate so its noise can be counted apart.

    Attributes
    ----------
    visits : list of (int, str)
        Every patrol visit so far: (logical day, context).
    """

    def __init__(
        self,
        reminder: GroceryReminder,
        camera: Camera,
        patrol: PatrolPolicy,
        rng: np.random.Generator,
        storage_camera: Camera | None = None,
    ) -> None:
        self.reminder = reminder
        self.camera = camera
        self.patrol = patrol
        self.rng = rng
        self.storage_camera = storage_camera if storage_camera is not None else camera
        self.visits: list[tuple[int, str]] = []

    def teach(
        self, contexts: Sequence[str], views_per_context: int, camera: Camera | None = None
    ) -> None:
        """The user's teaching session: views of each named context, then learning.

        ``camera`` defaults to the patrol camera (the runner passes one with
        its own noise stream, so teaching and patrol noise are counted apart).
        """
        cam = self.camera if camera is None else camera
        for context in contexts:
            for _ in range(views_per_context):
                self.reminder.teach(context, cam(context))
        self.reminder.learn_contexts()

    def patrol_day(self, day: int, visits: int) -> list[str]:
        """Spend the day's ``visits``; returns the contexts visited, in order."""
        seen: list[str] = []
        for v in range(visits):
            context = self.patrol.next_context(self.reminder, day, visits - v, self.rng)
            self.reminder.observe(self.camera(context), context, day)
            self.visits.append((day, context))
            seen.append(context)
        return seen

    def end_day(self, day: int) -> MissingReport | None:
        """Close ``day``; the report when the short-term memory was processed."""
        look = self.storage_camera if self.reminder.storage_contexts else None
        return self.reminder.end_day(day, look=look)

    def hand_over(self, user_list: Sequence[str] | None = None) -> tuple[str, ...] | None:
        """The end of the week: the robot's suggestions against ``user_list`` (if any)."""
        return None if user_list is None else self.reminder.compare(user_list)

    def after_shopping(self) -> None:
        """The user shopped: empty the list and the short-term memory."""
        self.reminder.reset()
