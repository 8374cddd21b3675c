"""The household world and its truth, for each event kind and each experiment."""

from __future__ import annotations

from typing import Any

from hypothesis import given
from hypothesis import strategies as st

from ctxmem.sim.scenario import Event, Scenario, builtin_scenario, scenario_from_dict
from ctxmem.sim.world import Truth, World

HOUSE: dict[str, Any] = {
    "name": "hand",
    "contexts": {
        "office": ["book", "stapler"],
        "kitchen": ["milk", "apple", "cereal"],
        "dining": [],
    },
    "storage": {"store": ["cereal", "stapler"]},
}


def world_after(events: list[dict[str, Any]], days: int = 6) -> World:
    s = scenario_from_dict({**HOUSE, "events": events})
    w = World(s)
    for day in range(1, days + 1):
        w.start_day(1, day)
    return w


def test_initial_layout_has_nothing_missing() -> None:
    assert world_after([]).truth() == Truth((), ())


def test_remove_takes_every_patrolled_copy() -> None:
    w = world_after(
        [
            {"week": 1, "day": 1, "restock": "milk", "to": "dining"},
            {"week": 1, "day": 2, "remove": "milk"},
        ]
    )
    assert w.truth() == Truth(missing=("milk",), in_storage=())
    assert w.where("milk") == ()


def test_remove_of_an_item_with_a_spare_is_in_storage() -> None:
    w = world_after([{"week": 1, "day": 3, "remove": "cereal"}])
    assert w.truth() == Truth(missing=(), in_storage=("cereal",))
    assert w.where("cereal") == ("store",)


def test_remove_from_one_context_only() -> None:
    # a spare taken out of storage: nothing is gone from the patrolled contexts
    w = world_after([{"week": 1, "day": 1, "remove": "cereal", "from": "store"}])
    assert w.truth() == Truth((), ())
    w = world_after(
        [
            {"week": 1, "day": 1, "remove": "cereal", "from": "store"},
            {"week": 1, "day": 2, "remove": "cereal", "from": "kitchen"},
        ]
    )
    assert w.truth() == Truth(missing=("cereal",), in_storage=())
    # removing from a context that does not hold it is refused (tests/sim/test_scenario.py)


def test_move_is_not_missing() -> None:
    w = world_after([{"week": 1, "day": 1, "move": "apple", "to": "dining"}])
    assert w.truth() == Truth((), ())
    assert w.objects("dining") == ["apple"] and "apple" not in w.objects("kitchen")


def test_move_into_storage_is_in_storage() -> None:
    w = world_after([{"week": 1, "day": 1, "move": "book", "to": "store"}])
    assert w.truth() == Truth(missing=(), in_storage=("book",))


def test_restock_brings_an_item_back() -> None:
    w = world_after(
        [
            {"week": 1, "day": 1, "remove": "milk"},
            {"week": 1, "day": 4, "restock": "milk", "to": "kitchen"},
        ]
    )
    assert w.truth() == Truth((), ())
    # restock without "to" goes to the item's initial home
    w = world_after(
        [{"week": 1, "day": 1, "remove": "milk"}, {"week": 1, "day": 4, "restock": "milk"}]
    )
    assert w.objects("kitchen").count("milk") == 1


def test_truth_depends_on_the_day() -> None:
    events = [{"week": 1, "day": 4, "remove": "apple"}]
    assert world_after(events, days=3).truth() == Truth((), ())
    assert world_after(events, days=4).truth() == Truth(("apple",), ())


def test_each_week_starts_from_the_initial_layout() -> None:
    s = scenario_from_dict(
        {**HOUSE, "weeks": 2, "events": [{"week": 1, "day": 1, "remove": "milk"}]}
    )
    w = World(s)
    w.start_day(1, 1)
    assert w.truth().missing == ("milk",)
    w.start_week()
    w.start_day(2, 1)
    assert w.truth() == Truth((), ())


# Truly missing after day 6 of each week (docs/simulator.md, "Truth and metrics")
EXPECTED = {
    1: [
        ({"banana", "cereal", "milk"}, set()),
        ({"apple", "honey", "orange", "banana"}, set()),
        ({"banana", "milk", "cereal", "mouse"}, set()),
    ],
    2: [({"milk"}, set()), ({"banana"}, set()), ({"orange", "stapler"}, set())],
    3: [({"milk", "apple"}, {"cereal", "stapler"})],
}


def test_each_experiment_truth_after_day_6() -> None:
    for n, weeks in EXPECTED.items():
        s = builtin_scenario(n)
        w = World(s)
        assert s.weeks == len(weeks)
        for week, (missing, stored) in enumerate(weeks, start=1):
            w.start_week()
            for day in range(1, 7):
                w.start_day(week, day)
            t = w.truth()
            assert set(t.missing) == missing, (n, week)
            assert set(t.in_storage) == stored, (n, week)


def test_experiment_2_moved_items_are_never_missing_midweek() -> None:
    s = builtin_scenario(2)
    w = World(s)
    w.start_week()
    w.start_day(1, 1)
    assert w.truth() == Truth((), ())  # cereal only moved to the dining area
    assert w.where("cereal") == ("dining_area",)


# -- a property: World's truth is the set computation over an independent model ------------

PATROLLED = ("office", "kitchen", "dining")
ALL = (*PATROLLED, "store")
ITEMS = ("book", "stapler", "milk", "apple", "cereal")


@st.composite
def event_lists(draw: Any) -> list[Event]:
    n = draw(st.integers(0, 12))
    days = sorted(draw(st.lists(st.integers(1, 6), min_size=n, max_size=n)))
    out = []
    for d in days:
        kind = draw(st.sampled_from(["remove", "move", "restock"]))
        item = draw(st.sampled_from(ITEMS))
        if kind == "remove":
            src = draw(st.one_of(st.none(), st.sampled_from(ALL)))
            out.append(Event(1, d, "remove", item, source=src))
        else:
            out.append(Event(1, d, kind, item, to=draw(st.sampled_from(ALL))))
    return out


@given(event_lists())
def test_truth_is_the_set_computation(events: list[Event]) -> None:
    base = scenario_from_dict(HOUSE)
    # the reference: a plain list of (context, item) copies
    copies = [(c, o) for c, objs in base.contexts + base.storage for o in objs]
    kept = []
    for e in events:
        patrolled_copies = [x for x in copies if x[1] == e.item and x[0] in PATROLLED]
        if e.kind == "move" and {c for c, _ in patrolled_copies} <= {e.to}:
            continue  # nothing to move, or nothing would change: the scenario rejects it
        if e.kind == "remove" and not [
            x for x in copies if x[1] == e.item and x[0] in ((e.source,) if e.source else PATROLLED)
        ]:
            continue  # nothing to remove: the scenario rejects it
        kept.append(e)
        if e.kind == "remove":
            where = (e.source,) if e.source else PATROLLED
            copies = [x for x in copies if not (x[1] == e.item and x[0] in where)]
        elif e.kind == "move":
            copies = [x for x in copies if x not in patrolled_copies]
            copies += [(e.to, e.item)] * len(patrolled_copies)  # type: ignore[list-item]
        else:
            copies.append((e.to, e.item))  # type: ignore[arg-type]
    s: Scenario = base.replace(events=tuple(kept))
    w = World(s)
    for day in range(1, 7):
        w.start_day(1, day)
    here = {o for c, o in copies if c in PATROLLED}
    stored = {o for c, o in copies if c == "store"}
    gone = set(ITEMS) - here
    assert w.truth() == Truth(tuple(sorted(gone - stored)), tuple(sorted(gone & stored)))
    for c in ALL:
        assert w.objects(c) == sorted(o for cc, o in copies if cc == c)
