"""Reading a scenario's JSON-shaped mapping into the fields of a scenario.

This module owns how the keys of a scenario document become the fields of a
:class:`~ctxmem.sim.scenario.Scenario` (:func:`scenario_fields`): an unknown or misspelt
key is refused with the nearest valid key suggested, and the contexts, events,
perception and user list are read into their value types. What the fields must mean
together is checked by the scenario itself; :func:`ctxmem.sim.scenario.scenario_from_dict`
builds it.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ctxmem._validation import did_you_mean
from ctxmem.exceptions import ScenarioError
from ctxmem.sim._scenario_parts import (
    EVENT_KINDS,
    MAX_CONTEXTS,
    MAX_EVENTS,
    MAX_OBJECTS,
    MAX_SPURIOUS_PER_VISIT,
    MAX_USER_LIST_ITEMS,
    NOISE_PRESETS,
    SCENARIO_KEYS,
    Event,
    Perception,
    UserList,
    check_keys,
    fail,
    fail_text,
    in_file,
    name_problem,
    show,
    who,
)

__all__ = ["scenario_fields"]

_EVENT_KEYS = ("week", "day", "remove", "move", "restock", "to", "from")
_PERCEPTION_KEYS = ("miss", "confuse", "spurious_per_visit")
_USER_LIST_KEYS = ("week", "items")
_COUNTS = ("weeks", "days_per_week", "visits_per_day", "stcm_days", "views_per_context")


def _layout(name: str, key: str, value: Any) -> tuple[tuple[str, tuple[str, ...]], ...]:
    if not isinstance(value, Mapping):
        raise fail(key, name, "an object mapping each context to a list of objects", value)
    if len(value) > MAX_CONTEXTS:
        raise fail_text(key, name, f"at most {MAX_CONTEXTS} contexts", f"{len(value)}")
    out: list[tuple[str, tuple[str, ...]]] = []
    for ctx, objs in value.items():
        if not isinstance(ctx, str):
            raise fail(key, name, "an object whose keys are context names", ctx)
        if not isinstance(objs, list):
            raise fail(f"{key}.{ctx}", name, "a list of object names", objs)
        if len(objs) > MAX_OBJECTS:
            raise fail_text(
                f"{key}.{ctx}", name, f"a list of at most {MAX_OBJECTS} objects", f"{len(objs)}"
            )
        for i, o in enumerate(objs):
            if not isinstance(o, str):
                raise fail(f"{key}.{ctx}[{i}]", name, "an object name (a string)", o)
        out.append((ctx, tuple(objs)))
    return tuple(out)


def _event(name: str, i: int, value: Any) -> Event:
    key = f"events[{i}]"
    if not isinstance(value, Mapping):
        raise fail(key, name, "an object", value)
    check_keys(name, key, value, _EVENT_KEYS, "a key of an event")
    kinds = [k for k in EVENT_KINDS if k in value]
    if len(kinds) != 1:
        raise fail(
            key, name, "an object with exactly one of 'remove', 'move', 'restock'", dict(value)
        )
    kind = kinds[0]
    for k in ("week", "day"):
        if k not in value:
            raise fail_text(f"{key}.{k}", name, "given", "no such key")
    for k in ("to", "from"):
        if k in value and not isinstance(value[k], str):
            raise fail(f"{key}.{k}", name, "a context name", value[k])
    item = value[kind]
    if not isinstance(item, str) or not item:
        raise fail(f"{key}.{kind}", name, "an item name", item)
    return Event(
        week=value["week"],
        day=value["day"],
        kind=kind,  # type: ignore[arg-type]  # narrowed by EVENT_KINDS above
        item=item,
        to=value.get("to"),
        source=value.get("from"),
    )


def _perception(name: str, p: Any) -> Perception:
    if isinstance(p, str):
        if p not in NOISE_PRESETS:
            raise ScenarioError(
                f"The 'perception' key of {who(name)} must be a preset "
                f"({', '.join(NOISE_PRESETS)}) or an object. Got {show(p)} instead"
                + (did_you_mean(p, tuple(NOISE_PRESETS)) or ".")
            )
        return NOISE_PRESETS[p]
    if not isinstance(p, Mapping):
        raise fail("perception", name, "an object or a preset name", p)
    check_keys(name, "perception", p, _PERCEPTION_KEYS, "a noise rate")
    vals = {**NOISE_PRESETS["default"].to_dict(), **p}
    limits = {"miss": 1.0, "confuse": 1.0, "spurious_per_visit": MAX_SPURIOUS_PER_VISIT}
    for k, v in vals.items():
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 <= v <= limits[k]:
            raise fail(f"perception.{k}", name, f"a number in [0, {limits[k]:g}]", v)
    if vals["miss"] + vals["confuse"] > 1.0 + 1e-12:
        raise fail(
            "perception",
            name,
            "rates whose 'miss' and 'confuse' sum to at most 1 (they are exclusive outcomes)",
            {"miss": vals["miss"], "confuse": vals["confuse"]},
        )
    return Perception(**vals)


def _user_list(name: str, ul: Any) -> UserList:
    if not isinstance(ul, Mapping):
        raise fail("user_list", name, "an object with 'week' and 'items'", ul)
    check_keys(name, "user_list", ul, _USER_LIST_KEYS, "a key of a user list")
    for k in _USER_LIST_KEYS:
        if k not in ul:
            raise fail_text(f"user_list.{k}", name, "given", "no such key")
    items = ul["items"]
    if not isinstance(items, list):
        raise fail("user_list.items", name, "a list of item names", items)
    if len(items) > MAX_USER_LIST_ITEMS:
        raise fail_text(
            "user_list.items",
            name,
            f"a list of at most {MAX_USER_LIST_ITEMS} items",
            f"{len(items)}",
        )
    return UserList(week=ul["week"], items=tuple(items))


def scenario_fields(data: Mapping[str, Any]) -> dict[str, Any]:
    """The keyword arguments of :class:`~ctxmem.sim.scenario.Scenario` for the mapping
    ``data``, every key checked as :func:`~ctxmem.sim.scenario.scenario_from_dict` says (a
    :class:`ScenarioError` names the key path and the value at fault)."""
    if not isinstance(data, Mapping):
        raise ScenarioError(
            f"A scenario must be a JSON object{in_file()}. Got {show(data)} instead."
        )
    name = data.get("name", "<unnamed>")
    problem = name_problem(name)
    if problem is not None:
        raise ScenarioError(
            f"The 'name' key of a scenario{in_file()} must be {problem}. Got {show(name)} instead."
        )
    check_keys(name, "", data, SCENARIO_KEYS, "a key of a scenario")
    if "contexts" not in data:
        raise fail_text("contexts", name, "given", "no such key")
    kw: dict[str, Any] = {"name": name}
    if "description" in data:
        kw["description"] = data["description"]
    kw["contexts"] = _layout(name, "contexts", data["contexts"])
    kw["storage"] = _layout(name, "storage", data.get("storage", {}))
    for key in (*_COUNTS, "patrol", "reasoner", "window", "check_within"):
        if key in data:
            kw[key] = data[key]
    if "perception" in data:
        kw["perception"] = _perception(name, data["perception"])
    events = data.get("events", [])
    if not isinstance(events, list):
        raise fail("events", name, "a list of events", events)
    if len(events) > MAX_EVENTS:
        raise fail_text("events", name, f"a list of at most {MAX_EVENTS} events", f"{len(events)}")
    kw["events"] = tuple(_event(name, i, e) for i, e in enumerate(events))
    if data.get("user_list") is not None:
        kw["user_list"] = _user_list(name, data["user_list"])
    return kw
