"""A rule-based state machine over GroceryReminder: valid calls keep its invariants, and
every call that raises leaves its state exactly as it was — bad days, storage contexts,
malformed detections, a look that fails or returns garbage, teaching after learning,
shopping and a new week from day 1."""

from __future__ import annotations

import copy

import numpy as np
from hypothesis import settings
from hypothesis import strategies as st
from hypothesis.stateful import RuleBasedStateMachine, initialize, invariant, rule

from ctxmem.encoding import Detection, normalize_name
from ctxmem.exceptions import CtxmemError
from ctxmem.runtime import GroceryReminder

CONTEXTS = {"kitchen": ["milk", "apple"], "office": ["book"], "storage_space": ["milk"]}
ITEMS = ["milk", "apple", "book", "unicorn", " Milk", "APPLE"]
TAUGHT_LATER = ["milk", "pear", " Book", "  "]  # "  " is refused


def snapshot(r: GroceryReminder) -> tuple[object, ...]:
    reasoner_state = copy.deepcopy(
        {k: v for k, v in vars(r.reasoner).items() if k not in ("_ltcm",)}
    )
    learned = {k: repr(v) for k, v in r.ltcm.learned_state().items() if k != "model_"}
    return (
        r.vocabulary.labels,
        repr(r.ltcm.n_examples()),
        repr(learned),
        tuple((o.context, o.day, o.lv.tobytes()) for o in r.stcm.observations),
        (r.stcm.start_day, r.stcm.processed_day_),
        r.grocery_list.missing,
        r.grocery_list.in_storage,
        len(r.grocery_list.history),
        (r._last_day, r._period_open, r._stale),
        r.generation_,
        repr(reasoner_state),
    )


class ReminderMachine(RuleBasedStateMachine):
    @initialize(reasoner=st.sampled_from(["product", "probabilistic"]))
    def setup(self, reasoner: str) -> None:
        self.r = GroceryReminder(reasoner=reasoner)
        for _ in range(3):
            for ctx, items in CONTEXTS.items():
                self.r.teach(ctx, [Detection(i) for i in items])
        self.r.learn_contexts()
        self.day = 1

    def attempt(self, call: object) -> None:
        before = snapshot(self.r)
        try:
            call()  # type: ignore[operator]
        except (CtxmemError, RuntimeError):  # RuntimeError: a look that fails on purpose
            assert snapshot(self.r) == before

    @rule(
        context=st.sampled_from([*CONTEXTS, "garage", ""]),
        seen=st.lists(st.sampled_from(ITEMS), max_size=4),
        offset=st.integers(-1, 1),
    )
    def observe(self, context: str, seen: list[str], offset: int) -> None:
        self.attempt(
            lambda: self.r.observe([Detection(i) for i in seen], context, self.day + offset)
        )

    @rule(
        offset=st.integers(-1, 2),
        storage=st.lists(st.sampled_from(ITEMS), max_size=2),
        look=st.sampled_from(["fine", "none", "strings", "raises"]),
    )
    def end_day(self, offset: int, storage: list[str], look: str) -> None:
        day = self.day + offset

        def camera(context: str) -> object:
            if look == "raises":
                raise RuntimeError("the robot could not reach the storage")
            if look == "none":
                return None
            if look == "strings":
                return list(storage)
            return [Detection(i) for i in storage]

        self.attempt(lambda: self.r.end_day(day, look=camera))  # type: ignore[arg-type]
        if self.r._last_day is not None:
            self.day = self.r._last_day + 1

    @rule(
        context=st.sampled_from(["kitchen", "office", "storage_space", "garage", ""]),
        seen=st.lists(st.sampled_from(TAUGHT_LATER), max_size=3),
    )
    def teach(self, context: str, seen: list[str]) -> None:
        self.attempt(lambda: self.r.teach(context, [Detection(i) for i in seen]))

    @rule(restart=st.booleans())
    def shop(self, restart: bool) -> None:
        self.r.reset()
        assert self.r.grocery_list.missing == () and len(self.r.stcm) == 0
        if restart:  # the next week may count from day 1 again
            self.day = 1

    @rule(user=st.lists(st.sampled_from(ITEMS), max_size=3))
    def compare(self, user: list[str]) -> None:
        out = self.r.compare(user)
        crossed = {normalize_name(u) for u in user}
        assert set(out) <= set(self.r.grocery_list.missing)
        assert not {normalize_name(o) for o in out} & crossed

    @invariant()
    def list_is_consistent(self) -> None:
        if not hasattr(self, "r"):
            return
        assert not set(self.r.grocery_list.missing) & set(self.r.grocery_list.in_storage)
        assert set(self.r.grocery_list.missing) <= set(self.r.vocabulary)
        assert "unicorn" not in self.r.vocabulary
        assert len({normalize_name(n) for n in self.r.vocabulary}) == len(self.r.vocabulary)
        days = [o.day for o in self.r.stcm.observations]
        assert days == sorted(days)
        assert "storage_space" not in {o.context for o in self.r.stcm.observations}
        probs = getattr(self.r.reasoner, "missing_probabilities", None)
        if probs is not None:
            p = np.array(list(probs().values()))
            assert ((p >= 0) & (p <= 1)).all()


ReminderMachine.TestCase.settings = settings(max_examples=40, stateful_step_count=25, deadline=None)
TestReminderMachine = ReminderMachine.TestCase
