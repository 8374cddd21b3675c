"""The simulated robot and the runner: experiments run, seeds repeat, the robot never peeks."""

from __future__ import annotations

import ast
import inspect
import json
from collections.abc import Sequence
from typing import Any

import numpy as np
import pytest

import ctxmem.sim.robot as robot_module
from ctxmem.encoding import Detection
from ctxmem.exceptions import ScenarioError, ValidationError
from ctxmem.reasoning.patrol import PATROL_POLICIES
from ctxmem.runtime import GroceryReminder
from ctxmem.sim.noise import NoiseCounts
from ctxmem.sim.runner import (
    logical_day,
    run_experiment,
    run_scenario,
    run_seeds,
    summarise,
)
from ctxmem.sim.scenario import NOISE_PRESETS, Perception, builtin_scenario
from ctxmem.sim.world import World

from .test_world import EXPECTED


@pytest.mark.parametrize("n", [1, 2, 3])
def test_each_experiment_runs_and_scores_against_protocol_truth(n: int) -> None:
    r = run_experiment(n, seed=3)
    s = builtin_scenario(n)
    assert len(r.weeks) == s.weeks
    assert [(rep.week, rep.day) for rep in r.reports] == [
        (w, d) for w in range(1, s.weeks + 1) for d in (2, 4, 6)
    ]
    for w, (missing, stored) in zip(r.weeks, EXPECTED[n], strict=True):
        assert set(w.truth_missing) == missing and set(w.truth_in_storage) == stored
        assert w.day == 6
        last = [rep for rep in r.reports if rep.week == w.week][-1]
        assert last.missing == w.missing and last.truth_missing == w.truth_missing
        assert set(w.score.tp) == set(w.missing) & missing
        assert set(w.score.fn) == missing - set(w.missing)
    t = r.totals
    assert t.tp == sum(len(w.score.tp) for w in r.weeks)
    assert t.tp + t.fn == sum(len(m) for m, _ in EXPECTED[n])
    assert r.noise["patrol"].views == 3 * 6 * s.weeks
    assert r.noise["teaching"].views == 5 * len(s.all_contexts)
    assert len(r.visits) == 3 * 6 * s.weeks
    assert all(c in s.patrolled for _, _, c in r.visits)


def test_reports_truth_mid_week_follows_the_events() -> None:
    r = run_experiment(1, seed=0)
    day2 = r.reports[0]
    assert (day2.week, day2.day, day2.truth_missing) == (1, 2, ("cereal",))
    assert r.reports[1].truth_missing == ("cereal",)


def test_storage_is_looked_into_only_in_experiment_3() -> None:
    assert run_experiment(1, seed=0).noise["storage"].views == 0
    r = run_experiment(3, seed=0)
    assert r.noise["storage"].views > 0  # one look per report with items


def test_seeds_make_runs_reproducible() -> None:
    a = run_experiment(2, seed=11).to_dict()
    b = run_experiment(2, seed=11).to_dict()
    assert a == b
    c = run_experiment(2, seed=12).to_dict()
    assert a["reports"] != c["reports"] or a["noise"] != c["noise"]


def test_run_seeds_in_processes_equals_serial() -> None:
    serial = run_seeds(1, range(4), workers=1)
    parallel = run_seeds(1, range(4), workers=2)
    assert [r.to_dict() for r in serial] == [r.to_dict() for r in parallel]
    assert [r.seed for r in serial] == [0, 1, 2, 3]


def test_json_is_plain_json() -> None:
    doc = run_experiment(3, seed=0).to_dict()
    assert json.loads(json.dumps(doc)) == doc
    assert set(doc["totals"]) >= {"tp", "fp", "fn", "precision", "recall", "f1"}


def test_overrides() -> None:
    r = run_experiment(1, seed=0, stcm_days=3, visits_per_day=5, noise="counted", patrol="cyclic")
    assert r.scenario.stcm_days == 3 and r.scenario.visits_per_day == 5
    assert r.scenario.perception == NOISE_PRESETS["counted"]
    assert [(x.week, x.day) for x in r.reports][:2] == [(1, 3), (1, 6)]
    assert r.noise["patrol"].views == 5 * 18
    r = run_experiment(
        1, seed=0, perception={"miss": 0.0, "confuse": 0.0, "spurious_per_visit": 0.0}
    )
    assert r.noise["patrol"].errors == 0
    with pytest.raises(ValidationError, match="'colour'"):
        run_experiment(1, colour=True)
    with pytest.raises(ValidationError, match="'noise'.*'loud'"):
        run_experiment(1, noise="loud")
    with pytest.raises(ValidationError, match="'reasoner'.*'oracle'"):
        run_experiment(1, reasoner="oracle")
    with pytest.raises(ValidationError, match="'patrol'.*'greedy'"):
        run_experiment(1, patrol="greedy")
    with pytest.raises(ScenarioError, match="'stcm_days'"):
        run_experiment(1, stcm_days=0)
    with pytest.raises(ValidationError, match="'seed'"):
        run_experiment(1, seed=-1)


def test_logical_days_align_every_week_to_the_window() -> None:
    s = builtin_scenario(1)
    assert [logical_day(s, w, 1) for w in (1, 2, 3)] == [1, 7, 13]
    s4 = s.replace(stcm_days=4)
    assert [logical_day(s4, w, 1) for w in (1, 2, 3)] == [1, 9, 17]
    r = run_scenario(s4, 0)
    assert [(x.week, x.day) for x in r.reports] == [(1, 4), (2, 4), (3, 4)]
    # the list handed over at the end of the week is the day-4 list, scored against day 6's truth
    assert all(w.day == 4 for w in r.weeks)
    assert set(r.weeks[0].truth_missing) == {"banana", "cereal", "milk"}
    slide = run_scenario(s.replace(window="sliding"), 0)
    assert [x.day for x in slide.reports if x.week == 1] == [1, 2, 3, 4, 5, 6]


def test_user_list_is_compared_at_its_week() -> None:
    r = run_experiment(1, seed=5)
    assert r.weeks[0].suggestions is None and r.weeks[2].user_list == ("banana", "mouse")
    w3 = r.weeks[2]
    assert w3.suggestions is not None
    assert set(w3.suggestions) == set(w3.missing) - {"banana", "mouse"}


def test_summary_over_seeds() -> None:
    results = run_seeds(1, range(5))
    s = summarise(results)
    assert s.seeds == (0, 1, 2, 3, 4) and len(s.weeks) == 3
    f1s = [r.totals.f1 for r in results]
    assert s.total["f1"].mean == pytest.approx(float(np.mean(f1s)))
    assert s.total["f1"].n == 5
    assert json.loads(json.dumps(s.to_dict()))["total"]["recall"]["n"] == 5
    with pytest.raises(ValidationError):
        summarise([])
    with pytest.raises(ValidationError, match="one scenario"):
        summarise([results[0], run_experiment(3, seed=0)])


# -- the robot decides from detections only ------------------------------------------------


class Scripted:
    """Perception that ignores the world: a fixed stream of detections per view."""

    def __init__(self, params: Perception, labels: Sequence[str], rng: np.random.Generator) -> None:
        self.labels = tuple(labels)
        self.rng = np.random.default_rng(int(rng.integers(1 << 30)))
        self.counts = NoiseCounts()

    def view(self, objects: Sequence[str]) -> list[Detection]:
        self.counts.views += 1
        keep = self.rng.random(len(self.labels)) < 0.6
        return [Detection(lab) for lab, k in zip(self.labels, keep, strict=True) if k]


def test_decisions_depend_on_detections_only() -> None:
    """Two households with different events but the same detections: the same reports."""
    s = builtin_scenario(1)
    other = s.replace(events=(), user_list=None)  # nothing ever goes missing
    a = run_scenario(s, 4, perceiver=Scripted)
    b = run_scenario(other, 4, perceiver=Scripted)
    assert [(r.missing, r.in_storage) for r in a.reports] == [
        (r.missing, r.in_storage) for r in b.reports
    ]
    assert a.visits == b.visits
    assert [r.truth_missing for r in a.reports] != [r.truth_missing for r in b.reports]


def test_the_patrol_policy_sees_only_the_robot() -> None:
    seen: list[tuple[Any, ...]] = []

    class Spy:
        name = "spy"

        def next_context(
            self, reminder: Any, day: int, visits_left: int, rng: np.random.Generator
        ) -> str:
            seen.append((reminder, day, visits_left, rng))
            return reminder.patrolled_contexts[0]

    PATROL_POLICIES["spy"] = Spy
    try:
        r = run_experiment(3, seed=0, patrol="spy")
    finally:
        del PATROL_POLICIES["spy"]
    assert len(seen) == 18
    for reminder, day, left, rng in seen:
        assert isinstance(reminder, GroceryReminder)
        assert isinstance(day, int) and 1 <= left <= 3
        assert isinstance(rng, np.random.Generator)
    assert [left for _, _, left, _ in seen[:3]] == [3, 2, 1]
    assert {c for _, _, c in r.visits} == {"home_office"}


class SpyReminder(GroceryReminder):
    """Records every argument the robot hands the runtime."""

    def __init__(self, **kw: Any) -> None:
        super().__init__(**kw)
        self.inputs: list[Any] = []

    def teach(self, context: str, detections: Sequence[Detection], **kw: Any) -> None:
        self.inputs.append(("teach", context, list(detections)))
        super().teach(context, detections, **kw)

    def observe(self, detections: Sequence[Detection], context: str, day: int) -> None:
        self.inputs.append(("observe", context, list(detections)))
        super().observe(detections, context, day)


def test_the_reminder_receives_detections_only() -> None:
    s = builtin_scenario(3)
    spy = SpyReminder(storage=s.storage_contexts)
    run_scenario(s, 0, reminder=spy)
    assert spy.inputs
    for _, context, dets in spy.inputs:
        assert isinstance(context, str)
        assert all(type(d) is Detection for d in dets)


def test_the_robot_module_has_no_way_to_the_world() -> None:
    tree = ast.parse(inspect.getsource(robot_module))
    imported = {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module} | {
        a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names
    }
    assert not any("world" in m or "scenario" in m or "noise" in m for m in imported)
    assert "World" not in vars(robot_module)
    assert World.__module__ == "ctxmem.sim.world"


def test_bad_perception_override() -> None:
    with pytest.raises(ValidationError, match="'perception'.*'mis'"):
        run_experiment(1, perception={"mis": 0.1})
    with pytest.raises(ScenarioError, match="'miss'"):
        run_experiment(1, perception={"miss": 2.0})


def test_check_within_is_a_setting_of_the_scenario_and_of_a_run() -> None:
    """0 is the paper's list (nothing kept apart); the default keeps apart the items of
    places the random patrol did not visit in the window; a bad value names the key."""
    from ctxmem.exceptions import ScenarioError
    from ctxmem.sim.scenario import scenario_from_dict

    paper = run_experiment(1, seed=0, check_within=0)
    assert paper.settings()["check_within"] == 0
    default = run_experiment(1, seed=0)
    assert default.settings()["check_within"] is None
    listed = sum(len(r.missing) for r in paper.reports)
    assert sum(len(r.missing) for r in default.reports) < listed
    d = builtin_scenario(1).to_dict() | {"check_within": 0}
    assert scenario_from_dict(d).check_within == 0
    with pytest.raises(ScenarioError, match="'check_within'"):
        scenario_from_dict(d | {"check_within": -1})
