"""The probabilistic reasoner: properties, explanations, bad input."""

from __future__ import annotations

import functools
import itertools
from collections.abc import Callable

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from ctxmem.encoding import Detection
from ctxmem.exceptions import NotFittedError, ValidationError
from ctxmem.reasoning import (
    BeliefParams,
    ProbabilisticReasoner,
    day_transition,
    observation_log_likelihood,
)
from ctxmem.reasoning.decision import best_f1_set, cost_set
from ctxmem.runtime import GroceryReminder
from ctxmem.stcm import Observation
from strategies import patrol_views

HOUSE = {
    "home_office": ["book", "mouse", "keyboard"],
    "kitchen": ["milk", "apple", "cereal"],
    "dining_area": [],
}


def learned(params: BeliefParams | None = None, noisy: bool = True) -> GroceryReminder:
    """A reminder taught 5 views per context; with ``noisy`` one object missed per view."""
    r = GroceryReminder(reasoner=ProbabilisticReasoner(params), storage=())
    for v in range(5):
        for ctx, items in HOUSE.items():
            seen = [i for k, i in enumerate(items) if not (noisy and k == v % max(len(items), 1))]
            r.teach(ctx, [Detection(i) for i in seen], allow_empty=True)  # an empty dining area
    r.learn_contexts()
    return r


REMINDER = learned()
LABELS = REMINDER.vocabulary.labels
CONTEXTS = REMINDER.patrolled_contexts


def fresh() -> ProbabilisticReasoner:
    p = ProbabilisticReasoner(REMINDER.reasoner.params)  # type: ignore[attr-defined]
    p.bind(REMINDER.ltcm)
    return p


def view(ctx: int, detected: tuple[bool, ...], day: int) -> Observation:
    return Observation(np.array(detected, dtype=float), CONTEXTS[ctx], day)


def feed(p: ProbabilisticReasoner, days: list[list[tuple[int, tuple[bool, ...]]]]) -> None:
    for day, views in enumerate(days, start=1):
        for ctx, det in views:
            p.observe(view(ctx, det, day))
        p.end_day(day)


def p_missing(p: ProbabilisticReasoner) -> np.ndarray:
    probs = p.missing_probabilities()
    return np.array([probs[name] for name in LABELS])


def test_rates_are_estimated_from_the_taught_views() -> None:
    p = fresh()
    k = CONTEXTS.index("kitchen")
    milk = LABELS.index("milk")
    # taught: 4 of 5 kitchen views show milk; shrunk toward the pooled rate, below 1
    assert 0.6 < p.p_detect_[milk, k] < 0.95
    assert (p.p_false_ < 0.1).all()
    assert p.home_[milk].argmax() == k
    override = ProbabilisticReasoner(BeliefParams(detection_rate=0.5, false_detection_rate=0.01))
    override.bind(REMINDER.ltcm)
    assert np.allclose(override.p_detect_, 0.5) and np.allclose(override.p_false_, 0.01)


def test_no_evidence_leaves_the_prior() -> None:
    p = fresh()
    assert np.allclose(p_missing(p), p.params.prior_missing)
    still = ProbabilisticReasoner(BeliefParams(run_out=0.0, restock=0.0, move=0.0))
    still.bind(REMINDER.ltcm)
    for day in range(1, 30):
        still.end_day(day)
    assert np.allclose(p_missing(still), still.params.prior_missing)


@given(patrol_views(len(CONTEXTS), len(LABELS)))
def test_probabilities_are_probabilities(days: list[list[tuple[int, tuple[bool, ...]]]]) -> None:
    p = fresh()
    feed(p, days)
    m = p_missing(p)
    assert ((m >= 0) & (m <= 1)).all()
    loc = p.location_probabilities()
    assert np.allclose(loc.sum(axis=1), 1.0)


@given(
    patrol_views(len(CONTEXTS), len(LABELS)),
    st.integers(0, len(CONTEXTS) - 1),
    st.integers(0, len(LABELS) - 1),
)
def test_a_detection_never_raises_p_missing(
    days: list[list[tuple[int, tuple[bool, ...]]]], ctx: int, item: int
) -> None:
    p = fresh()
    feed(p, days)
    before = p_missing(p)
    flags = tuple(j == item for j in range(len(LABELS)))
    p.observe(view(ctx, flags, len(days)))
    assert p_missing(p)[item] <= before[item] + 1e-12


@given(patrol_views(len(CONTEXTS), len(LABELS)), st.integers(1, 6))
def test_more_misses_where_expected_never_lower_p_missing(
    days: list[list[tuple[int, tuple[bool, ...]]]], misses: int
) -> None:
    p = fresh()
    feed(p, days)
    k = CONTEXTS.index("kitchen")
    milk = LABELS.index("milk")
    nothing = tuple(False for _ in LABELS)
    trace = [p_missing(p)[milk]]
    for _ in range(misses):
        p.observe(view(k, nothing, len(days)))
        trace.append(p_missing(p)[milk])
    assert all(b >= a - 1e-12 for a, b in itertools.pairwise(trace))


@given(patrol_views(len(CONTEXTS), len(LABELS), max_days=1, max_views=6), st.randoms())
def test_order_within_a_day_does_not_matter(
    days: list[list[tuple[int, tuple[bool, ...]]]], rnd: object
) -> None:
    a, b = fresh(), fresh()
    views = days[0]
    shuffled = list(views)
    rnd.shuffle(shuffled)  # type: ignore[attr-defined]
    feed(a, [views])
    feed(b, [shuffled])
    np.testing.assert_allclose(a.log_belief_, b.log_belief_, atol=1e-9)


def test_misses_where_expected_make_an_item_missing() -> None:
    p = fresh()
    k = CONTEXTS.index("kitchen")
    all_but_milk = tuple(name != "milk" for name in LABELS)
    for day in (1, 2):
        for _ in range(3):
            p.observe(view(k, all_but_milk, day))
    report = p.report(REMINDER.stcm, 2)
    assert report.missing == ("milk",)
    item = report.items[0]
    assert item.probability is not None and item.probability >= p.params.threshold
    assert item.explanation["expected_in"] == ["kitchen"]
    # were it still here, it would now more likely be elsewhere than in the kitchen
    assert item.explanation["believed_in"]["context"] != "kitchen"
    assert item.explanation["informative_visits_since"] == 6
    assert item.explanation["last_seen"] is None


def test_a_moved_item_is_looked_for_where_it_was_seen() -> None:
    p = fresh()
    k, dining = CONTEXTS.index("kitchen"), CONTEXTS.index("dining_area")
    cereal = LABELS.index("cereal")
    only = tuple(name == "cereal" for name in LABELS)
    p.observe(view(dining, only, 1))
    p.observe(view(dining, only, 1))
    assert p.location_probabilities()[cereal].argmax() == dining
    for _ in range(4):  # the kitchen no longer counts against it
        p.observe(view(k, tuple(n in ("milk", "apple") for n in LABELS), 1))
    assert p.missing_probabilities()["cereal"] < 0.05
    # ... while the same kitchen misses would make it missing had it not been seen
    q = fresh()
    for _ in range(4):
        q.observe(view(k, tuple(n in ("milk", "apple") for n in LABELS), 1))
    assert q.missing_probabilities()["cereal"] > 0.5


def test_old_evidence_fades_between_days() -> None:
    p = fresh()
    k = CONTEXTS.index("kitchen")
    every = tuple(True for _ in LABELS)
    p.observe(view(k, every, 1))
    seen = p.missing_probabilities()["milk"]
    p.end_day(1)
    later = p.beliefs_on(10)
    assert np.exp(later[LABELS.index("milk"), 0]) > seen  # may have run out since


def test_years_of_visits_stay_finite() -> None:
    p = fresh()
    rng = np.random.default_rng(0)
    for day in range(1, 1001):
        for _ in range(3):
            det = tuple(bool(x) for x in rng.random(len(LABELS)) < 0.3)
            p.observe(view(int(rng.integers(len(CONTEXTS))), det, day))
    assert np.isfinite(p.log_belief_).all()
    np.testing.assert_allclose(np.exp(p.log_belief_).sum(axis=1), 1.0, atol=1e-12)


def test_transition_and_likelihood_are_proper() -> None:
    p = fresh()
    b = day_transition(p.log_belief_, 3, p.params, np.log(p.home_))
    np.testing.assert_allclose(np.exp(b).sum(axis=1), 1.0)
    ll = observation_log_likelihood(np.zeros(len(LABELS), bool), 0, p.p_detect_, p.p_false_)
    assert ll.shape == (len(LABELS), 1 + len(CONTEXTS)) and (ll <= 0).all()


def test_visit_values_prefer_the_uncertain_context() -> None:
    p = fresh()
    k = CONTEXTS.index("kitchen")
    all_but_milk = tuple(name != "milk" for name in LABELS)
    for _ in range(2):
        p.observe(view(k, all_but_milk, 1))
    values = p.visit_values(1, decision=True, visits=3)
    assert max(values, key=values.__getitem__) == "kitchen"
    info = p.visit_values(1)
    assert set(info) == set(CONTEXTS) and all(v >= 0 for v in info.values())


def test_end_to_end_with_the_runtime() -> None:
    r = learned()
    r.observe([Detection("book"), Detection("mouse"), Detection("keyboard")], "home_office", 1)
    for _ in range(3):
        r.observe([Detection("apple"), Detection("cereal")], "kitchen", 1)
    r.end_day(1)
    for _ in range(3):
        r.observe([Detection("apple"), Detection("cereal")], "kitchen", 2)
    report = r.end_day(2)
    assert report is not None and report.reasoner == "probabilistic"
    assert report.missing == ("milk",)
    r.reset()
    assert np.allclose(p_missing(r.reasoner), r.reasoner.params.prior_missing)  # type: ignore[arg-type]


def test_bad_input() -> None:
    with pytest.raises(NotFittedError):
        ProbabilisticReasoner().observe(view(0, (True,) * len(LABELS), 1))
    with pytest.raises(ValidationError, match="'threshold' parameter of BeliefParams"):
        BeliefParams(threshold=1.0)
    with pytest.raises(ValidationError, match="'run_out'"):
        BeliefParams(run_out=-0.1)
    with pytest.raises(ValidationError, match="'detection_prior'"):
        BeliefParams(detection_prior=(1.0,))  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="above false_detection_rate"):
        BeliefParams(detection_rate=0.1, false_detection_rate=0.2)
    with pytest.raises(ValidationError, match="'params'"):
        ProbabilisticReasoner(params={"threshold": 0.5})  # type: ignore[arg-type]
    p = fresh()
    p.observe(view(0, (False,) * len(LABELS), 3))
    before = p.log_belief_.copy()
    with pytest.raises(ValidationError, match="day 3 or later"):
        p.observe(view(0, (True,) * len(LABELS), 2))
    np.testing.assert_array_equal(p.log_belief_, before)
    with pytest.raises(ValidationError, match="'visits'"):
        p.visit_values(3, visits=0)


def stored_reminder(reasoner: str) -> GroceryReminder:
    """Taught through a detector that finds each object in 3 views of 5."""
    r = GroceryReminder(reasoner=reasoner)
    for v in range(5):
        r.teach(
            "kitchen",
            [Detection(i) for i in ("milk", "cereal") if (v + len(i)) % 5 < 3],
            allow_empty=True,
        )
        r.teach("home_office", [Detection("book")] if v % 5 < 3 else [], allow_empty=True)
        r.teach("storage_space", [Detection("cereal")] if v % 5 < 3 else [], allow_empty=True)
    r.learn_contexts()
    return r


def test_one_missed_look_at_a_taught_spare_keeps_it_in_storage() -> None:
    prob, prod = stored_reminder("probabilistic"), stored_reminder("product")
    for r in (prob, prod):
        for _ in range(3):
            r.observe([Detection("book")], "home_office", 1)
            r.observe([], "kitchen", 1)
        r.end_day(1)
    blind = prob.end_day(2, look=lambda ctx: [])
    assert blind is not None and blind.in_storage == ("cereal",) and blind.missing == ("milk",)
    paper = prod.end_day(2, look=lambda ctx: [])  # the paper's check needs a detection
    assert paper is not None and set(paper.missing) == {"milk", "cereal"}
    # looks that keep missing it accumulate: the spare is believed used up
    spare_odds = prob.reasoner.spare_log_odds_.copy()  # type: ignore[attr-defined]
    views = {"storage_space": np.zeros(len(prob.vocabulary))}
    for _ in range(5):
        found = prob.reasoner.spares(views, ["cereal", "milk"])
    assert found == {}
    assert (prob.reasoner.spare_log_odds_ < spare_odds).all()  # type: ignore[attr-defined]


def test_a_seen_spare_is_in_storage_for_both_reasoners() -> None:
    for reasoner in ("probabilistic", "product"):
        r = stored_reminder(reasoner)
        views = {"storage_space": np.array([float(x == "cereal") for x in r.vocabulary])}
        assert r.reasoner.spares(views, ["cereal", "milk", "bread"]) == {"cereal": "storage_space"}


def test_patrol_views_refine_the_detection_rate() -> None:
    """Taught views say 4/5; a detector that finds milk in 1 view of 2 on patrol is learned."""
    learning, fixed = fresh(), ProbabilisticReasoner(BeliefParams(learn_rates=False))
    fixed.bind(REMINDER.ltcm)
    k, milk = CONTEXTS.index("kitchen"), LABELS.index("milk")
    for day in range(1, 41):
        for v in range(2):
            flags = tuple(name != "milk" or v == 0 for name in LABELS)
            for p in (learning, fixed):
                p.observe(view(k, flags, day))
        for p in (learning, fixed):
            p.end_day(day)
    learning.observe(view(k, (True,) * len(LABELS), 41))  # the day boundary applies them
    assert abs(learning.p_detect_[milk, k] - 0.5) < abs(fixed.p_detect_[milk, k] - 0.5)
    assert abs(learning.p_detect_[milk, k] - 0.5) < 0.1


def test_binding_again_keeps_what_the_views_taught() -> None:
    """Bound again to the same learning, nothing is lost: the rates the patrol views taught,
    every belief, the evidence counts and the day (a fresh reasoner starts from the taught
    views)."""
    p = fresh()
    k = CONTEXTS.index("kitchen")
    for day in (1, 2, 3):
        p.observe(view(k, (False,) * len(LABELS), day))
    p.end_day(3)
    p.observe(view(k, (False,) * len(LABELS), 4))  # the rates learn from day 3's views
    before = (p.p_detect_.copy(), p.log_belief_, p._informative.copy(), p.day_)
    assert not np.array_equal(before[0], fresh().p_detect_)
    p.bind(REMINDER.ltcm)
    np.testing.assert_array_equal(p.p_detect_, before[0])
    np.testing.assert_array_equal(p.log_belief_, before[1])
    np.testing.assert_array_equal(p._informative, before[2])
    assert p.day_ == before[3] == 4


def test_where_moved_items_turn_up_is_learned() -> None:
    p, fixed = fresh(), ProbabilisticReasoner(BeliefParams(learn_moves=False))
    fixed.bind(REMINDER.ltcm)
    dining = CONTEXTS.index("dining_area")
    uniform = np.full(len(CONTEXTS), -np.log(len(CONTEXTS)))
    np.testing.assert_allclose(p._log_dest(), uniform)  # nothing seen yet
    only_cereal = tuple(name == "cereal" for name in LABELS)
    for day in range(1, 6):  # cereal keeps turning up in the dining area
        for q in (p, fixed):
            q.observe(view(dining, only_cereal, day))
    for q in (p, fixed):
        q.end_day(6)
        q.observe(view(0, (False,) * len(LABELS), 7))
    dest = np.exp(p._log_dest())
    assert dest.argmax() == dining and dest[dining] > 0.5
    np.testing.assert_allclose(fixed._log_dest(), uniform)
    b = day_transition(p.log_belief_, 1, p.params, np.log(p.home_), p._log_dest())
    np.testing.assert_allclose(np.exp(b).sum(axis=1), 1.0)


@pytest.mark.parametrize(
    ("params", "rule"),
    [
        (BeliefParams(decision="expected-f1"), lambda p: best_f1_set(p)),
        (BeliefParams(decision="cost", false_alarm_cost=1.0, miss_cost=4.0), lambda p: p > 0.2),
        (BeliefParams(decision="cost", false_alarm_cost=2.0, miss_cost=1.0), lambda p: p > 2 / 3),
        (BeliefParams(threshold=0.3), lambda p: p >= 0.3),
    ],
)
def test_a_report_chooses_its_items_by_the_decision_rule(
    params: BeliefParams, rule: Callable[[np.ndarray], np.ndarray]
) -> None:
    p = ProbabilisticReasoner(params)
    p.bind(REMINDER.ltcm)
    k = CONTEXTS.index("kitchen")
    o = CONTEXTS.index("home_office")
    partly = tuple(name in ("cereal",) for name in LABELS)  # milk and apple not seen
    mouse_once = tuple(name in ("book", "keyboard") for name in LABELS)  # nor the mouse, once
    for day in (1, 2):
        for _ in range(3):
            p.observe(view(k, partly, day))
    p.observe(view(o, mouse_once, 2))
    report = p.report(REMINDER.stcm, 2)
    probs = p.missing_probabilities()
    names = np.array(LABELS)
    gone = np.array([probs[name] for name in LABELS])
    want = set(names[rule(gone)].tolist())
    assert set(report.missing) == want
    assert 0 < len(want) < len(LABELS) or params.decision == "threshold"


def test_decision_parameters_are_checked() -> None:
    with pytest.raises(ValidationError, match="'decision' parameter of BeliefParams"):
        BeliefParams(decision="vote")
    with pytest.raises(ValidationError, match="'miss_cost' parameter of BeliefParams"):
        BeliefParams(miss_cost=0.0)


@functools.cache
def cereal_home() -> GroceryReminder:
    """A reminder whose storage was taught cereal (learnt once: binding is deterministic)."""
    r = GroceryReminder(reasoner="probabilistic")
    for v in range(5):
        r.teach(
            "kitchen",
            [Detection(i) for i in ("milk", "cereal") if (v + len(i)) % 5 < 3],
            allow_empty=True,
        )
        r.teach("storage_space", [Detection("cereal")] if v % 5 < 3 else [], allow_empty=True)
    r.learn_contexts()
    return r


def spare_belief(spare_run_out: float, looks: list[tuple[int, bool]]) -> float:
    """P(a cereal spare is in storage) after looks (day, seen) in a reminder's storage."""
    r = cereal_home()
    p = ProbabilisticReasoner(BeliefParams(spare_run_out=spare_run_out))
    p.bind(r.ltcm)
    cereal = r.vocabulary.labels.index("cereal")
    for day, seen in looks:
        p.observe(Observation(np.zeros(len(r.vocabulary)), "kitchen", day))
        p.report(r.stcm, day)
        lv = np.array([float(seen and x == "cereal") for x in r.vocabulary])
        p.spares({"storage_space": lv}, ["cereal"])
    return float(1.0 / (1.0 + np.exp(-p.spare_log_odds_[cereal, 0])))


def test_a_spare_believed_in_storage_fades_between_looks() -> None:
    # Seen on day 1; missed on day 3 and day 5: with spares used up at 0.2 a day the
    # cupboard is believed empty, with spares that last (1e-9) it is not.
    looks = [(1, True), (3, False), (5, False)]
    assert spare_belief(0.2, looks) < 0.5 < spare_belief(1e-9, looks)
    # Days matter, not looks: the same looks further apart leave less belief.
    assert spare_belief(0.1, [(1, True), (6, False)]) < spare_belief(0.1, [(1, True), (2, False)])
    # Without looks in between the prior stands on the first day it is used.
    assert spare_belief(0.1, [(4, True)]) == pytest.approx(spare_belief(1e-9, [(4, True)]))


@given(rate=st.floats(0.01, 0.9), days=st.lists(st.integers(1, 30), min_size=1, max_size=6))
def test_the_spare_belief_never_grows_without_a_detection(rate: float, days: list[int]) -> None:
    looks = [(d, False) for d in sorted(set(days))]
    beliefs = [spare_belief(rate, looks[: k + 1]) for k in range(len(looks))]
    assert all(b2 <= b1 + 1e-12 for b1, b2 in itertools.pairwise(beliefs))


def test_spare_run_out_is_checked() -> None:
    for bad in (-0.1, 1.0, float("nan"), "0.1"):
        with pytest.raises(ValidationError, match="spare_run_out.*BeliefParams"):
            BeliefParams(spare_run_out=bad)  # type: ignore[arg-type]


def false_rate_after_phantoms(learn_false_rates: bool) -> float:
    """The false-detection rate of the book after a week of phantom kitchen books."""
    p = ProbabilisticReasoner(BeliefParams(learn_false_rates=learn_false_rates))
    p.bind(REMINDER.ltcm)
    book, kitchen, office = (
        LABELS.index("book"),
        CONTEXTS.index("kitchen"),
        CONTEXTS.index("home_office"),
    )
    rng = np.random.default_rng(0)
    for day in range(1, 8):
        for _ in range(4):
            seen = np.zeros(len(LABELS), dtype=bool)
            seen[[LABELS.index("milk"), LABELS.index("apple")]] = True
            seen[book] = rng.random() < 0.3  # a phantom book in a third of the kitchen views
            p.observe(Observation(seen.astype(float), CONTEXTS[kitchen], day))
            office_view = np.zeros(len(LABELS), dtype=bool)
            office_view[book] = True
            p.observe(Observation(office_view.astype(float), CONTEXTS[office], day))
        p.end_day(day)
    p.report(REMINDER.stcm, 8)
    return float(p.p_false_[book])


def test_false_detection_rates_are_learned_on_patrol_when_asked() -> None:
    taught = fresh().p_false_[LABELS.index("book")]
    assert false_rate_after_phantoms(False) == pytest.approx(taught)
    learned_rate = false_rate_after_phantoms(True)
    assert learned_rate > 2 * taught  # toward the phantom rate of the views
    assert learned_rate < 0.3


def unseen_days(params: BeliefParams, days: int) -> ProbabilisticReasoner:
    p = ProbabilisticReasoner(params)
    p.bind(REMINDER.ltcm)
    p.end_day(1)
    p.end_day(days)
    p.end_day(days + 1)
    return p


def test_items_never_seen_leave_the_learned_run_out_where_it_was() -> None:
    for days in (2, 10, 40):
        p = unseen_days(BeliefParams(), days)
        assert p._dynamics.run_out == pytest.approx(p.params.run_out, rel=1e-9)


def run_out_after_a_week(vanish: bool) -> float:
    """The learned run_out after a week in which every kitchen item is seen every visit,
    or the kitchen empties on day 2."""
    p = ProbabilisticReasoner(BeliefParams(run_out_pooling=6.0))
    p.bind(REMINDER.ltcm)
    for day in range(1, 8):
        for ctx, items in HOUSE.items():
            if not items:
                continue
            there = not (vanish and ctx == "kitchen" and day >= 2)
            det = tuple(there and name in items for name in LABELS)
            for _ in range(3):
                p.observe(view(CONTEXTS.index(ctx), det, day))
        p.end_day(day)
    p.reset()  # shopping: the week's run-outs are counted
    p.end_day(8)
    p.end_day(9)
    return p._dynamics.run_out


def test_the_run_out_rate_follows_the_household() -> None:
    steady, emptied = run_out_after_a_week(False), run_out_after_a_week(True)
    assert steady < 0.03 < 0.1 < emptied  # the prior's 0.1 moves both ways
    off = ProbabilisticReasoner(BeliefParams(learn_run_out=False))
    off.bind(REMINDER.ltcm)
    off.end_day(1)
    off.end_day(5)
    assert off._dynamics.run_out == off.params.run_out


def test_the_default_threshold_is_the_equal_cost_cut() -> None:
    # Nothing tuned: the default reports what is more likely gone than not, as the cost
    # rule does when a false alarm and a miss cost the same.
    equal = ProbabilisticReasoner(BeliefParams(decision="cost"))
    equal.bind(REMINDER.ltcm)
    assert fresh().decision_threshold() == equal.decision_threshold() == 0.5
    p = np.array([0.2, 0.4999, 0.5001, 0.9])
    assert list(p >= BeliefParams().threshold) == list(cost_set(p, 1.0, 1.0))


def test_the_patrol_aims_at_the_decision_rule_s_cut() -> None:
    cost = ProbabilisticReasoner(BeliefParams(decision="cost", false_alarm_cost=1.0, miss_cost=3.0))
    cost.bind(REMINDER.ltcm)
    assert cost.decision_threshold() == pytest.approx(0.25)
    assert fresh().decision_threshold() == 0.5
    pooled = ProbabilisticReasoner(BeliefParams(decision="pooled-f1"))
    pooled.bind(REMINDER.ltcm)
    assert pooled.decision_threshold() == 0.5  # no report yet
    feed(pooled, [[(1, (False,) * len(LABELS))] * 3] * 3)
    pooled.report(REMINDER.stcm, 4)
    tp, total = pooled._f1_record
    assert total > 0 and pooled.decision_threshold() == pytest.approx(tp / total)


def test_pooled_f1_reports_what_the_record_asks() -> None:
    # The same beliefs, a good and a poor record: the poor one reports more.
    def report(record: tuple[float, float]) -> set[str]:
        p = ProbabilisticReasoner(BeliefParams(decision="pooled-f1"))
        p.bind(REMINDER.ltcm)
        feed(p, [[(1, (False,) * len(LABELS))] * 2] * 2)
        p._f1_record = record
        return set(p.report(REMINDER.stcm, 3).missing)

    good, poor = report((95.0, 200.0)), report((30.0, 200.0))
    assert good < poor


def test_items_never_seen_leave_the_learned_move_rate_where_it_was() -> None:
    for days in (2, 10):
        p = unseen_days(BeliefParams(learn_move_rate=True), days)
        assert p._dynamics.move == pytest.approx(p.params.move, rel=1e-9)


def move_rate_after_a_week(moved: bool) -> float:
    """The learned move rate after a week in which the book stays in the office, or
    turns up in the kitchen (and not in the office) from day 2 on."""
    p = ProbabilisticReasoner(BeliefParams(learn_move_rate=True, move_pooling=6.0))
    p.bind(REMINDER.ltcm)
    book = LABELS.index("book")
    for day in range(1, 8):
        away = moved and day >= 2
        for ctx, items in HOUSE.items():
            if not items:
                continue
            det = [name in items for name in LABELS]
            det[book] = (ctx == "kitchen") if away else (ctx == "home_office")
            for _ in range(3):
                p.observe(view(CONTEXTS.index(ctx), tuple(det), day))
        p.end_day(day)
    p.end_day(8)
    return p._dynamics.move


def test_the_move_rate_follows_the_household() -> None:
    steady, moved = move_rate_after_a_week(False), move_rate_after_a_week(True)
    assert steady < moved
    assert steady < 0.05  # the prior's 0.05: nothing moved
    assert ProbabilisticReasoner().params.learn_move_rate is False
