"""The simulator's robot is the robot's patrol loop with a simulated camera and navigator."""

from __future__ import annotations

import hashlib
import json

import numpy as np
import pytest

from ctxmem.encoding import Detection
from ctxmem.reasoning import REASONERS, BeliefParams, ProbabilisticReasoner
from ctxmem.reasoning.patrol import CyclicPatrol
from ctxmem.robot import Frame, PatrolLoop
from ctxmem.runtime import GroceryReminder
from ctxmem.sim.robot import SimulatedCamera, SimulatedClock, SimulatedNavigator, SimulatedRobot
from ctxmem.sim.runner import RunResult, run_experiment

SCENE = {"kitchen": ["milk", "jam"], "office": ["pen"], "storage_space": ["jam"]}


def view(context: str) -> list[Detection]:
    return [Detection(i) for i in SCENE[context]]


def test_the_robot_runs_the_patrol_loop() -> None:
    calls: list[str] = []

    def camera(context: str) -> list[Detection]:
        calls.append(context)
        return view(context)

    robot = SimulatedRobot(
        GroceryReminder(stcm_days=1), camera, CyclicPatrol(), np.random.default_rng(0)
    )
    assert isinstance(robot.loop, PatrolLoop)
    robot.teach(list(SCENE), 2)
    assert calls == ["kitchen", "kitchen", "office", "office", "storage_space", "storage_space"]
    calls.clear()
    assert robot.patrol_day(1, 3) == ["kitchen", "office", "kitchen"]
    assert robot.patrol_day(1, 1) == ["office"]  # a second round of the same day
    assert robot.visits == [(1, "kitchen"), (1, "office"), (1, "kitchen"), (1, "office")]
    first = robot.end_day(1)
    assert first is not None and first.missing == ()
    assert "storage_space" not in calls  # nothing to look for
    SCENE["kitchen"] = ["pen"]
    try:
        robot.patrol_day(2, 2)
        report = robot.end_day(2)
    finally:
        SCENE["kitchen"] = ["milk", "jam"]
    assert report is not None and report.missing == ("milk",)
    assert report.in_storage == ("jam",)
    assert calls[-1] == "storage_space"  # looked into storage for the report
    rec = robot.loop.records[-1]
    assert rec.failures == {} and rec.storage_seen == ["storage_space"]


def test_simulated_frames_come_after_arrival_and_settling() -> None:
    clock = SimulatedClock()
    nav = SimulatedNavigator()
    cam = SimulatedCamera(view, nav, clock)
    assert cam.frame(1.0) is None  # nowhere yet
    assert nav.go_to("office") and nav.context == "office"
    t0 = clock.now()
    clock.sleep(1.0)
    f = cam.frame(1.0)
    assert isinstance(f, Frame) and f.data == view("office")
    assert f.timestamp > t0 + np.timedelta64(1, "s").item()
    g = cam.frame(1.0)
    assert g is not None and g.timestamp > f.timestamp


def _fingerprint(r: RunResult) -> str:
    doc = [[list(x.missing), list(x.in_storage), list(x.visits)] for x in r.reports]
    return hashlib.sha256(json.dumps(doc).encode()).hexdigest()[:16]


@pytest.mark.parametrize(
    ("experiment", "seed", "overrides", "expected"),
    [
        (1, 0, {}, "5598e9a62434ce37"),
        # the reasoner's model as it was then: its run-out rate fixed, not learned, and its
        # threshold 0.45
        (2, 1, {"reasoner": "probabilistic-fixed-run-out", "patrol": "active"}, "a9fed4e328aabddf"),
        (3, 2, {}, "c3ea2efeee781066"),
    ],
)
def test_reports_are_those_of_the_robot_before_it_became_the_patrol_loop(
    experiment: int,
    seed: int,
    overrides: dict[str, str],
    expected: str,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setitem(
        REASONERS,
        "probabilistic-fixed-run-out",
        lambda: ProbabilisticReasoner(BeliefParams(learn_run_out=False, threshold=0.45)),
    )
    # recorded with the simulator's own robot before it became the shared patrol loop, and
    # before reports kept the items not checked recently apart (check_within=0: as then)
    run = run_experiment(experiment, seed=seed, check_within=0, **overrides)
    assert _fingerprint(run) == expected
