"""Scenario files: a household, its week of events, and how the robot is run.

A scenario is a JSON document (shape in ``PROTOCOL.md`` and ``docs/simulator.md``)
loaded into a frozen, self-checking :class:`Scenario`. Everything that can be
wrong with a scenario is found here, before a run starts: an unknown context
in an event, an item the household does not hold, a day outside the week, a
``move`` of an item that is no longer anywhere to move, a wrong type. Each
error is a :class:`~ctxmem.exceptions.ScenarioError` whose message names the
key and the value.

Examples
--------
>>> s = builtin_scenario(1)
>>> s.name, s.weeks, s.days_per_week, s.visits_per_day
('paper-exp1', 3, 6, 3)
>>> s.patrolled
('home_office', 'kitchen', 'dining_area')
>>> scenario_from_dict({"name": "x", "contexts": {"kitchen": ["milk"]},
...                     "events": [{"week": 1, "day": 9, "remove": "milk"}]})
... # doctest: +ELLIPSIS
Traceback (most recent call last):
...
ctxmem.exceptions.ScenarioError: The 'events[0].day' key of scenario 'x' must be ... Got 9 instead.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, Literal

from ctxmem._validation import describe
from ctxmem.exceptions import ScenarioError

__all__ = [
    "BUILTIN_SCENARIOS",
    "EVENT_KINDS",
    "NOISE_PRESETS",
    "Event",
    "Perception",
    "Scenario",
    "UserList",
    "builtin_scenario",
    "load_scenario",
    "resolve_scenario",
    "scenario_from_dict",
]

EventKind = Literal["remove", "move", "restock"]
#: The event kinds a scenario may hold.
EVENT_KINDS: tuple[str, ...] = ("remove", "move", "restock")

#: Experiment number -> the scenario file shipped in ``ctxmem/sim/scenarios``.
BUILTIN_SCENARIOS: dict[int, str] = {1: "paper-exp1", 2: "paper-exp2", 3: "paper-exp3"}

_OWNER = "Perception"


def _fail(key: str, scenario: str, constraint: str, value: Any) -> ScenarioError:
    return ScenarioError(
        f"The {key!r} key of scenario {scenario!r} must be {constraint}. "
        f"Got {describe(value)} instead."
    )


@dataclass(frozen=True, slots=True)
class Perception:
    """The perception noise of a scenario (see :mod:`ctxmem.sim.noise`).

    Parameters
    ----------
    miss : float, default 0.40
        Probability that an object in view is not detected at all.
    confuse : float, default 0.04
        Probability that an object in view is detected with a wrong known
        label (drawn uniformly among the other labels). ``miss + confuse``
        must not exceed 1: the two are exclusive outcomes.
    spurious_per_visit : float, default 0.2
        Mean of the Poisson number of clutter detections per view; each gets
        a known label drawn uniformly.

    Notes
    -----
    The defaults are PROTOCOL.md's preset calibrated to the paper's results;
    :data:`NOISE_PRESETS` holds it and the paper's raw counted rates.
    """

    miss: float = 0.40
    confuse: float = 0.04
    spurious_per_visit: float = 0.2

    def __post_init__(self) -> None:
        for name in ("miss", "confuse"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0.0 <= v <= 1.0:
                raise ScenarioError(
                    f"The {name!r} parameter of {_OWNER} must be a probability in [0, 1]. "
                    f"Got {describe(v)} instead."
                )
            object.__setattr__(self, name, float(v))
        if self.miss + self.confuse > 1.0 + 1e-12:
            raise ScenarioError(
                f"The 'miss' and 'confuse' parameters of {_OWNER} must sum to at most 1. "
                f"Got {self.miss:g} + {self.confuse:g} instead."
            )
        s = self.spurious_per_visit
        if isinstance(s, bool) or not isinstance(s, (int, float)) or not math.isfinite(s) or s < 0:
            raise ScenarioError(
                f"The 'spurious_per_visit' parameter of {_OWNER} must be a finite number "
                f">= 0. Got {describe(s)} instead."
            )
        object.__setattr__(self, "spurious_per_visit", float(s))

    def to_dict(self) -> dict[str, float]:
        """The JSON form (the scenario file's ``perception`` object)."""
        return {
            "miss": self.miss,
            "confuse": self.confuse,
            "spurious_per_visit": self.spurious_per_visit,
        }


#: The two noise presets of PROTOCOL.md: ``default`` (calibrated so that the
#: paper's rule lands near the paper's results) and ``counted`` (the paper's
#: raw error rates, every error a random known label).
NOISE_PRESETS: dict[str, Perception] = {
    "default": Perception(miss=0.40, confuse=0.04, spurious_per_visit=0.2),
    "counted": Perception(miss=0.25, confuse=0.19, spurious_per_visit=0.65),
}


@dataclass(frozen=True, slots=True)
class Event:
    """One change to the household, applied at the start of ``day`` of ``week``.

    Parameters
    ----------
    week, day : int
        1-based week and day of the week.
    kind : {"remove", "move", "restock"}
        ``remove``: every copy of ``item`` leaves the patrolled contexts (or
        only ``source`` when given); ``move``: the patrolled copies of
        ``item`` go to ``to``; ``restock``: one copy of ``item`` is put into
        ``to``.
    item : str
        An object of the household's initial layout.
    to : str or None
        Destination context (``move``, ``restock``).
    source : str or None
        The ``from`` key of a ``remove``: the only context to empty of ``item``.
    """

    week: int
    day: int
    kind: EventKind
    item: str
    to: str | None = None
    source: str | None = None

    def to_dict(self) -> dict[str, Any]:
        """The JSON form of the event."""
        d: dict[str, Any] = {"week": self.week, "day": self.day, self.kind: self.item}
        if self.to is not None:
            d["to"] = self.to
        if self.source is not None:
            d["from"] = self.source
        return d


@dataclass(frozen=True, slots=True)
class UserList:
    """The user's own grocery list, uploaded at the end of ``week``."""

    week: int
    items: tuple[str, ...]


@dataclass(frozen=True)
class Scenario:
    """A simulated household and how the robot patrols it (see ``docs/simulator.md``).

    Build one with :func:`load_scenario`, :func:`scenario_from_dict` or
    :func:`builtin_scenario`; change a field with :meth:`replace`, which checks
    the result again.

    Parameters
    ----------
    name : str
        Shown in tables and JSON.
    contexts : tuple of (context, objects) pairs
        The patrolled contexts and the objects each holds in the initial
        layout (a name listed twice is two copies).
    storage : tuple of (context, objects) pairs
        Storage contexts: taught, not patrolled, looked into at report time.
    weeks, days_per_week, visits_per_day, stcm_days, views_per_context : int
        The calendar, the daily patrol budget, the STCM size in days and the
        number of teaching views per context.
    perception : Perception
        The noise model's rates.
    events : tuple of Event
        In application order (file order; events of a day apply at its start).
    user_list : UserList or None
        The list the user uploads, if any.
    patrol : str
        Name of the patrol policy (:func:`ctxmem.patrol.make_patrol`).
    reasoner : str
        Name of the reasoner the robot's :class:`~ctxmem.household.GroceryReminder` uses.
    window : {"tumbling", "sliding"}
        The STCM window kind.
    """

    name: str
    contexts: tuple[tuple[str, tuple[str, ...]], ...]
    storage: tuple[tuple[str, tuple[str, ...]], ...] = ()
    weeks: int = 1
    days_per_week: int = 6
    visits_per_day: int = 3
    stcm_days: int = 2
    views_per_context: int = 5
    perception: Perception = field(default_factory=Perception)
    events: tuple[Event, ...] = ()
    user_list: UserList | None = None
    patrol: str = "random"
    reasoner: str = "product"
    window: str = "tumbling"

    def __post_init__(self) -> None:
        _check(self)

    # -- views -----------------------------------------------------------------
    @property
    def patrolled(self) -> tuple[str, ...]:
        """Names of the patrolled contexts, in file order."""
        return tuple(c for c, _ in self.contexts)

    @property
    def storage_contexts(self) -> tuple[str, ...]:
        """Names of the storage contexts, in file order."""
        return tuple(c for c, _ in self.storage)

    @property
    def all_contexts(self) -> tuple[str, ...]:
        """Patrolled then storage contexts."""
        return self.patrolled + self.storage_contexts

    @property
    def items(self) -> tuple[str, ...]:
        """The habitually used items: every object the initial layout puts in a
        patrolled context (sorted). Truth and metrics are about these."""
        return tuple(sorted({o for _, objs in self.contexts for o in objs}))

    @property
    def labels(self) -> tuple[str, ...]:
        """Every object category of the household, storage included (sorted):
        the labels the noise model may confuse an object with."""
        return tuple(sorted({o for _, objs in self.contexts + self.storage for o in objs}))

    def layout(self) -> dict[str, list[str]]:
        """The initial layout, every context (patrolled and storage) -> its objects."""
        return {c: list(objs) for c, objs in self.contexts + self.storage}

    def events_on(self, week: int, day: int) -> tuple[Event, ...]:
        """The events applied at the start of ``day`` of ``week``, in order."""
        return tuple(e for e in self.events if e.week == week and e.day == day)

    def replace(self, **changes: Any) -> Scenario:
        """A copy with ``changes`` applied and checked again."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """The scenario as a JSON document that :func:`scenario_from_dict` reads back."""
        d: dict[str, Any] = {
            "name": self.name,
            "contexts": {c: list(o) for c, o in self.contexts},
            "storage": {c: list(o) for c, o in self.storage},
            "weeks": self.weeks,
            "days_per_week": self.days_per_week,
            "visits_per_day": self.visits_per_day,
            "stcm_days": self.stcm_days,
            "views_per_context": self.views_per_context,
            "perception": self.perception.to_dict(),
            "events": [e.to_dict() for e in self.events],
            "patrol": self.patrol,
            "reasoner": self.reasoner,
            "window": self.window,
        }
        if self.user_list is not None:
            d["user_list"] = {"week": self.user_list.week, "items": list(self.user_list.items)}
        return d


# -- checking ----------------------------------------------------------------------


def _check_int(s: Scenario, key: str, value: Any, low: int, high: int | None = None) -> None:
    ok = isinstance(value, int) and not isinstance(value, bool)
    if ok and (value < low or (high is not None and value > high)):
        ok = False
    if not ok:
        rng = f"[{low}, {'inf' if high is None else high}]"
        raise _fail(key, s.name, f"an integer in {rng}", value)


def _check_name(s: Scenario, key: str, value: Any) -> None:
    if not isinstance(value, str) or not value:
        raise _fail(key, s.name, "a non-empty string", value)


def _check(s: Scenario) -> None:
    if not isinstance(s.name, str) or not s.name:
        raise ScenarioError(
            "The 'name' key of a scenario must be a non-empty string. "
            f"Got {describe(s.name)} instead."
        )
    if not s.contexts:
        raise _fail("contexts", s.name, "a non-empty object of patrolled contexts", {})
    seen: set[str] = set()
    for group, pairs in (("contexts", s.contexts), ("storage", s.storage)):
        for ctx, objs in pairs:
            _check_name(s, group, ctx)
            if ctx in seen:
                raise _fail(f"{group}.{ctx}", s.name, "a context named only once", ctx)
            seen.add(ctx)
            for i, o in enumerate(objs):
                _check_name(s, f"{group}.{ctx}[{i}]", o)
    _check_int(s, "weeks", s.weeks, 1)
    _check_int(s, "days_per_week", s.days_per_week, 1)
    _check_int(s, "visits_per_day", s.visits_per_day, 1)
    _check_int(s, "stcm_days", s.stcm_days, 1)
    _check_int(s, "views_per_context", s.views_per_context, 1)
    if not isinstance(s.perception, Perception):
        raise _fail("perception", s.name, "a Perception", s.perception)
    for key in ("patrol", "reasoner"):
        _check_name(s, key, getattr(s, key))
    if s.window not in ("tumbling", "sliding"):
        raise _fail("window", s.name, "one of 'tumbling', 'sliding'", s.window)
    items = set(s.items)
    household = set(s.labels)
    contexts = set(s.all_contexts)
    for i, e in enumerate(s.events):
        key = f"events[{i}]"
        if not isinstance(e, Event):
            raise _fail(key, s.name, "an Event", e)
        _check_int(s, f"{key}.week", e.week, 1, s.weeks)
        _check_int(s, f"{key}.day", e.day, 1, s.days_per_week)
        if e.kind not in EVENT_KINDS:
            raise _fail(key, s.name, "an event with one of 'remove', 'move', 'restock'", e.kind)
        _check_name(s, f"{key}.{e.kind}", e.item)
        if e.item not in household:
            raise _fail(
                f"{key}.{e.kind}",
                s.name,
                f"an item of the household ({', '.join(sorted(household))})",
                e.item,
            )
        if e.kind == "move" and e.to is None:
            raise _fail(f"{key}.to", s.name, "the context the item is moved to", None)
        if e.kind == "remove" and e.to is not None:
            raise _fail(f"{key}.to", s.name, "absent from a 'remove' (use 'from')", e.to)
        if e.kind != "remove" and e.source is not None:
            raise _fail(f"{key}.from", s.name, "absent from a '" + e.kind + "'", e.source)
        for sub, target in (("to", e.to), ("from", e.source)):
            if target is not None and target not in contexts:
                raise _fail(
                    f"{key}.{sub}",
                    s.name,
                    f"a context of the household ({', '.join(s.all_contexts)})",
                    target,
                )
        if e.kind == "restock" and e.to is None and e.item not in items:
            raise _fail(
                f"{key}.to", s.name, "given: the item has no patrolled home to restock", None
            )
    order = [(e.week, e.day) for e in s.events]
    if order != sorted(order):
        bad = next(i for i in range(1, len(order)) if order[i] < order[i - 1])
        raise _fail(
            f"events[{bad}]", s.name, "in calendar order (week, day never going back)", order[bad]
        )
    if s.user_list is not None:
        _check_int(s, "user_list.week", s.user_list.week, 1, s.weeks)
        for i, it in enumerate(s.user_list.items):
            _check_name(s, f"user_list.items[{i}]", it)
    _check_moves(s)


def _check_moves(s: Scenario) -> None:
    """Play the events: a ``move`` needs a patrolled copy to move."""
    from ctxmem.sim.world import World  # local: world imports this module

    world = World(s)
    for week in range(1, s.weeks + 1):
        world.start_week()
        for day in range(1, s.days_per_week + 1):
            for e in s.events_on(week, day):
                if e.kind == "move" and not world.where(e.item, patrolled_only=True):
                    i = s.events.index(e)
                    raise _fail(
                        f"events[{i}].move",
                        s.name,
                        f"an item some patrolled context holds on week {week}, day {day}",
                        e.item,
                    )
                world.apply(e)


# -- parsing -----------------------------------------------------------------------


def _layout(name: str, key: str, value: Any) -> tuple[tuple[str, tuple[str, ...]], ...]:
    if not isinstance(value, Mapping):
        raise _fail(key, name, "an object mapping each context to a list of objects", value)
    out: list[tuple[str, tuple[str, ...]]] = []
    for ctx, objs in value.items():
        if not isinstance(objs, list) or not all(isinstance(o, str) and o for o in objs):
            raise _fail(f"{key}.{ctx}", name, "a list of object names", objs)
        out.append((str(ctx), tuple(objs)))
    return tuple(out)


def _event(name: str, i: int, value: Any) -> Event:
    key = f"events[{i}]"
    if not isinstance(value, Mapping):
        raise _fail(key, name, "an object", value)
    kinds = [k for k in EVENT_KINDS if k in value]
    if len(kinds) != 1:
        raise _fail(
            key, name, "an object with exactly one of 'remove', 'move', 'restock'", dict(value)
        )
    kind = kinds[0]
    for k in ("week", "day"):
        if k not in value:
            raise _fail(f"{key}.{k}", name, "given", None)
    for k in ("to", "from"):
        if k in value and not isinstance(value[k], str):
            raise _fail(f"{key}.{k}", name, "a context name", value[k])
    item = value[kind]
    if not isinstance(item, str) or not item:
        raise _fail(f"{key}.{kind}", name, "an item name", item)
    return Event(
        week=value["week"],
        day=value["day"],
        kind=kind,  # type: ignore[arg-type]  # narrowed by EVENT_KINDS above
        item=item,
        to=value.get("to"),
        source=value.get("from"),
    )


def scenario_from_dict(data: Mapping[str, Any]) -> Scenario:
    """Build and check a :class:`Scenario` from a JSON-shaped mapping.

    Raises
    ------
    ScenarioError
        Naming the key and the value at fault.
    """
    if not isinstance(data, Mapping):
        raise ScenarioError(f"A scenario must be a JSON object. Got {describe(data)} instead.")
    name = data.get("name", "<unnamed>")
    if not isinstance(name, str) or not name:
        raise ScenarioError(
            "The 'name' key of a scenario must be a non-empty string. "
            f"Got {describe(name)} instead."
        )
    if "contexts" not in data:
        raise _fail("contexts", name, "given", None)
    kw: dict[str, Any] = {"name": name}
    kw["contexts"] = _layout(name, "contexts", data["contexts"])
    kw["storage"] = _layout(name, "storage", data.get("storage", {}))
    for key in ("weeks", "days_per_week", "visits_per_day", "stcm_days", "views_per_context"):
        if key in data:
            kw[key] = data[key]
    for key in ("patrol", "reasoner", "window"):
        if key in data:
            kw[key] = data[key]
    if "perception" in data:
        p = data["perception"]
        if isinstance(p, str):
            if p not in NOISE_PRESETS:
                raise _fail(
                    "perception", name, f"a preset ({', '.join(NOISE_PRESETS)}) or an object", p
                )
            kw["perception"] = NOISE_PRESETS[p]
        elif isinstance(p, Mapping):
            unknown = set(p) - {"miss", "confuse", "spurious_per_visit"}
            if unknown:
                raise _fail(
                    f"perception.{sorted(unknown)[0]}",
                    name,
                    "one of 'miss', 'confuse', 'spurious_per_visit'",
                    sorted(unknown)[0],
                )
            base = NOISE_PRESETS["default"]
            vals = {**base.to_dict(), **p}
            for k, v in vals.items():
                if isinstance(v, bool) or not isinstance(v, (int, float)):
                    raise _fail(f"perception.{k}", name, "a number", v)
            try:
                kw["perception"] = Perception(**vals)
            except ScenarioError as e:
                raise ScenarioError(f"In scenario {name!r}, key 'perception': {e}") from e
        else:
            raise _fail("perception", name, "an object or a preset name", p)
    events = data.get("events", [])
    if not isinstance(events, list):
        raise _fail("events", name, "a list of events", events)
    kw["events"] = tuple(_event(name, i, e) for i, e in enumerate(events))
    if "user_list" in data and data["user_list"] is not None:
        ul = data["user_list"]
        if not isinstance(ul, Mapping) or "week" not in ul or "items" not in ul:
            raise _fail("user_list", name, "an object with 'week' and 'items'", ul)
        if not isinstance(ul["items"], list):
            raise _fail("user_list.items", name, "a list of item names", ul["items"])
        kw["user_list"] = UserList(week=ul["week"], items=tuple(ul["items"]))
    return Scenario(**kw)


def load_scenario(path: str | Path) -> Scenario:
    """Read and check a scenario JSON file.

    Raises
    ------
    ScenarioError
        When the file cannot be read, is not JSON, or is not a valid scenario.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as e:
        raise ScenarioError(f"Cannot read the scenario file {str(p)!r}: {e.strerror}.") from e
    try:
        data = json.loads(text)
    except json.JSONDecodeError as e:
        raise ScenarioError(
            f"The scenario file {str(p)!r} is not valid JSON: {e.msg} "
            f"(line {e.lineno}, column {e.colno})."
        ) from e
    return scenario_from_dict(data)


def builtin_scenario(experiment: int | str) -> Scenario:
    """One of the paper's three experiments, as shipped with ctxmem.

    Parameters
    ----------
    experiment : {1, 2, 3} or {"paper-exp1", "paper-exp2", "paper-exp3"}
    """
    if isinstance(experiment, str) and experiment in BUILTIN_SCENARIOS.values():
        stem = experiment
    elif (
        isinstance(experiment, int)
        and not isinstance(experiment, bool)
        and experiment in BUILTIN_SCENARIOS
    ):
        stem = BUILTIN_SCENARIOS[experiment]
    else:
        raise ScenarioError(
            "The 'experiment' parameter of builtin_scenario must be one of 1, 2, 3 "
            f"(or 'paper-exp1', 'paper-exp2', 'paper-exp3'). Got {describe(experiment)} instead."
        )
    text = resources.files("ctxmem.sim").joinpath("scenarios", f"{stem}.json").read_text("utf-8")
    return scenario_from_dict(json.loads(text))


def resolve_scenario(experiment: int | str | Path | Scenario | Mapping[str, Any]) -> Scenario:
    """A scenario from an experiment number or name, a JSON file path, a mapping, or itself."""
    if isinstance(experiment, Scenario):
        return experiment
    if isinstance(experiment, Mapping):
        return scenario_from_dict(experiment)
    if isinstance(experiment, int) and not isinstance(experiment, bool):
        return builtin_scenario(experiment)
    if isinstance(experiment, str):
        if experiment in BUILTIN_SCENARIOS.values():
            return builtin_scenario(experiment)
        if experiment.isdigit():
            return builtin_scenario(int(experiment))
        return load_scenario(experiment)
    if isinstance(experiment, Path):
        return load_scenario(experiment)
    raise ScenarioError(
        "The 'experiment' parameter must be 1, 2, 3, a scenario name, a path or a Scenario. "
        f"Got {describe(experiment)} instead."
    )
