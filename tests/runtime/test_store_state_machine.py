"""A durable reminder behaves exactly like an in-memory one, across failures and reopenings.

A Hypothesis state machine makes the same random calls — valid ones and broken ones — on a
:class:`GroceryReminder` and on a plain :class:`GroceryReminder`. Both must answer alike (the
same result, or the same exception), the durable one must have recorded exactly the calls that
returned, and closing and reopening it must give back the same state.
"""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Any

from hypothesis import settings
from hypothesis import strategies as st
from hypothesis.stateful import RuleBasedStateMachine, invariant, rule

from ctxmem.encoding import Detection
from ctxmem.runtime import GroceryReminder
from runtime._workers import HOUSEHOLD, fingerprint

CONTEXTS = [*HOUSEHOLD, "garage"]  # the garage is never taught
ITEMS = sorted({i for items in HOUSEHOLD.values() for i in items} | {"hammer"})
PARAMS: dict[str, Any] = {"reasoner": "probabilistic"}


def outcome(call: Any) -> Any:
    try:
        result = call()
    except Exception as e:
        return ("raised", type(e).__name__)
    return ("returned", result.to_dict() if hasattr(result, "to_dict") else result)


class DurableLikeMemory(RuleBasedStateMachine):
    def __init__(self) -> None:
        super().__init__()
        self.folder = tempfile.TemporaryDirectory()
        self.path = Path(self.folder.name) / "robot.db"
        self.durable = GroceryReminder.open(self.path, **PARAMS)
        self.memory = GroceryReminder(**PARAMS)
        self.returned = 0
        self.day = 1

    def both(self, name: str, *args: Any, **kwargs: Any) -> None:
        got = outcome(lambda: getattr(self.durable, name)(*args, **kwargs))
        want = outcome(lambda: getattr(self.memory, name)(*args, **kwargs))
        assert got == want, (name, args)
        self.returned += got[0] == "returned"

    @rule(
        context=st.sampled_from([*CONTEXTS, ""]),
        items=st.lists(st.sampled_from(ITEMS), max_size=4),
    )
    def teach(self, context: str, items: list[str]) -> None:
        self.both("teach", context, [Detection(i) for i in items])

    @rule()
    def learn(self) -> None:
        self.both("learn_contexts")

    @rule(
        context=st.sampled_from(CONTEXTS),
        items=st.lists(st.sampled_from(ITEMS), max_size=4),
        confidence=st.floats(0.0, 1.0),
        step=st.sampled_from([-1, 0, 0, 1]),
    )
    def observe(self, context: str, items: list[str], confidence: float, step: int) -> None:
        self.day = max(0, self.day + step)
        self.both("observe", [Detection(i, confidence) for i in items], context, self.day)

    @rule(step=st.sampled_from([-1, 0, 1]), robot=st.sampled_from(["sees", "fails", "none"]))
    def end_day(self, step: int, robot: str) -> None:
        def look(context: str) -> list[Detection]:
            if robot == "fails":
                raise RuntimeError("the arm is stuck")
            return [Detection(i) for i in HOUSEHOLD.get(context, ())]

        day = max(0, self.day + step)
        self.both("end_day", day, look=None if robot == "none" else look)

    @rule(names=st.lists(st.sampled_from([*ITEMS, " Milk"]), max_size=3))
    def compare(self, names: list[str]) -> None:
        self.both("compare", names)

    @rule()
    def reset(self) -> None:
        self.both("reset")

    @rule()
    def reopen(self) -> None:
        self.durable.close()
        self.durable = GroceryReminder.open(self.path)

    @invariant()
    def same_state_and_every_returned_call_recorded(self) -> None:
        assert fingerprint(self.durable) == fingerprint(self.memory)
        assert self.durable.last_seq == self.returned

    def teardown(self) -> None:
        self.durable.close()
        self.folder.cleanup()


DurableLikeMemory.TestCase.settings = settings(
    max_examples=25, stateful_step_count=30, deadline=None
)
test_durable_reminder_behaves_like_the_in_memory_one = DurableLikeMemory.TestCase
