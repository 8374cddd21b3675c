"""Scenario files: a household, its weeks of events, and how the robot is run.

A scenario is a JSON document (every key is listed in ``docs/simulator.md``)
loaded into a frozen, self-checking :class:`Scenario`. Everything that can be
wrong with a scenario is found here, before a run starts, and reported as a
:class:`~ctxmem.exceptions.ScenarioError` whose message names the file, the key
path and the value:

* the file itself: missing, a folder, too big (:data:`MAX_FILE_BYTES`), empty,
  not UTF-8, not JSON, nested too deep, a number too long to be a count, a
  ``NaN`` or ``Infinity``, a key given twice in one object;
* the shape: an unknown or misspelt key anywhere (with the nearest valid key
  suggested), a wrong type (a string, a bool or a float for a count), a size
  above its documented limit (the ``MAX_*`` constants), a run whose
  :func:`estimate_work` exceeds :data:`MAX_WORK_PER_RUN`;
* the meaning: an unknown context or item in an event, a day outside the week,
  an STCM longer than the week, patrolled contexts that hold no item, events
  out of calendar order, and an event that cannot apply to the household as
  the earlier events left it (a ``remove … from`` a context that does not hold
  the item, a ``move`` of an item no patrolled context holds, a ``move`` to
  where every copy already is).

This module owns :class:`Scenario`, what its events mean (:class:`Layout`), the
estimate of its work, the checks of its meaning and the loading of scenarios; the
limits, the value types (:class:`Perception`, :class:`Event`, :class:`UserList`)
and the wording of the messages live in :mod:`ctxmem.sim._scenario_parts`, the
reading of a mapping's keys in :mod:`ctxmem.sim._scenario_parse`, and the strict,
bounded JSON reading of a file in :mod:`ctxmem._json`; every public name is
importable from here.

Examples
--------
>>> s = builtin_scenario(1)
>>> s.name, s.weeks, s.days_per_week, s.visits_per_day
('paper-exp1', 3, 6, 3)
>>> s.patrolled
('home_office', 'kitchen', 'dining_area')
>>> estimate_work(s)
219
>>> scenario_from_dict({"name": "x", "contexts": {"kitchen": ["milk"]},
...                     "events": [{"week": 1, "day": 9, "remove": "milk"}]})
... # doctest: +ELLIPSIS
Traceback (most recent call last):
...
ctxmem.exceptions.ScenarioError: The 'events[0].day' key of scenario 'x' must be ... Got 9 instead.
>>> scenario_from_dict({"name": "x", "contexts": {"kitchen": ["milk"]}, "visits_perday": 4})
... # doctest: +ELLIPSIS
Traceback (most recent call last):
...
ctxmem.exceptions.ScenarioError: The 'visits_perday' key ... did you mean 'visits_per_day'?
"""

from __future__ import annotations

import dataclasses
import math
import unicodedata
from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from ctxmem._json import parse_strict, read_text
from ctxmem._validation import did_you_mean
from ctxmem.encoding import normalize_name
from ctxmem.exceptions import ScenarioError, ValidationError
from ctxmem.sim._scenario_parse import scenario_fields
from ctxmem.sim._scenario_parts import (
    EVENT_KINDS,
    LIMITS,
    MAX_CONTEXTS,
    MAX_DAYS_PER_WEEK,
    MAX_DESCRIPTION_LENGTH,
    MAX_EVENTS,
    MAX_FILE_BYTES,
    MAX_JSON_DEPTH,
    MAX_NAME_LENGTH,
    MAX_NUMBER_DIGITS,
    MAX_OBJECTS,
    MAX_SPURIOUS_PER_VISIT,
    MAX_USER_LIST_ITEMS,
    MAX_VIEWS_PER_CONTEXT,
    MAX_VISITS_PER_DAY,
    MAX_WEEKS,
    MAX_WORK_PER_RUN,
    NOISE_PRESETS,
    SCENARIO_KEYS,
    SUSTAIN_EPOCHS,
    Event,
    Perception,
    UserList,
    fail,
    fail_text,
    in_file,
    name_problem,
    show,
    source_file,
    who,
)

__all__ = [
    "BUILTIN_SCENARIOS",
    "EVENT_KINDS",
    "EXAMPLE_SCENARIO",
    "HOUSEHOLD_SCENARIOS",
    "LIMITS",
    "MAX_CONTEXTS",
    "MAX_DAYS_PER_WEEK",
    "MAX_DESCRIPTION_LENGTH",
    "MAX_EVENTS",
    "MAX_FILE_BYTES",
    "MAX_JSON_DEPTH",
    "MAX_NAME_LENGTH",
    "MAX_NUMBER_DIGITS",
    "MAX_OBJECTS",
    "MAX_SPURIOUS_PER_VISIT",
    "MAX_USER_LIST_ITEMS",
    "MAX_VIEWS_PER_CONTEXT",
    "MAX_VISITS_PER_DAY",
    "MAX_WEEKS",
    "MAX_WORK_PER_RUN",
    "NOISE_PRESETS",
    "SCENARIO_KEYS",
    "SUSTAIN_EPOCHS",
    "Event",
    "Layout",
    "Perception",
    "Scenario",
    "UserList",
    "builtin_scenario",
    "estimate_work",
    "load_scenario",
    "resolve_scenario",
    "scenario_from_dict",
    "scenario_to_dict",
]

#: Experiment number -> the scenario file shipped in ``ctxmem/sim/scenarios``.
BUILTIN_SCENARIOS: dict[int, str] = {1: "paper-exp1", 2: "paper-exp2", 3: "paper-exp3"}

#: Households shipped beside the paper's experiments, each built to test one way a home
#: differs from the paper's (``docs/households.md``): name -> what it tests. Load one by
#: name with :func:`builtin_scenario` or ``ctxmem simulate NAME``.
HOUSEHOLD_SCENARIOS: dict[str, str] = {
    "large-home": "8 patrolled rooms + 2 storage spaces, 40 items, 4 weeks, 6 visits a day",
    "two-places": "items with a copy in two rooms: one copy gone is not a reminder",
    "noisy-detector": "miss 0.55, confuse 0.15, one phantom object a visit",
    "frequent-moves": "one or two items carried to another room every day",
    "nothing-missing": "only moves for two weeks: every reminder is a false alarm",
    "spare-runs-out": "spares in the pantry fetched, then used up themselves",
}

#: The example household shipped next to the paper's experiments (a flat with a
#: storage cupboard and a few events); ``load_scenario(EXAMPLE_SCENARIO)`` reads it.
EXAMPLE_SCENARIO: Path = Path(__file__).parent / "scenarios" / "example-house.json"

_WINDOWS = ("tumbling", "sliding")


def _fold(name: str) -> str:
    """The form two names must not share: the one the runtime compares names by."""
    return normalize_name(name)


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
        layout (a name listed twice is two copies). At least one object.
    storage : tuple of (context, objects) pairs
        Storage contexts: taught, not patrolled, looked into at report time.
    weeks, days_per_week, visits_per_day, stcm_days, views_per_context : int
        The calendar, the daily patrol budget, the STCM size in days (at most
        the week) and the number of teaching views per context; each at most
        its ``MAX_*`` limit.
    perception : Perception
        The noise model's rates.
    events : tuple of Event
        In application order (file order; events of a day apply at its start).
        Each must apply to the layout the earlier events of its week left.
    user_list : UserList or None
        The list the user uploads, if any.
    patrol : str
        Name of the patrol policy (:func:`ctxmem.reasoning.patrol.make_patrol`).
    reasoner : str
        Name of the reasoner the robot's :class:`~ctxmem.runtime.GroceryReminder` uses.
    window : {"tumbling", "sliding"}
        The STCM window kind.
    check_within : int or None
        The runtime's ``check_within`` (:class:`~ctxmem.runtime.GroceryReminder`):
        ``None``, its default (an item not checked within the window is
        ``unchecked``, not on the list to buy); ``0``, the paper's list, every
        reported item on it.
    description : str
        Free text for people; not part of what the scenario means, so two
        scenarios that differ only in it compare equal.

    Raises
    ------
    ScenarioError
        Naming the key and the value at fault.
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
    check_within: int | None = None
    description: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        _check(self)
        by_day: dict[tuple[int, int], list[Event]] = {}
        for e in self.events:
            by_day.setdefault((e.week, e.day), []).append(e)
        index = {k: tuple(v) for k, v in by_day.items()}
        object.__setattr__(self, "_events_by_day", index)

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
        index: dict[tuple[int, int], tuple[Event, ...]] = self.__dict__["_events_by_day"]
        return index.get((week, day), ())

    def replace(self, **changes: Any) -> Scenario:
        """A copy with ``changes`` applied and checked again."""
        unknown = [k for k in changes if k not in _FIELDS]
        if unknown:
            raise ScenarioError(
                f"The {unknown[0]!r} field of {who(self.name)} must be one of "
                f"{', '.join(_FIELDS)}. Got {unknown[0]!r} instead"
                + (did_you_mean(unknown[0], _FIELDS) or ".")
            )
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """The scenario as a JSON document that :func:`scenario_from_dict` reads back."""
        d: dict[str, Any] = {"name": self.name}
        if self.description:
            d["description"] = self.description
        d.update(
            {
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
        )
        if self.check_within is not None:
            d["check_within"] = self.check_within
        if self.user_list is not None:
            d["user_list"] = {"week": self.user_list.week, "items": list(self.user_list.items)}
        return d


_FIELDS: tuple[str, ...] = tuple(f.name for f in dataclasses.fields(Scenario))


class Layout:
    """Where every object of a scenario's household is, as its events leave it.

    Each week starts again from the initial layout (:meth:`start_week`); :meth:`apply`
    plays one event. It is what a scenario's events *mean*: loading a scenario plays
    them in order to check that each changes something, and the simulated world
    (:class:`~ctxmem.sim.world.World`) is a layout that the days pass over.

    Parameters
    ----------
    scenario : Scenario
    """

    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        self._initial: dict[str, Counter[str]] = {
            c: Counter(objs) for c, objs in scenario.contexts + scenario.storage
        }
        self._home: dict[str, str] = {}
        for c, objs in scenario.contexts:
            for o in objs:
                self._home.setdefault(o, c)
        self.state: dict[str, Counter[str]] = {}
        self.start_week()

    def start_week(self) -> None:
        """Back to the initial layout (the user has shopped and tidied up)."""
        self.state = {c: Counter(n) for c, n in self._initial.items()}

    def apply(self, event: Event) -> None:
        """Apply one event (see :class:`Event`)."""
        patrolled = self.scenario.patrolled
        item = event.item
        if event.kind == "remove":
            for c in (event.source,) if event.source is not None else patrolled:
                self.state[c].pop(item, None)
        elif event.kind == "move":
            to = event.to if event.to is not None else self._home[item]
            n = sum(self.state[c].pop(item, 0) for c in patrolled)
            if n:
                self.state[to][item] += n
        else:  # restock
            to = event.to if event.to is not None else self._home[item]
            self.state[to][item] += 1

    def objects(self, context: str) -> list[str]:
        """The objects in ``context`` now, one entry per copy (sorted)."""
        return sorted(self.state[context].elements())

    def where(self, item: str, *, patrolled_only: bool = False) -> tuple[str, ...]:
        """The contexts holding ``item`` now."""
        ctxs = self.scenario.patrolled if patrolled_only else self.scenario.all_contexts
        return tuple(c for c in ctxs if self.state[c][item] > 0)


def estimate_work(scenario: Scenario, seeds: int = 1) -> int:
    """The work of running ``scenario`` over ``seeds`` seeds, in units of about 0.1 ms.

    One unit is about 0.1 ms of one core (measured on a shared 2-core VM; the
    estimate is good to a factor of about 10 either way, since SUSTAIN recruits
    a number of clusters that depends on the views). Per seed it counts

    * the **views** the robot takes: ``views_per_context`` teaching views of
      every context, patrolled and storage; ``weeks × days_per_week ×
      visits_per_day`` patrol views; one look into every storage context a
      day (as if a report were made every day: an upper bound). A view costs
      one unit per 10 object labels of the household, and at least one;
    * the **SUSTAIN learning trials**: each teaching view once per epoch
      (:data:`SUSTAIN_EPOCHS`). A trial compares the view with every cluster
      on the objects they hold (SUSTAIN skips the units both leave at zero);
      with up to one cluster per teaching view, it costs ``teaching views ×
      objects per context / 7 500`` units, and at least one.

    A scenario refuses to need more than :data:`MAX_WORK_PER_RUN` units per
    seed; callers running many seeds use the estimate to refuse or warn
    before starting.

    Parameters
    ----------
    scenario : Scenario
    seeds : int, default 1
        Number of seeds (runs), at least 0.

    Returns
    -------
    int
        The estimated units of work of all the runs.

    Raises
    ------
    ValidationError
        When ``scenario`` is not a Scenario or ``seeds`` not an integer >= 0.

    Examples
    --------
    The paper's Exp. 1 (10 labels; 3 contexts x 5 teaching views, 150 trials;
    3 weeks x 6 days x 3 visits) is about 22 ms a run:

    >>> s = builtin_scenario(1)
    >>> estimate_work(s), 15 + 54 + 150
    (219, 219)
    >>> estimate_work(s, seeds=100)
    21900
    """
    if not isinstance(scenario, Scenario):
        raise ValidationError(
            f"The 'scenario' parameter of estimate_work must be a Scenario. "
            f"Got {show(scenario)} instead."
        )
    if isinstance(seeds, bool) or not isinstance(seeds, int) or seeds < 0:
        raise ValidationError(
            f"The 'seeds' parameter of estimate_work must be an integer >= 0. "
            f"Got {show(seeds)} instead."
        )
    return _work(scenario) * seeds


# Cost model of estimate_work, calibrated on runs of 3 to 40 contexts and 12 to
# 150 labels: a view's cost grows with the labels it is encoded over. A SUSTAIN
# trial's grows with clusters x the objects a view holds, since SUSTAIN learns a
# household from the non-zero units of each view and cluster only (clusters are
# bounded by teaching views); 30 contexts x 50 objects learn in about 0.1 ms a trial.
_LABELS_PER_VIEW_UNIT = 10
_TRIAL_OPS_PER_UNIT = 7_500


def _work_parts(s: Scenario) -> tuple[int, int, int]:
    """(views, SUSTAIN trials, labels) of one run."""
    teaching = s.views_per_context * len(s.all_contexts)
    days = s.weeks * s.days_per_week
    views = teaching + days * s.visits_per_day + days * len(s.storage_contexts)
    return views, teaching * SUSTAIN_EPOCHS, len(s.labels)


def _work(s: Scenario) -> int:
    views, trials, labels = _work_parts(s)
    teaching = trials // SUSTAIN_EPOCHS
    view_cost = max(1.0, labels / _LABELS_PER_VIEW_UNIT)
    held = [len(objs) for _, objs in s.contexts + s.storage]
    per_view = sum(held) / max(1, len(held))
    trial_cost = max(1.0, teaching * per_view / _TRIAL_OPS_PER_UNIT)
    return math.ceil(views * view_cost + trials * trial_cost)


# -- checking ----------------------------------------------------------------------


def _check_int(s: Scenario, key: str, value: Any, low: int, high: int, why: str = "") -> None:
    ok = isinstance(value, int) and not isinstance(value, bool) and low <= value <= high
    if not ok:
        raise fail(key, s.name, f"an integer in [{low}, {high}]{why}", value)


def _check_name(s: Scenario, key: str, value: Any) -> None:
    problem = name_problem(value)
    if problem is not None:
        raise fail(key, s.name, problem, value)


def _check_layout(s: Scenario) -> None:
    for group in ("contexts", "storage"):
        pairs = getattr(s, group)
        if not isinstance(pairs, tuple) or not all(
            isinstance(p, tuple) and len(p) == 2 and isinstance(p[1], tuple) for p in pairs
        ):
            raise fail(group, s.name, "a tuple of (context, tuple of objects) pairs", pairs)
    if not s.contexts:
        raise fail("contexts", s.name, "a non-empty object of patrolled contexts", {})
    n_contexts = len(s.contexts) + len(s.storage)
    if n_contexts > MAX_CONTEXTS:
        raise fail_text(
            "contexts",
            s.name,
            f"at most {MAX_CONTEXTS} contexts, patrolled and storage together",
            f"{n_contexts}",
        )
    n_objects = sum(len(o) for _, o in s.contexts + s.storage)
    if n_objects > MAX_OBJECTS:
        raise fail_text(
            "contexts",
            s.name,
            f"at most {MAX_OBJECTS} objects, every context together",
            f"{n_objects}",
        )
    seen: dict[str, str] = {}
    labels: dict[str, str] = {}
    for group, pairs in (("contexts", s.contexts), ("storage", s.storage)):
        for ctx, objs in pairs:
            _check_name(s, group, ctx)
            if _fold(ctx) in seen:
                first = seen[_fold(ctx)]
                what = "a context named only once" + (
                    ""
                    if first == ctx
                    else f" (it differs from {first!r} only by case, spacing or Unicode form)"
                )
                raise fail(f"{group}.{ctx}", s.name, what, ctx)
            seen[_fold(ctx)] = ctx
            for i, o in enumerate(objs):
                _check_name(s, f"{group}.{ctx}[{i}]", o)
                other = labels.setdefault(_fold(o), o)
                if other != o:
                    raise fail(
                        f"{group}.{ctx}[{i}]",
                        s.name,
                        f"spelt like {other!r} elsewhere (names that differ only by case, "
                        "spacing or Unicode form are one item)",
                        o,
                    )
    if not any(objs for _, objs in s.contexts):
        raise fail(
            "contexts",
            s.name,
            "a layout where the patrolled contexts hold at least one object "
            "(there would be nothing to miss)",
            {c: list(o) for c, o in s.contexts},
        )


def _check_event(
    s: Scenario, i: int, e: Any, household: set[str], items: set[str], contexts: set[str]
) -> None:
    key = f"events[{i}]"
    if not isinstance(e, Event):
        raise fail(key, s.name, "an Event", e)
    _check_int(s, f"{key}.week", e.week, 1, s.weeks, " (a week of the run)")
    _check_int(s, f"{key}.day", e.day, 1, s.days_per_week, " (a day of the week)")
    if e.kind not in EVENT_KINDS:
        raise fail(key, s.name, "an event with one of 'remove', 'move', 'restock'", e.kind)
    _check_name(s, f"{key}.{e.kind}", e.item)
    if e.item not in household:
        raise ScenarioError(
            f"The '{key}.{e.kind}' key of {who(s.name)} must be an item of the household "
            f"({', '.join(sorted(household))}). Got {show(e.item)} instead"
            + (did_you_mean(e.item, sorted(household)) or ".")
        )
    if e.kind == "move" and e.to is None:
        raise fail(f"{key}.to", s.name, "the context the item is moved to", None)
    if e.kind == "remove" and e.to is not None:
        raise fail(f"{key}.to", s.name, "absent from a 'remove' (use 'from')", e.to)
    if e.kind != "remove" and e.source is not None:
        raise fail(f"{key}.from", s.name, "absent from a '" + e.kind + "'", e.source)
    for sub, target in (("to", e.to), ("from", e.source)):
        if target is not None and target not in contexts:
            raise ScenarioError(
                f"The '{key}.{sub}' key of {who(s.name)} must be a context of the household "
                f"({', '.join(s.all_contexts)}). Got {show(target)} instead"
                + (did_you_mean(target, s.all_contexts) or ".")
            )
    if e.kind == "restock" and e.to is None and e.item not in items:
        raise fail(f"{key}.to", s.name, "given: the item has no patrolled home to restock", None)


def _check(s: Scenario) -> None:
    problem = name_problem(s.name)
    if problem is not None:
        raise ScenarioError(
            f"The 'name' key of a scenario{in_file()} must be {problem}. "
            f"Got {show(s.name)} instead."
        )
    desc = s.description
    if not isinstance(desc, str) or len(desc) > MAX_DESCRIPTION_LENGTH:
        raise fail(
            "description", s.name, f"a string of at most {MAX_DESCRIPTION_LENGTH} characters", desc
        )
    if any(unicodedata.category(ch) == "Cs" for ch in desc):
        raise fail("description", s.name, "text without lone surrogates", desc)
    _check_int(s, "weeks", s.weeks, 1, MAX_WEEKS)
    _check_int(s, "days_per_week", s.days_per_week, 1, MAX_DAYS_PER_WEEK)
    _check_int(s, "visits_per_day", s.visits_per_day, 1, MAX_VISITS_PER_DAY)
    _check_int(s, "stcm_days", s.stcm_days, 1, s.days_per_week, " (no longer than days_per_week)")
    _check_int(s, "views_per_context", s.views_per_context, 1, MAX_VIEWS_PER_CONTEXT)
    _check_layout(s)
    if not isinstance(s.perception, Perception):
        raise fail("perception", s.name, "a Perception", s.perception)
    for key in ("patrol", "reasoner"):
        _check_name(s, key, getattr(s, key))
    if s.window not in _WINDOWS:
        raise fail("window", s.name, "one of 'tumbling', 'sliding'", s.window)
    if s.check_within is not None:
        _check_int(s, "check_within", s.check_within, 0, MAX_DAYS_PER_WEEK * MAX_WEEKS)
    work = _work(s)
    if work > MAX_WORK_PER_RUN:
        views, trials, labels = _work_parts(s)
        raise ScenarioError(
            f"The {who(s.name)} must need at most {MAX_WORK_PER_RUN:,} units of work per run "
            f"(about {MAX_WORK_PER_RUN // 10_000} s). Got {work:,} instead: {views:,} views "
            f"and {trials:,} SUSTAIN learning trials over {labels} object labels. Lower weeks, "
            "days_per_week, visits_per_day or views_per_context, or use fewer contexts or objects."
        )
    if not isinstance(s.events, tuple):
        raise fail("events", s.name, "a tuple of Event", s.events)
    if len(s.events) > MAX_EVENTS:
        raise fail_text("events", s.name, f"at most {MAX_EVENTS} events", f"{len(s.events)}")
    household, items, contexts = set(s.labels), set(s.items), set(s.all_contexts)
    for i, e in enumerate(s.events):
        _check_event(s, i, e, household, items, contexts)
    order = [(e.week, e.day) for e in s.events]
    if order != sorted(order):
        bad = next(i for i in range(1, len(order)) if order[i] < order[i - 1])
        raise fail(
            f"events[{bad}]", s.name, "in calendar order (week, day never going back)", order[bad]
        )
    ul = s.user_list
    if ul is not None:
        if not isinstance(ul, UserList) or not isinstance(ul.items, tuple):
            raise fail("user_list", s.name, "a UserList", ul)
        _check_int(s, "user_list.week", ul.week, 1, s.weeks, " (a week of the run)")
        if len(ul.items) > MAX_USER_LIST_ITEMS:
            raise fail_text(
                "user_list.items",
                s.name,
                f"at most {MAX_USER_LIST_ITEMS} items",
                f"{len(ul.items)}",
            )
        for i, it in enumerate(ul.items):
            _check_name(s, f"user_list.items[{i}]", it)
    _check_events_apply(s)


def _check_events_apply(s: Scenario) -> None:
    """Play the events in order: each must change the layout the earlier ones left."""
    world = Layout(s)
    week = 0
    for i, e in enumerate(s.events):
        if e.week != week:
            world.start_week()  # every week starts again from the initial layout
            week = e.week
        when = f"on week {e.week}, day {e.day}"
        holding = world.where(e.item)
        held = ", ".join(holding) if holding else "none"
        if e.kind == "remove" and e.source is not None:
            if world.state[e.source][e.item] == 0:
                raise fail(
                    f"events[{i}].from",
                    s.name,
                    f"a context holding {e.item!r} {when} (the contexts holding it then: {held})",
                    e.source,
                )
        elif e.kind in ("remove", "move"):
            patrolled = world.where(e.item, patrolled_only=True)
            if not patrolled:
                raise fail(
                    f"events[{i}].{e.kind}",
                    s.name,
                    f"an item some patrolled context holds {when} (the contexts holding it "
                    f"then: {held})",
                    e.item,
                )
            if e.kind == "move" and patrolled == (e.to,):
                raise fail(
                    f"events[{i}].to",
                    s.name,
                    f"a context other than the only one holding {e.item!r} {when} "
                    "(the move would change nothing)",
                    e.to,
                )
        world.apply(e)


# -- from and to dicts ------------------------------------------------------------


def scenario_from_dict(data: Mapping[str, Any]) -> Scenario:
    """Build and check a :class:`Scenario` from a JSON-shaped mapping.

    Every key is checked: an unknown or misspelt one is refused (with the
    nearest valid key suggested), so a typo never changes what a scenario
    means. ``docs/simulator.md`` lists every key, its type, range and limit.

    Parameters
    ----------
    data : mapping
        The scenario object, as :func:`json.load` gives it.

    Returns
    -------
    Scenario

    Raises
    ------
    ScenarioError
        Naming the key path and the value at fault.
    """
    return Scenario(**scenario_fields(data))


def scenario_to_dict(scenario: Scenario) -> dict[str, Any]:
    """The JSON document of ``scenario``; :func:`scenario_from_dict` reads it back equal.

    Raises
    ------
    ValidationError
        When ``scenario`` is not a Scenario.
    """
    if not isinstance(scenario, Scenario):
        raise ValidationError(
            f"The 'scenario' parameter of scenario_to_dict must be a Scenario. "
            f"Got {show(scenario)} instead."
        )
    return scenario.to_dict()


# -- reading files -----------------------------------------------------------------


def _read_json(text: str, src: str) -> Any:
    """The strict JSON of scenario file ``src`` (see :func:`ctxmem._json.parse_strict`)."""
    return parse_strict(
        text,
        f"scenario file {src!r}",
        ScenarioError,
        max_depth=MAX_JSON_DEPTH,
        max_digits=MAX_NUMBER_DIGITS,
    )


def load_scenario(path: str | Path) -> Scenario:
    """Read and check a scenario JSON file.

    The file must be UTF-8 JSON (a byte-order mark is allowed) of at most
    :data:`MAX_FILE_BYTES` bytes, holding one scenario object.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    Scenario

    Raises
    ------
    ScenarioError
        Naming the file and what is wrong with it: it cannot be read, is too
        big, is not UTF-8 or not strict JSON, or is not a valid scenario.
    """
    if not isinstance(path, (str, Path)) or (isinstance(path, str) and not path):
        raise ScenarioError(
            f"The scenario file must be a path (a string or a Path). Got {show(path)} instead."
        )
    src = str(path)
    text = read_text(Path(path), f"scenario file {src!r}", ScenarioError, max_bytes=MAX_FILE_BYTES)
    with source_file(src):
        return scenario_from_dict(_read_json(text, src))


def builtin_scenario(experiment: int | str) -> Scenario:
    """One of the scenarios shipped with ctxmem: the paper's three experiments or a household.

    Parameters
    ----------
    experiment : {1, 2, 3}, {"paper-exp1", "paper-exp2", "paper-exp3"} or a name of
        :data:`HOUSEHOLD_SCENARIOS`

    Raises
    ------
    ScenarioError
        Any other value, naming the choices.

    Examples
    --------
    >>> builtin_scenario("two-places").name
    'two-places'
    """
    if isinstance(experiment, str) and (
        experiment in BUILTIN_SCENARIOS.values() or experiment in HOUSEHOLD_SCENARIOS
    ):
        stem = experiment
    elif (
        isinstance(experiment, int)
        and not isinstance(experiment, bool)
        and experiment in BUILTIN_SCENARIOS
    ):
        stem = BUILTIN_SCENARIOS[experiment]
    else:
        names = ", ".join(repr(n) for n in (*BUILTIN_SCENARIOS.values(), *HOUSEHOLD_SCENARIOS))
        raise ScenarioError(
            "The 'experiment' parameter of builtin_scenario must be one of 1, 2, 3 "
            f"(or one of {names}). Got {show(experiment)} instead."
        )
    text = resources.files("ctxmem.sim").joinpath("scenarios", f"{stem}.json").read_text("utf-8")
    src = f"{stem}.json"
    with source_file(src):
        return scenario_from_dict(_read_json(text, src))


def resolve_scenario(experiment: int | str | Path | Scenario | Mapping[str, Any]) -> Scenario:
    """A scenario from an experiment number or name, a JSON file path, a mapping, or itself.

    Raises
    ------
    ScenarioError
        An unknown experiment, or a file or mapping that is not a valid scenario.
    """
    if isinstance(experiment, Scenario):
        return experiment
    if isinstance(experiment, Mapping):
        return scenario_from_dict(experiment)
    if isinstance(experiment, int) and not isinstance(experiment, bool):
        return builtin_scenario(experiment)
    if isinstance(experiment, str):
        if experiment in BUILTIN_SCENARIOS.values() or experiment in HOUSEHOLD_SCENARIOS:
            return builtin_scenario(experiment)
        if experiment.isascii() and experiment.isdigit():
            return builtin_scenario(int(experiment) if len(experiment) < 10 else experiment)
        return load_scenario(experiment)
    if isinstance(experiment, Path):
        return load_scenario(experiment)
    raise ScenarioError(
        "The 'experiment' parameter must be 1, 2, 3, a scenario name, a path or a Scenario. "
        f"Got {show(experiment)} instead."
    )
