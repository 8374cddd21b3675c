"""Scenario files: the shipped experiments load, malformed ones are rejected clearly."""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any

import pytest

from ctxmem.exceptions import ScenarioError, ValidationError
from ctxmem.sim.scenario import (
    NOISE_PRESETS,
    Perception,
    builtin_scenario,
    load_scenario,
    resolve_scenario,
    scenario_from_dict,
)


def base() -> dict[str, Any]:
    return {
        "name": "t",
        "contexts": {
            "home_office": ["book", "mouse"],
            "kitchen": ["milk", "apple"],
            "dining_area": [],
        },
        "storage": {"storage_space": ["milk"]},
        "weeks": 2,
        "events": [{"week": 1, "day": 2, "remove": "milk"}],
    }


@pytest.mark.parametrize("n", [1, 2, 3])
def test_builtin_experiments_load_and_round_trip(n: int) -> None:
    s = builtin_scenario(n)
    assert s.name == f"paper-exp{n}"
    assert s.patrolled == ("home_office", "kitchen", "dining_area")
    assert (s.days_per_week, s.visits_per_day, s.stcm_days, s.views_per_context) == (6, 3, 2, 5)
    assert s.perception == NOISE_PRESETS["default"]
    assert scenario_from_dict(json.loads(json.dumps(s.to_dict()))) == s
    assert resolve_scenario(n) == s == resolve_scenario(f"paper-exp{n}") == resolve_scenario(str(n))


def test_experiment_calendars() -> None:
    assert builtin_scenario(1).weeks == 3 and builtin_scenario(2).weeks == 3
    assert builtin_scenario(3).weeks == 1
    assert builtin_scenario(3).storage_contexts == ("storage_space",)
    assert builtin_scenario(1).storage == ()
    ul = builtin_scenario(1).user_list
    assert ul is not None and ul.week == 3 and set(ul.items) == {"banana", "mouse"}


def test_load_from_file(tmp_path: Path) -> None:
    p = tmp_path / "house.json"
    p.write_text(json.dumps(base()))
    s = load_scenario(p)
    assert s.items == ("apple", "book", "milk", "mouse")
    assert s.labels == ("apple", "book", "milk", "mouse")
    assert resolve_scenario(p) == s == resolve_scenario(str(p))


def test_perception_preset_by_name_and_partial_rates() -> None:
    d = base()
    d["perception"] = "counted"
    assert scenario_from_dict(d).perception == NOISE_PRESETS["counted"]
    d["perception"] = {"miss": 0.1}
    p = scenario_from_dict(d).perception
    assert (p.miss, p.confuse, p.spurious_per_visit) == (0.1, 0.04, 0.2)


def _with(path: str, value: Any) -> dict[str, Any]:
    d = copy.deepcopy(base())
    node: Any = d
    keys = path.split(".")
    for k in keys[:-1]:
        node = node[int(k)] if isinstance(node, list) else node[k]
    last = keys[-1]
    if isinstance(node, list):
        node[int(last)] = value
    else:
        node[last] = value
    return d


BAD: list[tuple[str, dict[str, Any], str, str]] = [
    (
        "unknown context in to",
        _with("events.0", {"week": 1, "day": 1, "move": "milk", "to": "garage"}),
        "events[0].to",
        "'garage'",
    ),
    (
        "unknown context in from",
        _with("events.0", {"week": 1, "day": 1, "remove": "milk", "from": "attic"}),
        "events[0].from",
        "'attic'",
    ),
    (
        "item not in household",
        _with("events.0", {"week": 1, "day": 1, "remove": "bread"}),
        "events[0].remove",
        "'bread'",
    ),
    (
        "day outside the week",
        _with("events.0", {"week": 1, "day": 7, "remove": "milk"}),
        "events[0].day",
        "7",
    ),
    ("day zero", _with("events.0", {"week": 1, "day": 0, "remove": "milk"}), "events[0].day", "0"),
    (
        "week outside the run",
        _with("events.0", {"week": 3, "day": 1, "remove": "milk"}),
        "events[0].week",
        "3",
    ),
    (
        "day of wrong type",
        _with("events.0", {"week": 1, "day": "2", "remove": "milk"}),
        "events[0].day",
        "'2'",
    ),
    ("weeks of wrong type", _with("weeks", "3"), "'weeks'", "'3'"),
    ("bool visits", _with("visits_per_day", True), "'visits_per_day'", "True"),
    ("zero visits", _with("visits_per_day", 0), "'visits_per_day'", "0"),
    ("float stcm", _with("stcm_days", 2.5), "'stcm_days'", "2.5"),
    ("contexts as a list", _with("contexts", ["kitchen"]), "'contexts'", "['kitchen']"),
    ("objects not a list", _with("contexts.kitchen", "milk"), "contexts.kitchen", "'milk'"),
    (
        "two kinds in one event",
        _with("events.0", {"week": 1, "day": 1, "remove": "milk", "move": "apple"}),
        "events[0]",
        "remove",
    ),
    ("no kind", _with("events.0", {"week": 1, "day": 1}), "events[0]", "week"),
    (
        "move without to",
        _with("events.0", {"week": 1, "day": 1, "move": "milk"}),
        "events[0].to",
        "None",
    ),
    ("events not a list", _with("events", {"week": 1}), "'events'", "{'week': 1}"),
    ("miss above 1", _with("perception", {"miss": 1.5}), "miss", "1.5"),
    (
        "negative spurious",
        _with("perception", {"spurious_per_visit": -1}),
        "spurious_per_visit",
        "-1",
    ),
    ("unknown rate", _with("perception", {"mis": 0.1}), "perception.mis", "'mis'"),
    ("unknown preset", _with("perception", "noisy"), "'perception'", "'noisy'"),
    ("user list week", _with("user_list", {"week": 9, "items": ["milk"]}), "user_list.week", "9"),
    (
        "user list items",
        _with("user_list", {"week": 1, "items": "milk"}),
        "user_list.items",
        "'milk'",
    ),
    ("window", _with("window", "rolling"), "'window'", "'rolling'"),
    ("context twice", _with("storage", {"kitchen": ["milk"]}), "storage.kitchen", "'kitchen'"),
]


@pytest.mark.parametrize(("why", "data", "key", "value"), BAD, ids=[b[0] for b in BAD])
def test_malformed_scenarios_name_key_and_value(
    why: str, data: dict[str, Any], key: str, value: str
) -> None:
    with pytest.raises(ScenarioError) as e:
        scenario_from_dict(data)
    msg = str(e.value)
    assert key in msg, msg
    assert value in msg, msg
    assert isinstance(e.value, ValidationError)


def test_move_of_an_item_already_gone_is_rejected() -> None:
    d = base()
    d["events"] = [
        {"week": 1, "day": 1, "remove": "apple"},
        {"week": 1, "day": 3, "move": "apple", "to": "dining_area"},
    ]
    with pytest.raises(ScenarioError, match=r"events\[1\]\.move.*week 1, day 3.*'apple'"):
        scenario_from_dict(d)
    # the next week starts again from the initial layout: the move is fine there
    d["events"][1]["week"] = 2
    scenario_from_dict(d)


def test_events_out_of_calendar_order_are_rejected() -> None:
    d = base()
    d["events"] = [
        {"week": 1, "day": 3, "remove": "apple"},
        {"week": 1, "day": 2, "remove": "milk"},
    ]
    with pytest.raises(ScenarioError, match=r"events\[1\].*calendar order"):
        scenario_from_dict(d)


def test_unreadable_and_invalid_json_files(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match="nope.json' must be an existing file"):
        load_scenario(tmp_path / "nope.json")
    p = tmp_path / "bad.json"
    p.write_text('{"name": ')
    with pytest.raises(ScenarioError, match="bad.json' is not valid JSON.*line 1"):
        load_scenario(p)
    p.write_text("[1, 2]")
    with pytest.raises(ScenarioError, match=r"JSON object \(file '.*bad.json'\)"):
        load_scenario(p)


def test_unknown_builtin_experiment() -> None:
    with pytest.raises(ScenarioError, match="'experiment'.*Got 4"):
        builtin_scenario(4)


def test_description_is_allowed_and_does_not_change_meaning() -> None:
    d = base()
    d["description"] = "a note for people"
    s = scenario_from_dict(d)
    assert s.description == "a note for people"
    assert s == scenario_from_dict(base())  # free text: equal scenarios
    assert scenario_from_dict(s.to_dict()).description == "a note for people"


def test_any_other_key_is_refused() -> None:
    d = base()
    d["comment"] = "unknown keys are typos as far as the loader knows"
    with pytest.raises(ScenarioError, match="'comment' key of scenario 't' must be a key"):
        scenario_from_dict(d)


def test_replace_checks_again() -> None:
    s = builtin_scenario(1)
    assert s.replace(visits_per_day=5).visits_per_day == 5
    with pytest.raises(ScenarioError, match="'visits_per_day'.*Got 0"):
        s.replace(visits_per_day=0)
    with pytest.raises(ScenarioError, match="'stcm_days'"):
        s.replace(stcm_days=-1)


def test_perception_checks() -> None:
    with pytest.raises(ScenarioError, match="sum to at most 1"):
        Perception(miss=0.7, confuse=0.5)
    with pytest.raises(ScenarioError, match="'confuse'"):
        Perception(confuse=float("nan"))


def test_replace_refuses_an_unknown_field_and_wrong_shapes() -> None:
    s = builtin_scenario(1)
    with pytest.raises(ScenarioError, match="'visits_perday' field.*did you mean 'visits_per_day'"):
        s.replace(visits_perday=4)
    with pytest.raises(ScenarioError, match="'events'.*a tuple of Event"):
        s.replace(events=list(s.events))
    with pytest.raises(ScenarioError, match="'contexts'.*pairs"):
        s.replace(contexts={"kitchen": ("milk",)})
    with pytest.raises(ScenarioError, match=r"'events\[0\]'.*an Event"):
        s.replace(events=({"week": 1, "day": 1, "remove": "milk"},))
    with pytest.raises(ScenarioError, match="'user_list'.*a UserList"):
        s.replace(user_list={"week": 1, "items": ["milk"]})
    with pytest.raises(ScenarioError, match="'perception'.*a Perception"):
        s.replace(perception="counted")
    assert s.replace(visits_per_day=4).visits_per_day == 4  # s itself is unchanged
    assert s.visits_per_day == 3


def test_a_missing_required_key_says_so() -> None:
    d = base()
    del d["contexts"]
    with pytest.raises(ScenarioError, match="'contexts' key of scenario 't' must be given. Got no"):
        scenario_from_dict(d)


def test_resolve_scenario_with_a_long_digit_string() -> None:
    with pytest.raises(ScenarioError, match="'experiment'"):
        resolve_scenario("9" * 5000)
    with pytest.raises(ScenarioError, match="'experiment'"):
        resolve_scenario("4")
