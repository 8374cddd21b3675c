"""Properties of the scenario format: JSON round trips, and a mutated file is never misread."""

from __future__ import annotations

import copy
import json
import tempfile
from pathlib import Path
from typing import Any

from hypothesis import assume, given
from hypothesis import strategies as st
from tests.strategies import json_values, scenario_documents

from ctxmem.exceptions import ScenarioError
from ctxmem.sim.scenario import (
    SCENARIO_KEYS,
    Perception,
    Scenario,
    load_scenario,
    scenario_from_dict,
    scenario_to_dict,
)

EVENT_KEYS = ("week", "day", "remove", "move", "restock", "to", "from")
FIXED_KEYS = {
    "top": SCENARIO_KEYS,
    "event": EVENT_KEYS,
    "perception": ("miss", "confuse", "spurious_per_visit"),
    "user_list": ("week", "items"),
}
#: What a scenario holds when a top-level key is left out.
DEFAULTS: dict[str, Any] = {
    "name": "<unnamed>",
    "description": "",
    "storage": (),
    "weeks": 1,
    "days_per_week": 6,
    "visits_per_day": 3,
    "stcm_days": 2,
    "views_per_context": 5,
    "perception": Perception(),
    "events": (),
    "user_list": None,
    "patrol": "random",
    "reasoner": "product",
    "window": "tumbling",
}


@given(scenario_documents())
def test_every_drawn_document_is_a_valid_scenario(doc: dict[str, Any]) -> None:
    s = scenario_from_dict(doc)
    assert len(s.events) == len(doc["events"])


@given(scenario_documents())
def test_to_dict_then_from_dict_is_the_identity(doc: dict[str, Any]) -> None:
    s = scenario_from_dict(doc)
    d = scenario_to_dict(s)
    back = scenario_from_dict(json.loads(json.dumps(d)))
    assert back == s
    assert back.description == s.description  # not compared by ==, kept all the same
    assert scenario_to_dict(back) == d


@given(scenario_documents())
def test_a_file_written_from_a_scenario_loads_equal(doc: dict[str, Any]) -> None:
    s = scenario_from_dict(doc)
    with tempfile.TemporaryDirectory() as tmp:
        p = Path(tmp) / "s.json"
        p.write_text(json.dumps(scenario_to_dict(s), ensure_ascii=False), encoding="utf-8")
        assert load_scenario(p) == s


def _objects(doc: dict[str, Any]) -> list[tuple[str, str, dict[str, Any]]]:
    """Every object of ``doc`` with a fixed set of keys: (kind, key path, object)."""
    out: list[tuple[str, str, dict[str, Any]]] = [("top", "", doc)]
    out += [("event", f"events[{i}]", e) for i, e in enumerate(doc["events"])]
    for kind in ("perception", "user_list"):
        if isinstance(doc.get(kind), dict):
            out.append((kind, kind, doc[kind]))
    return out


def _misspell(draw: Any, key: str) -> str:
    i = draw(st.integers(0, len(key)))
    how = draw(st.sampled_from(["drop", "insert", "swap", "case"]))
    if how == "drop" and key:
        i = min(i, len(key) - 1)
        return key[:i] + key[i + 1 :]
    if how == "swap" and len(key) > 1:
        i = min(i, len(key) - 2)
        return key[:i] + key[i + 1] + key[i] + key[i + 2 :]
    if how == "case":
        return key.upper()
    return key[:i] + draw(st.sampled_from("aeiosx_")) + key[i:]


@given(scenario_documents(), st.data())
def test_a_renamed_or_inserted_key_is_always_refused(doc: dict[str, Any], data: Any) -> None:
    mutated = copy.deepcopy(doc)
    objects = _objects(mutated)
    kind, where, target = objects[data.draw(st.integers(0, len(objects) - 1))]
    if data.draw(st.booleans()) and target:
        key = data.draw(st.sampled_from(sorted(target)))
        new = _misspell(data.draw, key)
        assume(new not in FIXED_KEYS[kind] and new not in target)
        target[new] = target.pop(key)
    else:
        new = data.draw(st.text(min_size=1, max_size=12))
        assume(new not in FIXED_KEYS[kind] and new not in target)
        target[new] = data.draw(json_values())
    try:
        scenario_from_dict(mutated)
    except ScenarioError as e:
        path = f"{where}.{new}" if where else new
        assert f"The {path!r} key" in str(e), str(e)  # the unknown key, named by its path
    else:
        raise AssertionError(f"the unknown key {new!r} of {kind} was accepted")


@given(scenario_documents(), st.data())
def test_a_dropped_top_level_key_means_its_default_or_is_refused(
    doc: dict[str, Any], data: Any
) -> None:
    key = data.draw(st.sampled_from(sorted(doc)))
    mutated = {k: v for k, v in doc.items() if k != key}
    original = scenario_from_dict(doc)
    try:
        expected: Scenario | None = original.replace(**{key: DEFAULTS[key]})
    except (ScenarioError, KeyError):  # KeyError: "contexts" has no default
        expected = None
    try:
        got = scenario_from_dict(mutated)
    except ScenarioError:
        assert expected is None, f"dropping {key!r} should have given its default"
    else:
        assert got == expected
        assert got.description == expected.description


@given(scenario_documents(), st.data())
def test_any_value_anywhere_loads_or_is_a_scenario_error(doc: dict[str, Any], data: Any) -> None:
    """Fuzz: replace one value, drop one key or add one, at any depth; only
    ScenarioError may come out."""
    mutated = copy.deepcopy(doc)
    containers: list[Any] = []

    def walk(node: Any) -> None:
        if isinstance(node, (dict, list)):
            containers.append(node)
            for child in node.values() if isinstance(node, dict) else node:
                walk(child)

    walk(mutated)
    node = data.draw(st.sampled_from(containers))
    action = data.draw(st.sampled_from(["replace", "drop", "add"]))
    if isinstance(node, dict):
        if node and action != "add":
            key = data.draw(st.sampled_from(sorted(node)))
            if action == "drop":
                del node[key]
            else:
                node[key] = data.draw(json_values())
        else:
            node[data.draw(st.text(max_size=8))] = data.draw(json_values())
    elif node and action != "add":
        i = data.draw(st.integers(0, len(node) - 1))
        if action == "drop":
            del node[i]
        else:
            node[i] = data.draw(json_values())
    else:
        node.append(data.draw(json_values()))
    try:
        s = scenario_from_dict(mutated)
    except ScenarioError:
        return
    assert isinstance(s, Scenario)
    assert scenario_from_dict(scenario_to_dict(s)) == s
