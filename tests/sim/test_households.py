"""The households shipped beside the paper's experiments: loadable by name, and each
holding the case it is named for (checked on the simulator's own truth)."""

from __future__ import annotations

import json

import pytest

from ctxmem.cli import main
from ctxmem.exceptions import ScenarioError
from ctxmem.sim import HOUSEHOLD_SCENARIOS, World, builtin_scenario, resolve_scenario


def truths(name: str) -> list[tuple[int, int, tuple[str, ...], tuple[str, ...]]]:
    """(week, day, missing, in storage) after every day of the household."""
    s = builtin_scenario(name)
    world = World(s)
    out = []
    for week in range(1, s.weeks + 1):
        world.start_week()
        for day in range(1, s.days_per_week + 1):
            world.start_day(week, day)
            t = world.truth()
            out.append((week, day, t.missing, t.in_storage))
    return out


@pytest.mark.parametrize("name", sorted(HOUSEHOLD_SCENARIOS))
def test_every_household_loads_by_name_with_a_description(name: str) -> None:
    s = builtin_scenario(name)
    assert s.name == name and len(s.description) > 40
    assert resolve_scenario(name) == s


def test_an_unknown_name_lists_the_households() -> None:
    with pytest.raises(ScenarioError, match="'two-places'.*Got 'two-place' instead"):
        builtin_scenario("two-place")


def test_large_home_is_as_large_as_it_says() -> None:
    s = builtin_scenario("large-home")
    assert (len(s.patrolled), len(s.storage_contexts), len(s.items)) == (8, 2, 40)
    assert (s.weeks, s.visits_per_day) == (4, 6)
    weekly = {w: set(m) for w, d, m, _ in truths("large-home") if d == s.days_per_week}
    assert all(len(m) >= 5 for m in weekly.values())


def test_two_places_has_items_that_one_removal_does_not_make_missing() -> None:
    s = builtin_scenario("two-places")
    twice = {o for o in s.items if sum(o in objs for _, objs in s.contexts) == 2}
    assert {"toilet_paper", "soap", "water", "biscuits", "tissues"} <= twice
    days = truths("two-places")
    # Week 1 day 1 empties one bathroom of toilet paper: still in the house.
    assert "toilet_paper" not in days[0][2]
    # By the end of week 3 both copies are gone.
    assert "toilet_paper" in days[-1][2]


def test_noisy_detector_uses_the_noisy_rates() -> None:
    p = builtin_scenario("noisy-detector").perception
    assert (p.miss, p.confuse, p.spurious_per_visit) == (0.55, 0.15, 1.0)


def test_nothing_missing_never_has_anything_to_buy() -> None:
    days = truths("nothing-missing")
    assert all(m == () and st == () for _, _, m, st in days)
    assert builtin_scenario("nothing-missing").events  # but things move


def test_spare_runs_out_goes_from_storage_to_buy() -> None:
    days = truths("spare-runs-out")
    coffee = [("coffee" in st, "coffee" in m) for w, _, m, st in days if w == 1]
    assert coffee[:3] == [(True, False), (True, False), (False, True)]
    frequent = builtin_scenario("frequent-moves")
    assert sum(e.kind == "move" for e in frequent.events) >= 2 * frequent.weeks * 3


def test_a_household_runs_from_the_command_line_by_name(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["simulate", "spare-runs-out", "--seed", "3", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["scenario"] == "spare-runs-out"
