"""Every key of a scenario is checked, and every event must apply: typos never change meaning."""

from __future__ import annotations

import copy
from typing import Any

import pytest

from ctxmem.exceptions import ScenarioError
from ctxmem.sim.scenario import SCENARIO_KEYS, builtin_scenario, scenario_from_dict


def base() -> dict[str, Any]:
    return {
        "name": "t",
        "contexts": {
            "office": ["book", "mouse"],
            "kitchen": ["milk", "apple", "apple"],
            "dining": [],
        },
        "storage": {"store": ["milk", "rice"]},
        "weeks": 2,
        "perception": {"miss": 0.3},
        "events": [{"week": 1, "day": 2, "remove": "milk"}],
        "user_list": {"week": 2, "items": ["milk"]},
    }


def refused(d: dict[str, Any], *fragments: str) -> str:
    with pytest.raises(ScenarioError) as e:
        scenario_from_dict(d)
    msg = str(e.value)
    for f in fragments:
        assert f in msg, msg
    return msg


def test_the_base_household_loads() -> None:
    s = scenario_from_dict(base())
    assert s.items == ("apple", "book", "milk", "mouse")


# -- unknown and misspelt keys, at every level --------------------------------------------------

TYPOS: list[tuple[str, str, str, str]] = [
    # (where, typo, key path in the message, suggestion)
    ("top", "visits_perday", "'visits_perday'", "did you mean 'visits_per_day'?"),
    ("top", "week", "'week'", "did you mean 'weeks'?"),
    ("top", "stcm_day", "'stcm_day'", "did you mean 'stcm_days'?"),
    ("top", "Storage", "'Storage'", "did you mean 'storage'?"),
    ("top", "reasonner", "'reasonner'", "did you mean 'reasoner'?"),
    ("top", "userlist", "'userlist'", "did you mean 'user_list'?"),
    ("event", "form", "'events[0].form'", "did you mean 'from'?"),
    ("event", "too", "'events[0].too'", "did you mean 'to'?"),
    ("event", "dya", "'events[0].dya'", "did you mean 'day'?"),
    ("event", "note", "'events[0].note'", "(week, day, remove, move, restock, to, from)"),
    ("perception", "confusion", "'perception.confusion'", "did you mean 'confuse'?"),
    ("perception", "spurious", "'perception.spurious'", "did you mean 'spurious_per_visit'?"),
    ("user_list", "item", "'user_list.item'", "did you mean 'items'?"),
    ("user_list", "wek", "'user_list.wek'", "did you mean 'week'?"),
]


@pytest.mark.parametrize(("where", "typo", "path", "hint"), TYPOS, ids=[t[1] for t in TYPOS])
def test_an_unknown_key_is_refused_with_its_path_and_the_nearest_key(
    where: str, typo: str, path: str, hint: str
) -> None:
    d = base()
    node = {"top": d, "event": d["events"][0], "perception": d["perception"]}.get(where)
    if node is None:
        node = d["user_list"]
    node[typo] = 1
    msg = refused(d, f"The {path} key of scenario 't' must be", hint)
    assert f"Got {typo!r} instead" in msg


def test_a_misspelt_key_is_refused_even_when_its_intended_key_is_also_there() -> None:
    d = base()
    d["visits_per_day"] = 3
    d["visits_perday"] = 4  # a second, misspelt setting must not be silently ignored
    refused(d, "'visits_perday'", "did you mean 'visits_per_day'?")


def test_a_key_nothing_resembles_gets_the_list_of_keys() -> None:
    d = base()
    d["zzz"] = 1
    msg = refused(d, "'zzz'", ", ".join(SCENARIO_KEYS))
    assert "did you mean" not in msg and msg.endswith(".")


def test_a_non_string_key_from_python_is_refused() -> None:
    d = base()
    d[3] = "x"  # type: ignore[index]
    refused(d, "'3' key", "Got 3 instead")


def test_form_for_from_is_never_a_remove_of_every_copy() -> None:
    d = base()
    d["events"] = [{"week": 1, "day": 2, "remove": "milk", "form": "kitchen"}]
    refused(d, "'events[0].form'", "did you mean 'from'?")


# -- events that cannot apply -------------------------------------------------------------------


def with_events(*events: dict[str, Any]) -> dict[str, Any]:
    d = base()
    d["events"] = list(events)
    return d


def test_remove_from_a_context_that_does_not_hold_the_item() -> None:
    refused(
        with_events({"week": 1, "day": 1, "remove": "milk", "from": "office"}),
        "'events[0].from'",
        "a context holding 'milk' on week 1, day 1",
        "(the contexts holding it then: kitchen, store)",
        "Got 'office' instead",
    )


def test_remove_from_a_context_emptied_earlier_the_same_week() -> None:
    refused(
        with_events(
            {"week": 1, "day": 1, "remove": "rice", "from": "store"},
            {"week": 1, "day": 3, "remove": "rice", "from": "store"},
        ),
        "'events[1].from'",
        "on week 1, day 3",
        "holding it then: none",
    )
    # each week starts again from the initial layout: the next week may remove it again
    ok = with_events(
        {"week": 1, "day": 1, "remove": "rice", "from": "store"},
        {"week": 2, "day": 3, "remove": "rice", "from": "store"},
    )
    assert len(scenario_from_dict(ok).events) == 2


def test_remove_of_an_item_no_patrolled_context_holds() -> None:
    refused(
        with_events({"week": 1, "day": 1, "remove": "rice"}),
        "'events[0].remove'",
        "an item some patrolled context holds on week 1, day 1",
        "holding it then: store",
    )
    refused(
        with_events(
            {"week": 1, "day": 1, "remove": "book"}, {"week": 1, "day": 5, "remove": "book"}
        ),
        "'events[1].remove'",
        "week 1, day 5",
    )


def test_remove_after_a_move_follows_the_item() -> None:
    s = scenario_from_dict(
        with_events(
            {"week": 1, "day": 1, "move": "book", "to": "dining"},
            {"week": 1, "day": 2, "remove": "book", "from": "dining"},
        )
    )
    assert [e.kind for e in s.events] == ["move", "remove"]
    refused(
        with_events(
            {"week": 1, "day": 1, "move": "book", "to": "dining"},
            {"week": 1, "day": 2, "remove": "book", "from": "office"},
        ),
        "'events[1].from'",
        "holding it then: dining",
    )


def test_a_move_that_changes_nothing() -> None:
    refused(
        with_events({"week": 1, "day": 1, "move": "book", "to": "office"}),
        "'events[0].to'",
        "the move would change nothing",
        "Got 'office' instead",
    )
    # two copies in two contexts: moving them together changes the layout
    s = scenario_from_dict(
        with_events(
            {"week": 1, "day": 1, "restock": "book", "to": "dining"},
            {"week": 1, "day": 2, "move": "book", "to": "office"},
        )
    )
    assert len(s.events) == 2


def test_a_move_of_an_item_already_gone() -> None:
    refused(
        with_events(
            {"week": 1, "day": 1, "remove": "apple"},
            {"week": 1, "day": 3, "move": "apple", "to": "dining"},
        ),
        "'events[1].move'",
        "week 1, day 3",
    )


def test_a_restock_always_applies() -> None:
    s = scenario_from_dict(with_events({"week": 1, "day": 1, "restock": "rice", "to": "kitchen"}))
    assert s.events[0].to == "kitchen"


def test_unknown_item_and_context_get_the_nearest_name() -> None:
    refused(
        with_events({"week": 1, "day": 1, "remove": "Milk"}),
        "'events[0].remove'",
        "did you mean 'milk'?",
    )
    refused(
        with_events({"week": 1, "day": 1, "remove": "milk", "from": "kitchn"}),
        "'events[0].from'",
        "did you mean 'kitchen'?",
    )


# -- the household ------------------------------------------------------------------------------


def test_patrolled_contexts_that_hold_no_item() -> None:
    d = base()
    d["contexts"] = {"office": [], "kitchen": []}
    d["events"] = []
    d["user_list"] = None
    refused(d, "'contexts'", "at least one object", "nothing to miss")


def test_contexts_must_not_be_empty() -> None:
    d = base()
    d["contexts"] = {}
    refused(d, "'contexts'", "non-empty")


@pytest.mark.parametrize(
    ("contexts", "fragment"),
    [
        ({"kitchen": ["milk"], "Kitchen": ["tea"]}, "differs from 'kitchen' only by case, spacing"),
        ({"kitchen": ["milk", "Milk"]}, "spelt like 'milk' elsewhere"),
        ({"kitchen": ["caf\u00e9"], "desk": ["cafe\u0301"]}, "spelt like"),
        ({"kitchen": ["orange juice", "orange  juice"]}, "spelt like 'orange juice'"),
        ({"kitchen": [" milk"]}, "without leading or trailing spaces"),
        ({"kitchen ": ["milk"]}, "without leading or trailing spaces"),
        ({"kitchen": ["mi\nlk"]}, "without control characters"),
        ({"kitchen": ["\ud800"]}, "without control characters"),
        ({"kitchen": [""]}, "a non-empty string"),
    ],
    ids=[
        "context case",
        "item case",
        "unicode forms",
        "inner spacing",
        "item space",
        "context space",
        "newline",
        "surrogate",
        "empty",
    ],
)
def test_names_that_would_be_confused(contexts: dict[str, list[str]], fragment: str) -> None:
    d = base()
    d["contexts"] = contexts
    d["storage"] = {}
    d["events"] = []
    d["user_list"] = None
    refused(d, fragment)


@pytest.mark.parametrize(
    ("key", "value", "fragment"),
    [
        ("weeks", True, "Got True instead"),
        ("weeks", 2.0, "Got 2.0 instead"),
        ("days_per_week", None, "Got None instead"),
        ("views_per_context", "5", "Got '5' instead"),
        ("description", 3, "'description'"),
        ("patrol", 1, "'patrol'"),
        ("window", None, "'window'"),
        ("perception", 0.4, "'perception'"),
        ("perception", {"miss": True}, "'perception.miss'"),
        ("perception", {"miss": "0.4"}, "'perception.miss'"),
        ("perception", {"miss": 0.7, "confuse": 0.5}, "sum to at most 1"),
        ("user_list", ["milk"], "'user_list'"),
        ("user_list", {"week": 1}, "'user_list.items'"),
        ("user_list", {"week": True, "items": []}, "'user_list.week'"),
        ("events", [{"week": 1, "day": True, "remove": "milk"}], "'events[0].day'"),
        ("events", [{"day": 1, "remove": "milk"}], "'events[0].week'"),
        ("events", [{"week": 1, "day": 1, "remove": 3}], "'events[0].remove'"),
        ("events", [{"week": 1, "day": 1, "move": "milk", "to": 3}], "'events[0].to'"),
        ("events", [{"week": 1, "day": 1, "restock": "milk", "from": "store"}], "absent"),
        ("events", [{"week": 1, "day": 1, "remove": "milk", "to": "store"}], "use 'from'"),
        ("events", ["remove milk"], "'events[0]'"),
        ("storage", {"store": "milk"}, "'storage.store'"),
        ("storage", {"store": [3]}, "'storage.store[0]'"),
        ("storage", {"kitchen": []}, "a context named only once"),
    ],
)
def test_wrong_types_and_values(key: str, value: Any, fragment: str) -> None:
    d = copy.deepcopy(base())
    d[key] = value
    refused(d, fragment)


def test_shipped_scenarios_still_mean_what_they_meant() -> None:
    s1, s2, s3 = (builtin_scenario(n) for n in (1, 2, 3))
    assert (len(s1.events), len(s2.events), len(s3.events)) == (11, 20, 7)
    assert s3.events[0].source == "kitchen" and s2.events[0].to == "dining_area"
    assert s1.user_list is not None and s1.user_list.items == ("banana", "mouse")
    assert {e.kind for e in s2.events} == {"move", "remove", "restock"}
