"""The simulated robot: drives a :class:`~ctxmem.runtime.GroceryReminder` end to end.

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

The robot is the real robot's patrol loop (:class:`ctxmem.robot.fetch_adapter.PatrolLoop`)
with a :class:`SimulatedNavigator` that arrives at once, a :class:`SimulatedCamera`
whose frames carry the simulated detections, and a perceiver that passes them
through: one implementation serves the robot and the simulator. Simulated time
starts at 2000-01-01 UTC and only moves when the loop waits for the camera to
settle or the camera takes a frame.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Sequence
from datetime import UTC, datetime, timedelta

import numpy as np

from ctxmem.encoding import Detection
from ctxmem.exceptions import IndistinguishablePlacesWarning
from ctxmem.predict import MissingReport
from ctxmem.reasoning.patrol import PatrolPolicy
from ctxmem.robot.fetch_adapter import Frame, PatrolLoop, teach_context
from ctxmem.runtime import GroceryReminder

__all__ = ["Camera", "SimulatedCamera", "SimulatedClock", "SimulatedNavigator", "SimulatedRobot"]

#: What the simulator's camera gives for a view of a context.
Camera = Callable[[str], Sequence[Detection]]

_BLANK = np.zeros((1, 1, 3), dtype=np.uint8)
_BLANK.flags.writeable = False


class SimulatedClock:
    """Simulated time: moves only when told to (``sleep``) or when a frame is taken."""

    def __init__(self, start: datetime = datetime(2000, 1, 1, tzinfo=UTC)) -> None:
        self.time = start

    def now(self) -> datetime:
        """The current simulated time."""
        return self.time

    def sleep(self, seconds: float) -> None:
        """Let ``seconds`` of simulated time pass (at once)."""
        self.time += timedelta(seconds=seconds)


class SimulatedNavigator:
    """Arrives at once wherever it is sent, and remembers where it is."""

    def __init__(self) -> None:
        self.context: str | None = None

    def go_to(self, context: str) -> bool:
        """Be at ``context``; always arrives."""
        self.context = context
        return True


class SimulatedCamera:
    """A camera whose frames carry ``view(context)`` of the navigator's context.

    Each frame is a blank 1 × 1 image one thirtieth of a second after the
    previous one, with the detections in :attr:`Frame.data`.
    """

    def __init__(self, view: Camera, navigator: SimulatedNavigator, clock: SimulatedClock) -> None:
        self.view = view
        self.navigator = navigator
        self.clock = clock

    def frame(self, timeout: float) -> Frame | None:
        """One frame of where the navigator is (``None`` before it went anywhere)."""
        if self.navigator.context is None:
            return None
        self.clock.sleep(1 / 30)
        return Frame(_BLANK, self.clock.now(), list(self.view(self.navigator.context)))


def pass_through(frame: Frame) -> list[Detection]:
    """The perceiver of simulated frames: the detections they carry."""
    return list(frame.data)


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
    loop : PatrolLoop
        The patrol loop the robot runs (one frame per visit, one second to settle).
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
        self.clock = SimulatedClock()
        self.navigator = SimulatedNavigator()
        self.loop = PatrolLoop(
            reminder,
            SimulatedCamera(self.camera, self.navigator, self.clock),
            self.navigator,
            pass_through,
            patrol,
            frames=1,
            settle=1.0,
            rng=rng,
            sleep=self.clock.sleep,
            now=self.clock.now,
            storage_camera=SimulatedCamera(self.storage_camera, self.navigator, self.clock),
        )

    def teach(
        self, contexts: Sequence[str], views_per_context: int, camera: Camera | None = None
    ) -> None:
        """The user's teaching session: views of each named context, then learning.

        ``camera`` defaults to the patrol camera (the runner passes one with
        its own noise stream, so teaching and patrol noise are counted apart).
        A view that shows nothing is taught as it is: the protocol's homes have
        places that hold no object when taught (the dining area), and a noisy
        camera may miss everything in one view.
        """
        cam = SimulatedCamera(self.camera if camera is None else camera, self.navigator, self.clock)
        for context in contexts:
            self.navigator.go_to(context)
            teach_context(
                self.reminder, cam, pass_through, context, views_per_context, allow_empty=True
            )
        with warnings.catch_warnings():  # the protocol's noise makes places alike by design
            warnings.simplefilter("ignore", IndistinguishablePlacesWarning)
            self.reminder.learn_contexts()

    def patrol_day(self, day: int, visits: int) -> list[str]:
        """Spend the day's ``visits``; returns the contexts visited, in order."""
        before = self.loop.open_day
        done = len(before.visited) if before is not None and before.day == day else 0
        seen = self.loop.patrol_day(day, visits).visited[done:]
        self.visits.extend((day, c) for c in seen)
        return list(seen)

    def end_day(self, day: int) -> MissingReport | None:
        """Close ``day``; the report when the short-term memory was processed."""
        return self.loop.end_day(day).report

    def hand_over(self, user_list: Sequence[str] | None = None) -> tuple[str, ...] | None:
        """The end of the week: the robot's suggestions against ``user_list`` (if any)."""
        return None if user_list is None else self.reminder.compare(user_list)

    def after_shopping(self) -> None:
        """The user shopped: empty the list and the short-term memory."""
        self.reminder.reset()
