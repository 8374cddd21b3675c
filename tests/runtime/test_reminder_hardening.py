"""GroceryReminder under misuse and awkward schedules: clear errors, nothing half-done."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pytest

from ctxmem.encoding import Detection
from ctxmem.exceptions import (
    EmptyMemoryError,
    NotFittedError,
    UnknownContextError,
    ValidationError,
)
from ctxmem.ltcm import LongTermMemory
from ctxmem.predict import MissingReport
from ctxmem.reasoning import ProductReasoner
from ctxmem.runtime import GroceryReminder
from ctxmem.stcm import Observation, ShortTermMemory

HOUSE = {"kitchen": ["milk", "apple"], "office": ["book"]}
REASONERS = ["product", "probabilistic"]


def dets(names: Sequence[str], confidence: float = 1.0) -> list[Detection]:
    return [Detection(n, confidence) for n in names]


def taught(house: Mapping[str, Sequence[str]] = HOUSE, **kwargs: Any) -> GroceryReminder:
    """A taught, learned reminder; the paper's product rule unless ``reasoner`` is given
    (these tests pin its arithmetic)."""
    kwargs.setdefault("reasoner", "product")
    kwargs.setdefault("check_within", 0)  # every reported item to buy, as the paper has it
    r = GroceryReminder(**kwargs)
    for _ in range(3):
        for context, items in house.items():
            r.teach(context, dets(items))
    r.learn_contexts()
    return r


# -- 1. learning fails whole ------------------------------------------------------------------


def test_learning_with_nothing_to_patrol_learns_nothing() -> None:
    r = GroceryReminder()
    with pytest.raises(EmptyMemoryError, match="no context was taught"):
        r.learn_contexts()
    r.teach("storage_space", dets(["milk"]))
    with pytest.raises(EmptyMemoryError, match="storage_space.*patrolled context"):
        r.learn_contexts()
    assert not r.ltcm.is_learned() and r.generation_ == 0
    with pytest.raises(NotFittedError, match="learn_contexts"):
        r.observe(dets(["milk"]), "storage_space", 1)
    with pytest.raises(NotFittedError):
        r.end_day(1)
    assert len(r.stcm) == 0
    empty = GroceryReminder(storage=())
    empty.teach("dining_area", [], allow_empty=True)
    with pytest.raises(EmptyMemoryError, match="holds an object"):
        empty.learn_contexts()
    assert not empty.ltcm.is_learned()


class BindsOnce(ProductReasoner):
    """Binds the first time only, as a reasoner with a bug might."""

    def bind(self, ltcm: LongTermMemory) -> None:
        if getattr(self, "bound", False):
            self.touched = True
            raise RuntimeError("the reasoner cannot bind")
        super().bind(ltcm)
        self.bound = True


def test_a_failed_bind_undoes_the_learning() -> None:
    r = taught(reasoner=BindsOnce(), storage=())
    centroids, generation = r.ltcm.centroids_, r.generation_
    r.teach("bathroom", dets(["soap"]))
    with pytest.raises(RuntimeError, match="cannot bind"):
        r.learn_contexts()
    assert r.ltcm.centroids_ is centroids and r.generation_ == generation
    assert "bathroom" not in r.ltcm.cluster_contexts_
    assert not hasattr(r.reasoner, "touched")  # the reasoner's own state is put back too


# -- 2. teaching after learning is used ------------------------------------------------------


@pytest.mark.parametrize("reasoner", REASONERS)
def test_teaching_after_learning_learns_again_before_the_next_view(reasoner: str) -> None:
    r = taught(reasoner=reasoner, storage=())
    generation = r.generation_
    for _ in range(3):
        r.teach("bathroom", dets(["soap"]))
    assert r.generation_ == generation  # teaching alone learns nothing yet
    r.observe(dets(["milk", "apple"]), "kitchen", 1)
    assert r.generation_ == generation + 1
    assert "bathroom" in r.ltcm.cluster_contexts_
    r.observe(dets(["book"]), "office", 2)
    report = r.end_day(2)
    assert report is not None
    if reasoner == "product":  # the new context is reasoned over: never visited, so missing
        assert "soap" in report.missing
    else:  # the probabilistic reasoner tracks it (and is not fooled by an unvisited context)
        assert "soap" in r.reasoner.missing_probabilities()  # type: ignore[attr-defined]
    # the same model as if everything had been taught before the first learning
    ref = taught({**HOUSE, "bathroom": ["soap"]}, reasoner=reasoner, storage=())
    np.testing.assert_array_equal(r.ltcm.centroids_, ref.ltcm.centroids_)


def test_teaching_after_learning_is_used_by_end_day_too() -> None:
    r = taught(storage=())
    r.observe(dets(["milk", "apple", "book"]), "kitchen", 1)
    for _ in range(3):
        r.teach("kitchen", dets(["milk", "apple", "honey"]))
    report = r.end_day(2)
    assert report is not None and report.missing == ("honey",)


# -- 3. seen is seen, whatever the encoding ---------------------------------------------------


@pytest.mark.parametrize("reasoner", REASONERS)
def test_a_weaker_confidence_than_taught_is_still_seen(reasoner: str) -> None:
    r = GroceryReminder(encoding="confidence", reasoner=reasoner, storage=())
    for _ in range(3):
        r.teach("kitchen", dets(["milk", "apple"], 0.95))
        r.teach("office", dets(["book"], 0.9))
    r.learn_contexts()
    r.observe(dets(["milk", "apple"], 0.4), "kitchen", 1)
    r.observe(dets(["book"], 0.3), "office", 2)
    report = r.end_day(2)
    assert report is not None and report.missing == ()


def test_fewer_copies_than_taught_are_still_seen() -> None:
    r = GroceryReminder(encoding="count", storage=(), reasoner="product")
    for _ in range(3):
        r.teach("kitchen", dets(["milk", "milk", "milk", "apple"]))
        r.teach("office", dets(["book"]))
    r.learn_contexts()
    r.observe(dets(["milk"]), "kitchen", 1)
    r.observe(dets(["book"]), "office", 2)
    report = r.end_day(2)
    assert report is not None and report.missing == ("apple",)


# -- 4. storage is looked at through end_day, never patrolled --------------------------------


@pytest.mark.parametrize("reasoner", REASONERS)
def test_a_patrol_view_of_storage_is_refused(reasoner: str) -> None:
    r = taught({**HOUSE, "storage_space": ["milk"]}, reasoner=reasoner)
    with pytest.raises(ValidationError, match="patrolled context.*end_day.*look") as e:
        r.observe(dets(["milk"]), "storage_space", 1)
    assert not isinstance(e.value, UnknownContextError)
    assert len(r.stcm) == 0
    # milk gone from the kitchen is reported (in storage when the look sees it), not hidden
    r.observe(dets(["apple"]), "kitchen", 1)
    r.observe(dets(["book"]), "office", 2)
    r.observe(dets(["apple"]), "kitchen", 2)  # missed twice: gone rather than not
    report = r.end_day(2, look=lambda ctx: dets(["milk"]))
    assert report is not None and report.in_storage == ("milk",)


# -- 5. one normalisation of item names ------------------------------------------------------


def test_names_match_whatever_the_case_and_spaces() -> None:
    r = GroceryReminder(storage=(), reasoner="product")
    for _ in range(3):
        r.teach("kitchen", dets([" Milk", "apple"]))
        r.teach("office", dets(["book", "milk"]))  # the same category as " Milk"
    r.learn_contexts()
    assert r.vocabulary.labels == ("Milk", "apple", "book")  # the first spelling, trimmed
    r.observe(dets(["APPLE", "book "]), "kitchen", 1)
    report = r.end_day(2)
    assert report is not None and report.missing == ("Milk",)
    assert report.item("milk") is not None
    assert r.compare(["milk"]) == ()
    assert r.compare(["MILK  "]) == ()
    assert r.compare(["Café"]) == ("Milk",)


def test_blank_names_are_refused_everywhere() -> None:
    r = GroceryReminder(storage=())
    with pytest.raises(ValidationError, match="'detections' parameter of GroceryReminder.teach"):
        r.teach("kitchen", dets(["milk", "  "]))
    assert len(r.vocabulary) == 0 and r.contexts == ()
    r = taught(storage=())
    with pytest.raises(ValidationError, match="'detections' parameter of GroceryReminder.observe"):
        r.observe(dets(["\t"]), "kitchen", 1)
    with pytest.raises(ValidationError, match="'user_list'"):
        r.compare(["milk", " "])
    assert len(r.stcm) == 0


# -- 6. skipped days still report ------------------------------------------------------------


def test_end_of_day_every_other_day_still_reports() -> None:
    r = taught(storage=(), stcm_days=2)
    days = []
    for day in (1, 3, 5, 7):
        r.observe(dets(["apple", "book"]), "kitchen", day)
        report = r.end_day(day)
        if report is not None:
            days.append(report.day)
            assert report.missing == ("milk",)
    assert days == [3, 5, 7]
    assert r.report is not None and r.report.items[0].explanation["window"] == [6, 7]


def test_gaps_longer_than_the_window_still_report() -> None:
    r = taught(storage=(), stcm_days=2)
    r.observe(dets(["milk", "apple", "book"]), "kitchen", 1)
    assert r.end_day(1) is None
    report = r.end_day(9)  # the robot was off for a week: the window spans days 1-9
    assert report is not None and report.missing == ()
    r.observe(dets(["apple", "book"]), "kitchen", 30)
    report = r.end_day(30)
    assert report is not None and report.missing == ("milk",)


# -- 7. constructor and look -----------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"storage": None}, "storage"),
        ({"storage": 3}, "storage"),
        ({"storage": ["ok", ""]}, "storage"),
        ({"stcm_days": 0}, "stcm_days"),
        ({"stcm_days": "2"}, "stcm_days"),
        ({"window": "hopping"}, "window"),
        ({"reasoner": "oracle"}, "reasoner"),
        ({"reasoner": 3}, "reasoner"),
        ({"encoding": "bits"}, "encoding"),
        ({"sustain_params": {"r": 1}}, "sustain_params"),
        ({"epochs": 0}, "epochs"),
        ({"epochs": 10**12}, "epochs"),
        ({"seed": -1}, "seed"),
        ({"seed": 1.5}, "seed"),
        ({"min_confidence": 1.5}, "min_confidence"),
        ({"min_confidence": float("nan")}, "min_confidence"),
    ],
)
def test_every_constructor_argument_is_checked(kwargs: dict[str, Any], name: str) -> None:
    with pytest.raises(ValidationError, match=f"'{name}' parameter of GroceryReminder must"):
        GroceryReminder(**kwargs)


def test_no_storage_and_one_storage_context() -> None:
    assert taught(storage=()).storage_contexts == ()
    house = {**HOUSE, "pantry": ["milk"]}
    assert taught(house, storage="pantry").storage_contexts == ("pantry",)


@pytest.mark.parametrize("reasoner", REASONERS)
@pytest.mark.parametrize(
    ("returned", "shown"),
    [(None, "None"), (["milk"], "['milk']"), ([Detection("milk", 2.0)], "confidence=2.0")],
)
def test_a_bad_look_is_named_and_the_day_stays_open(
    reasoner: str, returned: object, shown: str
) -> None:
    r = taught({**HOUSE, "storage_space": ["milk"]}, reasoner=reasoner)
    r.observe(dets(["apple", "book"]), "kitchen", 1)
    r.observe(dets(["apple", "book"]), "office", 2)
    r.observe(dets(["apple"]), "kitchen", 2)  # milk missed twice: gone, so storage is looked at
    with pytest.raises(ValidationError, match="'look' parameter of GroceryReminder.end_day") as e:
        r.end_day(2, look=lambda ctx: returned)  # type: ignore[arg-type, return-value]
    assert shown in str(e.value) and "look('storage_space')" in str(e.value)
    assert r.report is None and len(r.stcm) == 3 and r._last_day is None
    report = r.end_day(2, look=lambda ctx: dets(["milk"]))  # the day can be closed again
    assert report is not None and report.in_storage == ("milk",)


# -- 8. days across shopping -----------------------------------------------------------------


def week(r: GroceryReminder, days: Sequence[int]) -> list[tuple[int, tuple[str, ...]]]:
    """Three days with milk gone from day 2: the reports as (day of the week, missing)."""
    out = []
    for i, day in enumerate(days):
        seen = ["apple", "book"] if i else ["milk", "apple", "book"]
        r.observe(dets(seen), "kitchen", day)
        report = r.end_day(day)
        if report is not None:
            out.append((i + 1, report.missing))
    return out


@pytest.mark.parametrize("reasoner", REASONERS)
def test_after_shopping_the_week_may_start_at_day_1_again(reasoner: str) -> None:
    r = taught(storage=(), stcm_days=2, reasoner=reasoner)
    first = week(r, [1, 2, 3, 4])
    r.reset()
    again = week(r, [1, 2, 3, 4])  # the paper's weeks: day 1 again
    r.reset()
    onward = week(r, [5, 6, 7, 8])  # a robot's calendar: the count goes on
    assert first == again == onward
    assert [d for d, _ in first] == [2, 4]


def test_a_new_period_starts_its_windows_on_its_first_day() -> None:
    r = taught(storage=(), stcm_days=2)
    r.observe(dets(["milk", "apple", "book"]), "kitchen", 1)
    assert r.end_day(1) is None
    r.reset()
    r.observe(dets(["apple", "book"]), "kitchen", 2)  # shopping mid-window: count from day 2
    assert r.end_day(2) is None
    report = r.end_day(3)
    assert report is not None and report.missing == ("milk",)
    r.observe(dets(["milk"]), "kitchen", 4)
    with pytest.raises(ValidationError, match="after day 3"):
        r.observe(dets(["milk"]), "kitchen", 3)  # within a period days never go back


def test_the_stcm_counts_from_the_first_day_used() -> None:
    r = taught(storage=(), stcm_days=3)
    r.observe(dets(["milk"]), "kitchen", 4)
    assert [r.end_day(d) is not None for d in (4, 5, 6)] == [False, False, True]
    assert isinstance(r.report, MissingReport) and r.report.day == 6
    m = ShortTermMemory(days=3)
    m.add(Observation(np.ones(1), "kitchen", 4))
    assert m.due(4)  # a bare memory counts from its start_day (1), the runtime from day 4


def test_a_window_without_a_single_view_reports_nothing_with_the_product_rule() -> None:
    """Days the robot was off close with no views: no view is no evidence of absence."""
    r = GroceryReminder(storage=(), reasoner="product", check_within=0)
    for _ in range(3):
        r.teach("kitchen", [Detection("milk"), Detection("apple")])
        r.teach("office", [Detection("book")])
    r.learn_contexts()
    assert r.end_day(1) is None
    empty = r.end_day(2)
    assert empty is not None and empty.items == ()  # processed, and nothing accused
    r.observe([Detection("apple")], "kitchen", day=3)
    assert r.end_day(3) is None
    assert r.end_day(4).missing == ("book", "milk")  # type: ignore[union-attr]
