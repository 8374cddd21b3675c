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
import ctxmem.predict
import ctxmem.reasoning
import ctxmem.reasoning.decision
import ctxmem.reasoning.patrol
import ctxmem.runtime
import ctxmem.runtime.check
import ctxmem.runtime.grocery
import ctxmem.runtime.log
import ctxmem.runtime.reminder
from ctxmem.encoding import Detection as D

#: The modules that only forward names, and where each forwards them.
SHIMS = {
    "ctxmem.household": ctxmem.runtime.reminder,
    "ctxmem.grocery": ctxmem.runtime.grocery,
    "ctxmem.decision": ctxmem.reasoning.decision,
    "ctxmem.patrol": ctxmem.reasoning.patrol,
}
MOVED = [
    *((old, name, new) for old, new in SHIMS.items() for name in new.__all__),
    *(("ctxmem.store", name, ctxmem.runtime.log) for name in ctxmem.runtime.log.__all__),
    *(("ctxmem.store", name, ctxmem.runtime.check) for name in ctxmem.runtime.check.__all__),
    *(("ctxmem.predict", name, ctxmem.reasoning) for name in ctxmem.predict._MOVED),
    *(("ctxmem.sim.cli", n, ctxmem.cli.options) for n in ("MAX_SEED", "MAX_SEEDS", "parse_seeds")),
    *(("ctxmem.sim.cli", n, ctxmem.cli.sim) for n in ("MAX_WORK", "check_work", "parse_int_list")),
]
#: What the docs of the last release imported from the old paths: each must still be there.
DOCUMENTED = {
    ("ctxmem.household", "GroceryReminder"),
    ("ctxmem.predict", "ProbabilisticReasoner"),
    ("ctxmem.predict", "ProductReasoner"),
    ("ctxmem.predict", "BeliefParams"),
    ("ctxmem.predict", "REASONERS"),
    ("ctxmem.store", "check_database"),
    ("ctxmem.store", "code_version"),
    ("ctxmem.store", "snapshot_key_path"),
    ("ctxmem.patrol", "register_patrol"),
    ("ctxmem.patrol", "ActivePatrol"),
    ("ctxmem.patrol", "ScheduledPatrol"),
    ("ctxmem.decision", "best_f1_set"),
    ("ctxmem.decision", "cost_set"),
    ("ctxmem.sim.cli", "parse_seeds"),
}


def test_every_documented_old_path_is_forwarded() -> None:
    assert {(old, name) for old, name, _ in MOVED} >= DOCUMENTED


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
