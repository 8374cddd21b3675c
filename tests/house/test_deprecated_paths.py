"""Every public import path that moved still works for one release, with a warning.

The old path gives the very object of the new one, and the warning names both paths and
points at the caller's line.
"""

from __future__ import annotations

import importlib
import warnings

import pytest

import ctxmem.cli.options
import ctxmem.cli.sim
import ctxmem.reasoning
import ctxmem.reasoning.decision
import ctxmem.reasoning.patrol
import ctxmem.runtime
from ctxmem.encoding import Detection as D

MOVED = [
    *(("ctxmem.household", n, ctxmem.runtime) for n in ("GroceryReminder", "Look", "MAX_EPOCHS")),
    ("ctxmem.grocery", "GroceryList", ctxmem.runtime),
    *(
        ("ctxmem.predict", n, ctxmem.reasoning)
        for n in (
            "ProbabilisticReasoner",
            "ProductReasoner",
            "BeliefParams",
            "DECISIONS",
            "REASONERS",
            "make_reasoner",
            "day_transition",
            "observation_log_likelihood",
        )
    ),
    *(
        ("ctxmem.store", n, ctxmem.runtime)
        for n in (
            "APPLICATION_ID",
            "KINDS",
            "MEMORY",
            "SCHEMA_VERSION",
            "SNAPSHOT_EVERY",
            "SNAPSHOT_KEY_ENV",
            "DatabaseCheck",
            "Event",
            "check_database",
            "code_version",
            "snapshot_key_path",
        )
    ),
    *(
        ("ctxmem.decision", n, ctxmem.reasoning.decision)
        for n in ("best_f1_set", "cost_set", "expected_f1", "expected_f1_by_size")
    ),
    *(
        ("ctxmem.patrol", n, ctxmem.reasoning.patrol)
        for n in (
            "PATROL_POLICIES",
            "ActivePatrol",
            "CyclicPatrol",
            "PatrolPolicy",
            "RandomPatrol",
            "ScheduledPatrol",
            "make_patrol",
            "register_patrol",
        )
    ),
    *(("ctxmem.sim.cli", n, ctxmem.cli.options) for n in ("MAX_SEED", "MAX_SEEDS", "parse_seeds")),
    *(("ctxmem.sim.cli", n, ctxmem.cli.sim) for n in ("MAX_WORK", "check_work", "parse_int_list")),
]


@pytest.mark.parametrize(("old", "name", "new"), MOVED, ids=lambda v: getattr(v, "__name__", v))
def test_an_old_path_gives_the_new_object_with_a_warning(old: str, name: str, new: object) -> None:
    module = importlib.import_module(old)
    with pytest.warns(DeprecationWarning, match=rf"{old}\.{name} moved to ") as caught:
        value = getattr(module, name)
    assert value is getattr(new, name)
    assert caught[0].filename == __file__  # the warning points at the line that used the path
    assert "0.3" in str(caught[0].message)
    assert name in dir(module)


def test_the_old_from_import_form_works_too() -> None:
    with pytest.warns(DeprecationWarning, match="ctxmem.household.GroceryReminder moved to"):
        from ctxmem.household import GroceryReminder
    assert GroceryReminder is ctxmem.runtime.GroceryReminder


@pytest.mark.parametrize("old", ["ctxmem.household", "ctxmem.store", "ctxmem.predict"])
def test_a_name_that_never_was_is_an_attribute_error(old: str) -> None:
    module = importlib.import_module(old)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no warning for it either
        with pytest.raises(AttributeError, match="no attribute 'Nonsense'"):
            module.Nonsense  # noqa: B018


def test_durable_reminder_opens_a_durable_reminder_and_is_its_type() -> None:
    import ctxmem.store

    with pytest.warns(DeprecationWarning, match="GroceryReminder.open"):
        durable_reminder = ctxmem.store.DurableReminder
    with durable_reminder(":memory:", storage=()) as r:
        assert isinstance(r, ctxmem.runtime.GroceryReminder) and r.durable
        assert isinstance(r, durable_reminder)
        r.teach("kitchen", [D("milk")])
        assert [e.kind for e in r.history()] == ["teach"]
    assert not isinstance(ctxmem.runtime.GroceryReminder(), durable_reminder)
    assert not isinstance("a database", durable_reminder)
