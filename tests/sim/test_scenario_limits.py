"""Upper limits on a scenario's sizes, and the estimate of a run's work."""

from __future__ import annotations

import inspect
import re
from pathlib import Path
from typing import Any

import pytest

from ctxmem.exceptions import ScenarioError, ValidationError
from ctxmem.runtime import GroceryReminder
from ctxmem.sim.scenario import (
    LIMITS,
    MAX_CONTEXTS,
    MAX_DAYS_PER_WEEK,
    MAX_DESCRIPTION_LENGTH,
    MAX_EVENTS,
    MAX_NAME_LENGTH,
    MAX_OBJECTS,
    MAX_USER_LIST_ITEMS,
    MAX_VIEWS_PER_CONTEXT,
    MAX_VISITS_PER_DAY,
    MAX_WEEKS,
    MAX_WORK_PER_RUN,
    SUSTAIN_EPOCHS,
    Perception,
    builtin_scenario,
    estimate_work,
    scenario_from_dict,
)

DOCS = Path(__file__).resolve().parents[2] / "docs" / "simulator.md"


def house(**changes: Any) -> dict[str, Any]:
    d: dict[str, Any] = {
        "name": "t",
        "contexts": {"kitchen": ["milk", "tea"], "desk": ["pen"]},
        "weeks": 1,
    }
    d.update(changes)
    return d


# the counts of a scenario, each with its upper limit
COUNTS = [
    ("weeks", MAX_WEEKS),
    ("days_per_week", MAX_DAYS_PER_WEEK),
    ("visits_per_day", MAX_VISITS_PER_DAY),
    ("views_per_context", MAX_VIEWS_PER_CONTEXT),
]


@pytest.mark.parametrize(("key", "limit"), COUNTS)
@pytest.mark.parametrize("value", [10**12, 100_000], ids=["1e12", "100000"])
def test_huge_counts_are_refused_with_the_limit(key: str, limit: int, value: int) -> None:
    with pytest.raises(ScenarioError) as e:
        scenario_from_dict(house(**{key: value}))
    msg = str(e.value)
    assert f"The {key!r} key of scenario 't' must be an integer in [1, {limit}]" in msg
    assert f"Got {value} instead" in msg


@pytest.mark.parametrize(("key", "limit"), COUNTS)
def test_each_count_at_its_limit_is_accepted_alone(key: str, limit: int) -> None:
    assert getattr(scenario_from_dict(house(**{key: limit})), key) == limit


def test_huge_counts_through_replace_are_refused_too() -> None:
    s = builtin_scenario(1)
    for key in ("weeks", "days_per_week", "visits_per_day", "views_per_context", "stcm_days"):
        with pytest.raises(ScenarioError, match=rf"'{key}'.*Got 1000000000000 instead"):
            s.replace(**{key: 10**12})


def test_stcm_longer_than_the_week_is_refused() -> None:
    with pytest.raises(ScenarioError, match=r"'stcm_days'.*\[1, 6\] \(no longer than days_per"):
        scenario_from_dict(house(stcm_days=7, days_per_week=6))
    assert scenario_from_dict(house(stcm_days=6, days_per_week=6)).stcm_days == 6
    with pytest.raises(ScenarioError, match="'stcm_days'"):
        builtin_scenario(1).replace(stcm_days=7)


def test_too_many_contexts() -> None:
    ctx = {f"c{i}": ["milk"] for i in range(MAX_CONTEXTS + 1)}
    with pytest.raises(ScenarioError, match=rf"at most {MAX_CONTEXTS} contexts.*Got 101 instead"):
        scenario_from_dict(house(contexts=ctx))
    half = {f"c{i}": ["milk"] for i in range(60)}
    store = {f"s{i}": [] for i in range(50)}
    with pytest.raises(ScenarioError, match="patrolled and storage together. Got 110 instead"):
        scenario_from_dict(house(contexts=half, storage=store))


def test_too_many_objects() -> None:
    big = {"kitchen": ["milk"] * (MAX_OBJECTS + 1)}
    with pytest.raises(ScenarioError, match=rf"'contexts.kitchen'.*at most {MAX_OBJECTS}"):
        scenario_from_dict(house(contexts=big))
    split = {"a": ["milk"] * 1500, "b": ["tea"] * 1500}
    with pytest.raises(ScenarioError, match=rf"at most {MAX_OBJECTS} objects, every context"):
        scenario_from_dict(house(contexts=split))


def test_too_many_events() -> None:
    events = [{"week": 1, "day": 1, "restock": "milk"}] * (MAX_EVENTS + 1)
    with pytest.raises(ScenarioError, match=rf"'events'.*at most {MAX_EVENTS} events"):
        scenario_from_dict(house(events=events))


def test_many_events_are_checked_and_indexed_quickly() -> None:
    events = [{"week": w, "day": 1, "restock": "milk"} for w in range(1, 501) for _ in range(20)]
    s = scenario_from_dict(house(weeks=500, events=events))
    assert len(s.events) == MAX_EVENTS
    assert len(s.events_on(250, 1)) == 20 and s.events_on(250, 2) == ()


def test_too_many_user_list_items() -> None:
    ul = {"week": 1, "items": ["milk"] * (MAX_USER_LIST_ITEMS + 1)}
    with pytest.raises(ScenarioError, match=rf"'user_list.items'.*at most {MAX_USER_LIST_ITEMS}"):
        scenario_from_dict(house(user_list=ul))


def named(path: str, name: str) -> dict[str, Any]:
    """``house()`` with ``name`` at ``path``."""
    d = house()
    if path == "name":
        d["name"] = name
    elif path == "context":
        d["contexts"] = {name: ["milk"]}
    elif path == "object":
        d["contexts"] = {"kitchen": [name]}
    elif path == "user item":
        d["user_list"] = {"week": 1, "items": [name]}
    else:
        d[path] = name
    return d


@pytest.mark.parametrize(
    ("path", "where"),
    [
        ("name", "'name'"),
        ("context", "'contexts'"),
        ("object", "'contexts.kitchen[0]'"),
        ("patrol", "'patrol'"),
        ("reasoner", "'reasoner'"),
        ("user item", "'user_list.items[0]'"),
    ],
)
def test_overlong_names(path: str, where: str) -> None:
    with pytest.raises(ScenarioError, match=rf"{re.escape(where)}.*at most {MAX_NAME_LENGTH} char"):
        scenario_from_dict(named(path, "x" * (MAX_NAME_LENGTH + 1)))
    s = scenario_from_dict(named(path, "x" * MAX_NAME_LENGTH))  # at the limit: fine
    assert "x" * MAX_NAME_LENGTH in repr(s)


def test_overlong_description() -> None:
    with pytest.raises(ScenarioError, match=rf"'description'.*{MAX_DESCRIPTION_LENGTH}"):
        scenario_from_dict(house(description="x" * (MAX_DESCRIPTION_LENGTH + 1)))


def test_spurious_rate_has_an_upper_limit() -> None:
    with pytest.raises(ScenarioError, match=r"'perception.spurious_per_visit'.*\[0, 50\]"):
        scenario_from_dict(house(perception={"spurious_per_visit": 1e12}))
    with pytest.raises(ScenarioError, match="'spurious_per_visit' parameter of Perception"):
        Perception(spurious_per_visit=1e12)


# -- the work of a run ------------------------------------------------------------------------


def test_estimate_work_counts_views_and_trials() -> None:
    s = builtin_scenario(1)  # 10 labels: one unit per view and per trial
    teaching = 3 * 5
    assert estimate_work(s) == teaching + teaching * SUSTAIN_EPOCHS + 3 * 6 * 3
    assert estimate_work(s, seeds=0) == 0
    assert estimate_work(s, seeds=7) == 7 * estimate_work(s)
    s3 = builtin_scenario(3)  # a storage context: taught, and looked into
    assert estimate_work(s3) == 4 * 5 * (1 + SUSTAIN_EPOCHS) + 6 * 3 + 6


def test_estimate_work_grows_with_every_size() -> None:
    base = scenario_from_dict(house(weeks=2))
    w = estimate_work(base)
    for key in ("weeks", "days_per_week", "visits_per_day", "views_per_context"):
        assert estimate_work(base.replace(**{key: getattr(base, key) + 1})) > w, key
    many_labels = (("kitchen", tuple(f"item{i}" for i in range(120))), ("desk", ("pen",)))
    assert estimate_work(base.replace(contexts=many_labels)) > 4 * w  # every view encodes more


def test_the_epochs_counted_are_the_runtime_default() -> None:
    default = inspect.signature(GroceryReminder).parameters["epochs"].default
    assert default == SUSTAIN_EPOCHS


@pytest.mark.parametrize("seeds", [-1, 1.5, True, "3", None])
def test_estimate_work_checks_its_arguments(seeds: Any) -> None:
    with pytest.raises(ValidationError, match="'seeds' parameter of estimate_work"):
        estimate_work(builtin_scenario(1), seeds=seeds)
    with pytest.raises(ValidationError, match="'scenario' parameter of estimate_work"):
        estimate_work(house())  # type: ignore[arg-type]


def test_a_scenario_needing_too_much_work_is_refused() -> None:
    # every count within its own limit, the product far above the work limit
    d = house(weeks=MAX_WEEKS, days_per_week=MAX_DAYS_PER_WEEK, visits_per_day=MAX_VISITS_PER_DAY)
    with pytest.raises(ScenarioError) as e:
        scenario_from_dict(d)
    msg = str(e.value)
    assert f"at most {MAX_WORK_PER_RUN:,} units of work per run" in msg
    assert "views" in msg and "Lower weeks" in msg
    # a big household taught with many views: the learning alone is too much
    ctx = {f"room{i}": [f"thing{i}_{j}" for j in range(40)] for i in range(50)}
    with pytest.raises(ScenarioError, match="SUSTAIN learning trials over 2000 object labels"):
        scenario_from_dict(house(contexts=ctx, views_per_context=200))
    # the same household taught with 5 views a place learns from few objects a view: fine
    assert estimate_work(scenario_from_dict(house(contexts=ctx, views_per_context=5))) < (
        MAX_WORK_PER_RUN
    )


def test_the_shipped_scenarios_are_far_below_the_work_limit() -> None:
    for n in (1, 2, 3):
        assert estimate_work(builtin_scenario(n)) * 100 < MAX_WORK_PER_RUN


# -- the docs list the same limits -------------------------------------------------------------


def test_docs_list_every_limit_with_its_value() -> None:
    text = DOCS.read_text(encoding="utf-8")
    for name, value in LIMITS.items():
        shown = f"{value:,}" if isinstance(value, int) else f"{value:g}"
        row = re.search(rf"^\|[^\n]*`{name}`[^\n]*$", text, flags=re.MULTILINE)
        assert row is not None, f"docs/simulator.md has no table row for {name}"
        assert shown in row.group(0), (name, shown, row.group(0))
