"""Hypothesis strategies shared by the test suite, as small named recipes.

Append new recipes at the end; keep each one short and documented.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from hypothesis import strategies as st

from ctxmem.sustain import CONTINUOUS, SustainParams

# --------------------------------------------------------------------------- SUSTAIN


@st.composite
def sustain_params(draw: Any, *, tau: float | None = None) -> SustainParams:
    """Valid SUSTAIN parameters over the ranges fits in the literature use."""
    return SustainParams(
        r=draw(st.floats(0.5, 12.0)),
        beta=draw(st.floats(0.5, 8.0)),
        d=draw(st.floats(0.5, 20.0)),
        eta=draw(st.floats(0.01, 1.0)),
        tau=draw(st.floats(0.0, 1.0)) if tau is None else tau,
    )


def nominal_dims(max_dims: int = 4) -> st.SearchStrategy[list[int]]:
    """A ``dims`` declaration of 1 to ``max_dims`` nominal dimensions of 2 to 4 values."""
    return st.lists(st.integers(2, 4), min_size=1, max_size=max_dims)


def mixed_dims(max_dims: int = 4) -> st.SearchStrategy[list[Any]]:
    """A ``dims`` declaration mixing nominal dimensions and ``"continuous"`` ones."""
    return st.lists(
        st.one_of(st.integers(2, 4), st.just(CONTINUOUS)), min_size=1, max_size=max_dims
    )


@st.composite
def stimulus(
    draw: Any, dims: Sequence[Any], *, nan_rate: float = 0.0, high: float = 3.0
) -> np.ndarray:
    """One stimulus for ``dims``: a one-hot code per nominal dimension, a float in
    [0, ``high``] per continuous one; with ``nan_rate`` > 0 some dimensions (never
    all) are unknown (NaN on all their units)."""
    parts: list[np.ndarray] = []
    unknown = [nan_rate > 0 and draw(st.floats(0.0, 1.0)) < nan_rate for _ in range(len(dims))]
    if all(unknown):
        unknown[draw(st.integers(0, len(dims) - 1))] = False
    for spec, gone in zip(dims, unknown, strict=True):
        n = 1 if spec == CONTINUOUS else int(spec)
        if gone:
            parts.append(np.full(n, np.nan))
        elif spec == CONTINUOUS:
            parts.append(np.array([draw(st.floats(0.0, high))]))
        else:
            code = np.zeros(n)
            code[draw(st.integers(0, n - 1))] = 1.0
            parts.append(code)
    return np.concatenate(parts)


@st.composite
def labelled_trials(
    draw: Any,
    dims: Sequence[Any],
    *,
    n_labels: int = 3,
    min_size: int = 1,
    max_size: int = 25,
    nan_rate: float = 0.0,
    high: float = 3.0,
) -> list[tuple[np.ndarray, str]]:
    """A sequence of (stimulus, label) trials, labels drawn from "c0" … "c{n-1}"."""
    n = draw(st.integers(min_size, max_size))
    return [
        (
            draw(stimulus(dims, nan_rate=nan_rate, high=high)),
            f"c{draw(st.integers(0, n_labels - 1))}",
        )
        for _ in range(n)
    ]


# --------------------------------------------------------------------------- the algebra


@st.composite
def missing_models(draw: Any, d: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(centroids (k, d) in [0, 1], lambdas (d,) > 0) for the missing-item algebra."""
    from hypothesis.extra import numpy as hnp

    d = d if d is not None else draw(st.integers(1, 6))
    k = draw(st.integers(1, 5))
    c = draw(hnp.arrays(np.float64, (k, d), elements=st.floats(0.0, 1.0)))
    lam = draw(hnp.arrays(np.float64, (d,), elements=st.floats(0.01, 50.0)))
    return c, lam


@st.composite
def missing_problems(draw: Any, presence: bool = False) -> tuple[np.ndarray, ...]:
    """(window LVs (N, d), centroids, lambdas); presence LVs and 0.1-rounded centroids
    when ``presence``, so that some centroids are exactly 0."""
    from hypothesis.extra import numpy as hnp

    c, lam = draw(missing_models())
    n = draw(st.integers(0, 8))
    elements = st.sampled_from([0.0, 1.0]) if presence else st.floats(0.0, 5.0)
    x = draw(hnp.arrays(np.float64, (n, c.shape[1]), elements=elements))
    if presence:
        c = np.round(c, 1)
    return x, c, lam


# --------------------------------------------------------------------------- patrol views


def patrol_views(
    n_contexts: int, n_items: int, max_days: int = 4, max_views: int = 4
) -> st.SearchStrategy[list[list[tuple[int, tuple[bool, ...]]]]]:
    """Days of patrol views: per day a list of (context index, detected flag per item)."""
    view = st.tuples(
        st.integers(0, n_contexts - 1),
        st.tuples(*[st.booleans() for _ in range(n_items)]),
    )
    return st.lists(st.lists(view, max_size=max_views), min_size=1, max_size=max_days)


# --------------------------------------------------------------------------- item names

#: Words of item names, with letters whose case folds oddly (ß, Σ) and a composed é.
_NAME_WORDS = ["milk", "Orange", "JUICE", "straße", "ΣΟΦΙΑ", "café", "Crème"]


@st.composite
def spelling_variants(draw: Any) -> tuple[str, str]:
    """(a name, the same name spelt differently): other case, extra or other whitespace
    around and between its words, and composed or decomposed accents (NFC vs NFD)."""
    import unicodedata

    words = draw(st.lists(st.sampled_from(_NAME_WORDS), min_size=1, max_size=3))
    space = st.text(alphabet=" \t\n\u00a0\u3000", min_size=1, max_size=3)

    def spell(ws: list[str]) -> str:
        cased = [draw(st.sampled_from([w, w.upper(), w.lower(), w.title()])) for w in ws]
        inner = [draw(space) for _ in ws[1:]]
        joined = cased[0] + "".join(s + w for s, w in zip(inner, cased[1:], strict=True))
        form = draw(st.sampled_from(["NFC", "NFD"]))
        edge = st.text(alphabet=" \t", max_size=2)
        return draw(edge) + unicodedata.normalize(form, joined) + draw(edge)

    return spell(words), spell(words)


# --------------------------------------------------------------------------- scenarios

#: Letters of scenario names: plain, accented (composed) and ones whose case folds oddly.
_SCENARIO_LETTERS = "abcdexyz_-éßΣ"


def _scenario_name() -> st.SearchStrategy[str]:
    """A valid context or object name: 1 to 8 letters, an inner space allowed."""
    word = st.text(alphabet=_SCENARIO_LETTERS, min_size=1, max_size=5)
    return st.one_of(word, st.builds(lambda a, b: f"{a} {b}", word, word))


@st.composite
def scenario_documents(draw: Any) -> dict[str, Any]:
    """A valid scenario as a JSON document, every key drawn, its events applicable.

    The events are drawn by playing them through the layout, as the loader does: each
    is one that can apply to what the earlier events of its week left.
    """
    from collections import Counter

    from ctxmem.encoding import normalize_name

    names = st.lists(_scenario_name(), min_size=1, max_size=7, unique_by=normalize_name)
    n_patrolled = draw(st.integers(1, 3))
    n_storage = draw(st.integers(0, 2))
    ctx_names = draw(
        st.lists(
            _scenario_name(),
            min_size=n_patrolled + n_storage,
            max_size=n_patrolled + n_storage,
            unique_by=normalize_name,
        )
    )
    patrolled, storage = ctx_names[:n_patrolled], ctx_names[n_patrolled:]
    pool = draw(names)
    objects = st.lists(st.sampled_from(pool), max_size=4)
    layout = {c: draw(objects) for c in patrolled}
    if not any(layout.values()):
        layout[patrolled[0]] = [pool[0]]
    stored = {c: draw(objects) for c in storage}
    weeks = draw(st.integers(1, 3))
    days = draw(st.integers(1, 7))
    miss = draw(st.floats(0.0, 1.0))
    doc: dict[str, Any] = {
        "name": draw(_scenario_name()),
        "contexts": layout,
        "storage": stored,
        "weeks": weeks,
        "days_per_week": days,
        "visits_per_day": draw(st.integers(1, 5)),
        "stcm_days": draw(st.integers(1, days)),
        "views_per_context": draw(st.integers(1, 5)),
        "perception": {
            "miss": miss,
            "confuse": draw(st.floats(0.0, 1.0 - miss)),
            "spurious_per_visit": draw(st.floats(0.0, 3.0)),
        },
        "patrol": draw(st.sampled_from(["random", "cyclic", "active"])),
        "reasoner": draw(st.sampled_from(["product", "probabilistic"])),
        "window": draw(st.sampled_from(["tumbling", "sliding"])),
    }
    if draw(st.booleans()):
        doc["description"] = draw(st.text(max_size=30).filter(lambda s: s.isprintable()))
    home = {o for objs in layout.values() for o in objs}
    labels = sorted(home | {o for objs in stored.values() for o in objs})
    every = patrolled + storage
    events: list[dict[str, Any]] = []
    for week in range(1, weeks + 1):
        state = {c: Counter(objs) for c, objs in {**layout, **stored}.items()}
        for day in sorted(draw(st.lists(st.integers(1, days), max_size=4))):
            held = {o: [c for c in patrolled if state[c][o]] for o in labels}
            options: list[dict[str, Any]] = [{"remove": o} for o in labels if held[o]] + [
                {"remove": o, "from": c} for c in every for o in labels if state[c][o]
            ]
            options += [
                {"move": o, "to": c} for o in labels if held[o] for c in every if held[o] != [c]
            ]
            options += [{"restock": o, "to": c} for o in labels for c in every]
            options += [{"restock": o} for o in sorted(home)]
            event = {"week": week, "day": day, **draw(st.sampled_from(options))}
            events.append(event)
            item = next(event[k] for k in ("remove", "move", "restock") if k in event)
            if "remove" in event:
                for c in [event["from"]] if "from" in event else patrolled:
                    state[c][item] = 0
            elif "move" in event:
                n = sum(state[c][item] for c in patrolled)
                for c in patrolled:
                    state[c][item] = 0
                state[event["to"]][item] += n
            else:
                to = event.get("to") or next(c for c in patrolled if item in layout[c])
                state[to][item] += 1
    doc["events"] = events
    if draw(st.booleans()):
        doc["user_list"] = {
            "week": draw(st.integers(1, weeks)),
            "items": draw(st.lists(_scenario_name(), max_size=3)),
        }
    return doc


def json_values(max_leaves: int = 6) -> st.SearchStrategy[Any]:
    """Any JSON-shaped value, with the awkward ones: huge integers, non-finite floats,
    booleans, empty and nested containers, long and odd strings."""
    leaves = st.one_of(
        st.none(),
        st.booleans(),
        st.integers(),
        st.sampled_from([0, -1, 10**12]),
        st.integers(4400, 5000).map(lambda n: 10**n),  # too long for int -> str
        st.floats(allow_nan=True, allow_infinity=True),
        st.text(max_size=12),
        st.sampled_from(["", " ", "x" * 500, "\ud800", "milk"]),
    )
    return st.recursive(
        leaves,
        lambda inner: st.one_of(
            st.lists(inner, max_size=3), st.dictionaries(st.text(max_size=6), inner, max_size=3)
        ),
        max_leaves=max_leaves,
    )


# --------------------------------------------------------------------------- the clock

#: Zones with the awkward changes of the clocks: DST in both hemispheres, a 30-minute DST
#: (Lord Howe), a whole calendar date skipped (Apia, 30 December 2011), no DST at all.
CLOCK_ZONES = (
    "UTC",
    "Europe/London",
    "America/New_York",
    "Australia/Lord_Howe",
    "America/Santiago",
    "Pacific/Apia",
    "Asia/Kolkata",
)


def day_change_times() -> st.SearchStrategy[Any]:
    """Day-change times: any wall-clock time, often one inside an hour the clocks skip
    or repeat somewhere (00:00, 00:30, 01:30, 02:30)."""
    from datetime import time

    return st.one_of(
        st.sampled_from([time(0), time(0, 30), time(1, 30), time(2, 30), time(4)]),
        st.times().map(lambda t: t.replace(fold=0)),
    )


@st.composite
def clocks(draw: Any) -> Any:
    """A :class:`ctxmem.robot.clock.Clock` in one of :data:`CLOCK_ZONES`, starting on a
    date between 1995 and 2035."""
    from datetime import date

    from ctxmem.robot.clock import Clock

    start = draw(st.dates(date(1995, 1, 1), date(2035, 12, 31)))
    return Clock(start, draw(st.sampled_from(CLOCK_ZONES)), draw(day_change_times()))


def moments_after(clock: Any, max_days: int = 1200) -> st.SearchStrategy[Any]:
    """Timezone-aware moments (in UTC or the clock's zone) from the start of ``clock``'s
    day 1 to ``max_days`` days later, to the microsecond."""
    from datetime import UTC, timedelta

    begin = clock.bounds(1)[0]
    return st.integers(0, max_days * 86_400 * 10**6).flatmap(
        lambda us: st.sampled_from(
            [
                (begin + timedelta(microseconds=us)).astimezone(UTC),
                (begin + timedelta(microseconds=us)).astimezone(clock.zone),
            ]
        )
    )


# --------------------------------------------------------------------------- short-term memory


def view_days(max_day: int = 12, max_views: int = 20) -> st.SearchStrategy[list[int]]:
    """The logical days of a stream of views, in order (several a day, days skipped)."""
    return st.lists(st.integers(0, max_day), max_size=max_views).map(sorted)


def closed_days(max_day: int = 12) -> st.SearchStrategy[list[int]]:
    """The days a robot closed (``end_day``), in order: some days are never closed."""
    return st.sets(st.integers(0, max_day)).map(sorted)
