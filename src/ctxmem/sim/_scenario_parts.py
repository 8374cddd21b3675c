"""What a scenario is made of: its limits, its small value types, the wording of its errors.

This module owns the vocabulary that :mod:`ctxmem.sim.scenario` and the reading of a
scenario's mapping share, and nothing of a whole scenario: the limits (the ``MAX_*``
constants, :data:`LIMITS`), the keys a scenario may hold, the value types it is built of
(:class:`Perception` and its :data:`NOISE_PRESETS`, :class:`Event`, :class:`UserList`),
and how a problem is worded: a short, safe description of a value (:func:`show`), the
scenario and file a message names (:func:`who`, :func:`in_file`, :func:`source_file`),
the ":class:`~ctxmem.exceptions.ScenarioError` naming a key" (:func:`fail`,
:func:`fail_text`), the nearest valid key (:func:`check_keys`) and what
is wrong with a name (:func:`name_problem`). Import the public names from
:mod:`ctxmem.sim.scenario`, which re-exports them.
"""

from __future__ import annotations

import math
import reprlib
import unicodedata
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass
from typing import Any, Literal

from ctxmem._validation import did_you_mean
from ctxmem.exceptions import ScenarioError

__all__ = [
    "EVENT_KINDS",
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
    "EventKind",
    "Perception",
    "UserList",
    "check_keys",
    "fail",
    "fail_text",
    "in_file",
    "name_problem",
    "show",
    "source_file",
    "who",
]

EventKind = Literal["remove", "move", "restock"]
#: The event kinds a scenario may hold.
EVENT_KINDS: tuple[str, ...] = ("remove", "move", "restock")

# -- limits ------------------------------------------------------------------------
# Generous for a real household, small enough that one run stays bounded (seconds
# to a couple of minutes on one core). docs/simulator.md lists the same values;
# a test holds the two together.

#: Largest scenario file read, in bytes (1 MiB; the paper's files are about 2 KB).
MAX_FILE_BYTES = 1_048_576
#: Deepest JSON nesting read (a valid scenario nests 3 levels).
MAX_JSON_DEPTH = 20
#: Most digits in one JSON integer (every count of a valid scenario has far fewer).
MAX_NUMBER_DIGITS = 20
#: Most weeks in one run (ten years).
MAX_WEEKS = 520
#: Most days in a week (the time between two shopping trips).
MAX_DAYS_PER_WEEK = 31
#: Most patrol visits a day.
MAX_VISITS_PER_DAY = 200
#: Most teaching views per context.
MAX_VIEWS_PER_CONTEXT = 200
#: Most contexts, patrolled and storage together.
MAX_CONTEXTS = 100
#: Most objects (copies) in the initial layout, all contexts together.
MAX_OBJECTS = 2_000
#: Most events in one scenario.
MAX_EVENTS = 10_000
#: Most items on the user's list.
MAX_USER_LIST_ITEMS = 1_000
#: Longest name (scenario, context, object, patrol, reasoner), in characters.
MAX_NAME_LENGTH = 100
#: Longest ``description``, in characters.
MAX_DESCRIPTION_LENGTH = 10_000
#: Largest mean number of clutter detections per view.
MAX_SPURIOUS_PER_VISIT = 50.0
#: Largest :func:`~ctxmem.sim.scenario.estimate_work` of one run (one seed) a scenario may
#: need (about 100 s).
MAX_WORK_PER_RUN = 1_000_000
#: SUSTAIN epochs over the taught views in one run (``GroceryReminder``'s default,
#: which the runner uses); :func:`~ctxmem.sim.scenario.estimate_work` counts them.
SUSTAIN_EPOCHS = 10

#: Every limit by name, as documented in ``docs/simulator.md``.
LIMITS: dict[str, float] = {
    "MAX_FILE_BYTES": MAX_FILE_BYTES,
    "MAX_JSON_DEPTH": MAX_JSON_DEPTH,
    "MAX_NUMBER_DIGITS": MAX_NUMBER_DIGITS,
    "MAX_WEEKS": MAX_WEEKS,
    "MAX_DAYS_PER_WEEK": MAX_DAYS_PER_WEEK,
    "MAX_VISITS_PER_DAY": MAX_VISITS_PER_DAY,
    "MAX_VIEWS_PER_CONTEXT": MAX_VIEWS_PER_CONTEXT,
    "MAX_CONTEXTS": MAX_CONTEXTS,
    "MAX_OBJECTS": MAX_OBJECTS,
    "MAX_EVENTS": MAX_EVENTS,
    "MAX_USER_LIST_ITEMS": MAX_USER_LIST_ITEMS,
    "MAX_NAME_LENGTH": MAX_NAME_LENGTH,
    "MAX_DESCRIPTION_LENGTH": MAX_DESCRIPTION_LENGTH,
    "MAX_SPURIOUS_PER_VISIT": MAX_SPURIOUS_PER_VISIT,
    "MAX_WORK_PER_RUN": MAX_WORK_PER_RUN,
}

#: The keys a scenario object may hold, in documentation order.
SCENARIO_KEYS: tuple[str, ...] = (
    "name",
    "description",
    "contexts",
    "storage",
    "weeks",
    "days_per_week",
    "visits_per_day",
    "stcm_days",
    "check_within",
    "views_per_context",
    "perception",
    "events",
    "user_list",
    "patrol",
    "reasoner",
    "window",
)

# -- the file being read -----------------------------------------------------------

# The file being loaded, named in every message raised while it is checked.
_SOURCE: ContextVar[str | None] = ContextVar("ctxmem_scenario_source", default=None)


@contextmanager
def source_file(name: str) -> Iterator[None]:
    """Name the file ``name`` in the messages raised inside this block."""
    token = _SOURCE.set(name)
    try:
        yield
    finally:
        _SOURCE.reset(token)


# -- messages ----------------------------------------------------------------------

_REPR = reprlib.Repr()
_REPR.maxlevel = 3
_REPR.maxstring = 60
_REPR.maxother = 60
_REPR.maxlist = 6
_REPR.maxtuple = 6
_REPR.maxdict = 6
_REPR.maxlong = 40


def show(value: Any) -> str:
    """A short description of ``value``, safe for huge ints and deep nesting."""
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 128:
        digits = math.floor(value.bit_length() * math.log10(2)) + 1
        return f"an integer of about {digits} digits"
    try:
        return _REPR.repr(value)
    except Exception:  # a value whose repr fails (a huge int in a list, a broken __repr__)
        return f"a value of type {type(value).__name__}"


def who(name: str) -> str:
    """How messages name scenario ``name``: with the file being read, if any."""
    src = _SOURCE.get()
    return f"scenario {name!r}" + ("" if src is None else f" (file {src!r})")


def in_file() -> str:
    """``" (file 'x.json')"`` while a file is being read, else ``""``."""
    src = _SOURCE.get()
    return "" if src is None else f" (file {src!r})"


def fail(key: str, scenario: str, constraint: str, value: Any) -> ScenarioError:
    """The error "The <key> key of <scenario> must be <constraint>. Got <value> instead."."""
    return fail_text(key, scenario, constraint, show(value))


def fail_text(key: str, scenario: str, constraint: str, got: str) -> ScenarioError:
    """:func:`fail` with what was got already in words (``got``)."""
    return ScenarioError(
        f"The {key!r} key of {who(scenario)} must be {constraint}. Got {got} instead."
    )


def check_keys(
    name: str, where: str, value: Mapping[Any, Any], known: tuple[str, ...], what: str
) -> None:
    """Refuse a key of ``value`` (at key path ``where``) not in ``known``, naming the nearest."""
    for k in value:
        if k not in known:
            path = f"{where}.{k}" if where else str(k)
            msg = (
                f"The {path!r} key of {who(name)} must be {what} "
                f"({', '.join(known)}). Got {show(k)} instead"
            )
            raise ScenarioError(msg + (did_you_mean(k, known) or "."))


def name_problem(value: Any, max_length: int = MAX_NAME_LENGTH) -> str | None:
    """What is wrong with ``value`` as a name, or None."""
    if not isinstance(value, str) or not value:
        return "a non-empty string"
    if len(value) > max_length:
        return f"a string of at most {max_length} characters (got {len(value)})"
    if value != value.strip():
        return "a string without leading or trailing spaces"
    if any(unicodedata.category(ch) in ("Cc", "Cs") for ch in value):
        return "a string without control characters or unpaired surrogates"
    return None


# -- value types -------------------------------------------------------------------

_OWNER = "Perception"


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
        Mean of the Poisson number of clutter detections per view, in
        ``[0, MAX_SPURIOUS_PER_VISIT]``; each gets a known label drawn uniformly.

    Raises
    ------
    ScenarioError
        A rate outside its range, or of the wrong type.

    Notes
    -----
    The defaults are the preset calibrated to the paper's results;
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
                    f"Got {show(v)} instead."
                )
            object.__setattr__(self, name, float(v))
        if self.miss + self.confuse > 1.0 + 1e-12:
            raise ScenarioError(
                f"The 'miss' and 'confuse' parameters of {_OWNER} must sum to at most 1. "
                f"Got {self.miss:g} + {self.confuse:g} instead."
            )
        s = self.spurious_per_visit
        if (
            isinstance(s, bool)
            or not isinstance(s, (int, float))
            or not 0 <= s <= MAX_SPURIOUS_PER_VISIT
        ):
            raise ScenarioError(
                f"The 'spurious_per_visit' parameter of {_OWNER} must be a number in "
                f"[0, {MAX_SPURIOUS_PER_VISIT:g}]. Got {show(s)} instead."
            )
        object.__setattr__(self, "spurious_per_visit", float(s))

    def to_dict(self) -> dict[str, float]:
        """The JSON form (the scenario file's ``perception`` object)."""
        return {
            "miss": self.miss,
            "confuse": self.confuse,
            "spurious_per_visit": self.spurious_per_visit,
        }


#: The two noise presets: ``default`` (calibrated so that the paper's rule lands
#: near the paper's results) and ``counted`` (the paper's raw error rates, every
#: error a random known label).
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
