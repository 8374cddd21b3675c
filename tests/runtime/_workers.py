"""Child processes of the durable-store tests, and the call script they share with the parent.

Run as ``python _workers.py crash DB``, ``python _workers.py append DB WORKER N`` or
``python _workers.py hold DB N``. It is not
a test module (its name starts with an underscore); the tests import :func:`script` and
:func:`apply` so that the parent can give an in-memory reminder exactly the calls a child made.
"""

from __future__ import annotations

import hashlib
import json
import sys
from collections.abc import Iterator
from itertools import islice
from typing import Any

import numpy as np

from ctxmem.encoding import Detection
from ctxmem.runtime import GroceryReminder

#: The household of every store test: two patrolled contexts and a storage space.
HOUSEHOLD = {
    "kitchen": ("milk", "apple", "cereal", "bread"),
    "home_office": ("book", "mouse", "pen"),
    "storage_space": ("cereal", "pen"),
}
#: The creation parameters of the crash test's database.
PARAMS: dict[str, Any] = {"reasoner": "probabilistic", "stcm_days": 2, "seed": 3}

Call = tuple[str, tuple[Any, ...]]


def _look(context: str) -> list[Detection]:
    return [Detection(label) for label in HOUSEHOLD[context]]


_MADE: list[Call] = []
_LIFE: list[Iterator[Call]] = []


def call_at(i: int) -> Call:
    """Call ``i`` of :func:`life` (from 0); the calls are made once and kept."""
    if not _LIFE:
        _LIFE.append(life())
    while len(_MADE) <= i:
        _MADE.append(next(_LIFE[0]))
    return _MADE[i]


def script(n: int) -> list[Call]:
    """The first ``n`` calls of :func:`life`."""
    if n:
        call_at(n - 1)
    return _MADE[:n]


def life(seed: int = 0) -> Iterator[Call]:
    """The calls of one deterministic life, without end: teaching, learning, then days of
    3 patrol views and an end of day, a user's list every 5th day, shopping every 8th.

    Every call succeeds and is recorded as exactly one event, so call ``i`` is event ``i + 1``.
    """
    rng = np.random.default_rng(seed)
    for _ in range(4):
        for context, items in HOUSEHOLD.items():
            yield ("teach", (context, [Detection(i) for i in items]))
    yield ("learn", ())
    patrolled = [c for c in HOUSEHOLD if c != "storage_space"]
    day = 0
    while True:
        day += 1
        gone = {str(i) for i in rng.choice(HOUSEHOLD["kitchen"], 1)} if day % 3 else set()
        for _ in range(3):
            context = patrolled[int(rng.integers(len(patrolled)))]
            seen = [
                Detection(i, round(float(rng.uniform(0.5, 1.0)), 3))
                for i in HOUSEHOLD[context]
                if i not in gone and rng.random() < 0.85
            ]
            yield ("observe", (seen, context, day))
        yield ("end_day", (day,))
        if day % 5 == 0:
            yield ("compare", (["milk", "bread"],))
        if day % 8 == 0:
            yield ("reset", ())


def apply(reminder: GroceryReminder, call: Call) -> Any:
    """Make ``call`` on ``reminder``; returns its result (a report as a dict)."""
    kind, args = call
    if kind == "teach":
        return reminder.teach(*args)
    if kind == "learn":
        return reminder.learn_contexts()
    if kind == "observe":
        return reminder.observe(*args)
    if kind == "end_day":
        report = reminder.end_day(args[0], look=_look)
        return None if report is None else report.to_dict()
    if kind == "compare":
        return reminder.compare(*args)
    if kind == "reset":
        return reminder.reset()
    raise ValueError(kind)


def fingerprint(reminder: GroceryReminder) -> str:
    """A digest of the short-term memory and the list: equal states, equal digests."""
    views = [(o.context, o.day, np.asarray(o.lv).tolist()) for o in reminder.stcm.observations]
    report = reminder.report
    state = {"views": views, "report": None if report is None else report.to_dict()}
    return hashlib.sha256(json.dumps(state, sort_keys=True).encode()).hexdigest()


#: The parameters of the two-process test's database.
APPEND_PARAMS: dict[str, Any] = {"reasoner": "product", "stcm_days": 2}


def crash_worker(db: str) -> None:
    """Go on with the script where the database ends, printing each call's seq once made."""
    reminder = GroceryReminder.open(db, **PARAMS)
    start = reminder.last_seq
    print(f"ready {start}", flush=True)
    for call in islice(life(), start, None):
        apply(reminder, call)
        print(reminder.last_seq, flush=True)


def append_worker(db: str, worker: int, n: int, total: int) -> None:
    """``n`` patrol views on day 1; then wait for ``total`` events and print the state.

    Half-way, the worker waits until the other one has written a view, so the two
    certainly interleave, however the system schedules them.
    """
    rng = np.random.default_rng(100 + worker)
    setup = total - 2 * n  # the events before either worker's first view
    reminder = GroceryReminder.open(db)
    print("ready", flush=True)
    contexts = ["kitchen", "home_office"]
    for own in range(1, n + 1):
        context = contexts[int(rng.integers(2))]
        seen = [Detection(i) for i in HOUSEHOLD[context] if rng.random() < 0.7]
        reminder.observe(seen, context, 1)
        print(reminder.last_seq, flush=True)
        while own == n // 2 and reminder.last_seq - setup - own < 1:
            reminder.refresh()
    while reminder.last_seq < total:
        reminder.refresh()
    print(f"final {reminder.last_seq} {fingerprint(reminder)}", flush=True)
    reminder.close()


def hold_worker(db: str, n: int) -> None:
    """Record ``n`` patrol views of the day after the last one closed, print ``ready SEQ``,
    and keep the database open (in write-ahead-log mode) until the parent closes stdin."""
    reminder = GroceryReminder.open(db)
    day = (reminder.last_closed_day or 0) + 1
    for _ in range(n):
        reminder.observe([Detection("apple")], "kitchen", day)
    print(f"ready {reminder.last_seq}", flush=True)
    sys.stdin.read()
    reminder.close()


if __name__ == "__main__":
    if sys.argv[1] == "crash":
        crash_worker(sys.argv[2])
    elif sys.argv[1] == "hold":
        hold_worker(sys.argv[2], int(sys.argv[3]))
    else:
        append_worker(sys.argv[2], int(sys.argv[3]), int(sys.argv[4]), int(sys.argv[5]))
