"""The GUI's demo: :class:`DemoBackend`, the paper's Exp. 1 household, simulated.

Its scenario, world, noise model and simulated robot are the simulator's
(:mod:`ctxmem.sim`), with the real patrol loop, in a database of its own in a
temporary folder, taught and learned at start. Each patrol visit's camera view is
drawn as a picture (:func:`ctxmem.gui.render.render_view`);
:meth:`DemoBackend.next_visit` and :meth:`DemoBackend.next_day` move the
simulation on.

Examples
--------
>>> demo = DemoBackend(seed=0)
>>> demo.status()["learned"], demo.status()["contexts"]["patrolled"]
(True, ['home_office', 'kitchen', 'dining_area'])
>>> visit = demo.next_visit()
>>> visit["day"], visit["context"] in ("home_office", "kitchen", "dining_area")
(1, True)
>>> demo.close()
"""

from __future__ import annotations

import shutil
import tempfile
from collections.abc import Callable, Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from ctxmem._validation import check_int, must
from ctxmem.encoding import Detection
from ctxmem.exceptions import UnknownContextError
from ctxmem.gui.base import Backend, FixedPlacesError, Shot, list_document
from ctxmem.gui.render import render_view
from ctxmem.reasoning.patrol import make_patrol
from ctxmem.runtime import GroceryReminder
from ctxmem.sim.noise import NoiseModel
from ctxmem.sim.robot import SimulatedRobot
from ctxmem.sim.runner import _streams, apply_overrides, logical_day
from ctxmem.sim.scenario import builtin_scenario
from ctxmem.sim.world import World

__all__ = ["DemoBackend"]


class DemoBackend(Backend):
    """The paper's Exp. 1 household, simulated, with a simulated robot and pictures.

    The household, its events, the noise model and the robot are the simulator's
    (:func:`ctxmem.sim.builtin_scenario`, :class:`~ctxmem.sim.World`,
    :class:`~ctxmem.sim.NoiseModel`, :class:`~ctxmem.sim.SimulatedRobot`, seeded as
    :func:`~ctxmem.sim.run_experiment` seeds them), recorded in a database in a
    temporary folder that :meth:`close` deletes. At start the robot is taught
    every place and has learned them. Each week has the scenario's six days of
    three visits; after the sixth day the household shops (the world is
    restocked and the list emptied) and the scenario's weeks start over.

    Parameters
    ----------
    seed : int, default 0
        The simulator's seed.
    reasoner : str, default "probabilistic"
        The reasoner (``"product"`` is the paper's rule; the probabilistic one
        gives each item its P(gone)).
    perceiver : callable, optional
        For teaching from uploaded photos (the demo has none by default).
    poll_interval : float, default 0.5
    """

    mode = "demo"

    def __init__(
        self,
        seed: int = 0,
        *,
        reasoner: str = "probabilistic",
        perceiver: Any = None,
        poll_interval: float = 0.5,
    ) -> None:
        seed = check_int(seed, "seed", "DemoBackend", low=0)
        scenario = apply_overrides(builtin_scenario(1), reasoner=reasoner)
        # The simulator's own streams: with nothing else done, the demo's visits and
        # reports are those of run_experiment(1, seed, reasoner=reasoner).
        (g_teach, g_patrol_noise, g_storage, g_patrol), sustain_seed = _streams(seed)
        g_manual = np.random.default_rng(np.random.SeedSequence(seed).spawn(6)[5])
        labels = scenario.labels
        self.scenario = scenario
        self.seed = seed
        self.world = World(scenario)
        self._shot: Shot | None = None
        self._noise: dict[str, NoiseModel] = {
            name: NoiseModel(scenario.perception, labels, g)
            for name, g in (
                ("teaching", g_teach),
                ("patrol", g_patrol_noise),
                ("storage", g_storage),
                ("manual", g_manual),
            )
        }
        self._folder = Path(tempfile.mkdtemp(prefix="ctxmem-demo-"))
        try:
            reminder = GroceryReminder.open(
                self._folder / "demo.db",
                stcm_days=scenario.stcm_days,
                window=scenario.window,
                reasoner=scenario.reasoner,
                storage=scenario.storage_contexts,
                seed=sustain_seed,
            )
            self.robot = SimulatedRobot(
                reminder,
                self._camera("patrol"),
                make_patrol(scenario.patrol),
                g_patrol,
                storage_camera=self._camera("storage"),
            )
            self._shot_caption = "teaching"
            self.robot.teach(
                scenario.all_contexts, scenario.views_per_context, camera=self._camera("teaching")
            )
            shot = self._shot
            super().__init__(reminder, perceiver=perceiver, poll_interval=poll_interval)
            self._shot = shot
        except BaseException:
            shutil.rmtree(self._folder, ignore_errors=True)
            raise
        self.week = 1
        self.day_of_week = 0  # no day started yet
        self.visits_today = 0
        self._day_open = False
        self._speed = (0.0, 0.0)

    def close(self) -> None:
        """As :meth:`Backend.close`, and delete the demo's database."""
        super().close()
        shutil.rmtree(self._folder, ignore_errors=True)

    # -- the simulated camera ---------------------------------------------------------------
    def _camera(self, stream: str) -> Callable[[str], list[Detection]]:
        noise = self._noise[stream]

        def camera(context: str) -> list[Detection]:
            objects = self.world.objects(context)
            dets = noise.view(objects)
            self._show(context, objects, dets)
            return dets

        return camera

    def _show(self, context: str, objects: Sequence[str], dets: Sequence[Detection]) -> None:
        image = render_view(context, objects, dets, caption=self._shot_caption)
        self._shot = Shot(image, list(dets), context, datetime.now(UTC), "simulation", True)

    # -- the calendar -----------------------------------------------------------------------
    @property
    def logical_day(self) -> int | None:
        """The reminder's day number of the current simulated day (``None`` before day 1)."""
        if self.day_of_week == 0:
            return None
        return logical_day(self.scenario, self.week, self.day_of_week)

    def today(self) -> int | None:
        return self.logical_day

    def _demo_state(self) -> dict[str, Any]:
        user = self.scenario.user_list
        return {
            "scenario": self.scenario.name,
            "seed": self.seed,
            "week": self.week,
            "day": self.day_of_week,
            "visits_today": self.visits_today,
            "visits_per_day": self.scenario.visits_per_day,
            "days_per_week": self.scenario.days_per_week,
            "user_list": [] if user is None else list(user.items),
        }

    def _start_day(self) -> None:
        s = self.scenario
        if self.day_of_week >= s.days_per_week:  # the weekend: the household shops
            self.week += 1
            self.day_of_week = 0
            self.world.start_week()
            self.reminder.reset()
        self.day_of_week += 1
        self.visits_today = 0
        self._day_open = True
        self.world.start_day((self.week - 1) % s.weeks + 1, self.day_of_week)

    def _caption(self) -> str:
        return f"week {self.week} · day {self.day_of_week} · visit {self.visits_today + 1}"

    def _visit(self) -> dict[str, Any]:
        day = self.logical_day
        assert day is not None  # a day is open
        self._shot_caption = self._caption()
        seen = self.robot.patrol_day(day, 1)
        self.visits_today += 1
        context = seen[0] if seen else None
        labels = sorted({d.label for d in self._shot.detections}) if self._shot else []
        return {"day": day, "context": context, "labels": labels}

    def _close_day(self) -> dict[str, Any] | None:
        day = self.logical_day
        assert day is not None
        self._shot_caption = f"week {self.week} · day {self.day_of_week} · storage"
        report = self.robot.end_day(day)
        self._day_open = False
        if report is None:
            return None
        return list_document(report.day, report.missing, report.in_storage, report.unchecked)

    def next_visit(self) -> dict[str, Any]:
        """One patrol visit; a day whose visits are done is closed and the next begun.

        Returns
        -------
        dict
            ``day`` (the reminder's day), ``context``, ``labels`` (what was
            detected), ``week``, ``day_of_week``, ``visit`` and ``closed``: the
            report of the day closed first (``None`` when no day was closed or
            it had no report).
        """
        with self.lock:
            self._sync()
            closed: dict[str, Any] | None = None
            if self._day_open and self.visits_today >= self.scenario.visits_per_day:
                closed = self._close_day()
            if not self._day_open:
                self._start_day()
            out = self._visit()
            self._sync()
            self.events.publish("status", {"kind": "demo"})
            return {
                **out,
                "week": self.week,
                "day_of_week": self.day_of_week,
                "visit": self.visits_today,
                "closed": closed,
            }

    def next_day(self) -> dict[str, Any]:
        """The rest of the day's visits (a new day if none is open) and the end of the day.

        Returns
        -------
        dict
            ``day``, ``week``, ``day_of_week``, ``visits`` (each as
            :meth:`next_visit` gives it) and ``report`` (``None`` when the
            short-term memory was not due).
        """
        with self.lock:
            self._sync()
            if not self._day_open:
                self._start_day()
            visits = []
            while self.visits_today < self.scenario.visits_per_day:
                visits.append(self._visit())
            day = self.logical_day
            report = self._close_day()
            self._sync()
            self.events.publish("status", {"kind": "demo"})
            return {
                "day": day,
                "week": self.week,
                "day_of_week": self.day_of_week,
                "visits": visits,
                "report": report,
            }

    def _after_reset(self) -> None:
        self.world.start_week()  # the user shopped: everything is back in its place

    # -- teaching -----------------------------------------------------------------------------
    def _check_places_change(self, what: str) -> None:
        """The simulated home's places are fixed: the simulated robot patrols them."""
        raise FixedPlacesError(
            f"The demo cannot {what}: its places are the simulated home's. Start 'ctxmem "
            "serve --db FILE' to teach, forget and rename your own."
        )

    def _check_place(self, context: str) -> None:
        """Only the simulated home's places can be taught (the robot patrols what is taught)."""
        if context not in self.scenario.all_contexts:
            shown = ", ".join(self.scenario.all_contexts)
            raise UnknownContextError(
                must(
                    "name",
                    "POST /api/contexts/{name}/views",
                    f"a place of the simulated home ({shown})",
                    context,
                )
            )

    def _view_from_camera(self, context: str) -> tuple[list[Detection], Shot]:
        with self.lock:
            self.robot.navigator.go_to(context)
            self._shot_caption = "teaching"
            dets = self._camera("teaching")(context)
            assert self._shot is not None
            return dets, self._shot

    # -- the simulated robot ------------------------------------------------------------------
    def robot_state(self) -> dict[str, Any]:
        lin, ang = self._speed
        return {
            "connected": True,
            "can_move": True,
            "can_drive": True,
            "at": self.robot.navigator.context,
            "busy": lin != 0.0 or ang != 0.0,
            "linear": lin,
            "angular": ang,
        }

    def _robot_event(self) -> None:
        state = self.robot_state()
        self.events.publish("robot", {"at": state["at"], "busy": state["busy"]})

    def goto(self, context: str) -> dict[str, Any]:
        context = self._check_goto(context)
        with self.lock:
            self._speed = (0.0, 0.0)
            self.robot.navigator.go_to(context)
            self._shot_caption = "driven by hand"
            self._camera("manual")(context)
            self._robot_event()
            return {"arrived": True, "at": context}

    def drive(self, linear: float, angular: float) -> dict[str, Any]:
        lin, ang = self._check_speeds(linear, angular)
        with self.lock:
            self._speed = (lin, ang)
            self._robot_event()
        return {"ok": True}

    def stop(self) -> dict[str, Any]:
        with self.lock:
            self._speed = (0.0, 0.0)
            self._robot_event()
        return {"ok": True}
