"""The probabilistic reasoner step by step, against the formulas of its documentation:
the value of a visit (information in bits, or the risk of the report's decision), the
beliefs of a later day, the decision rules' cut, and the days it accepts."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from ctxmem.encoding import Detection
from ctxmem.reasoning import BeliefParams, ProbabilisticReasoner, day_transition
from ctxmem.reasoning.decision import best_f1_set
from ctxmem.runtime import GroceryReminder
from ctxmem.stcm import Observation, ShortTermMemory

#: The last context holds nothing: no item has a detection rate of its own there.
HOUSE = {
    "home_office": ["book", "mouse", "keyboard"],
    "kitchen": ["milk", "apple", "cereal", "honey"],
    "dining_area": [],
}


def bound(
    params: BeliefParams | None = None, house: dict[str, list[str]] = HOUSE
) -> ProbabilisticReasoner:
    r = GroceryReminder(reasoner=ProbabilisticReasoner(params), storage=())
    for v in range(5):
        for ctx, items in house.items():
            r.teach(
                ctx, [Detection(i) for k, i in enumerate(items) if k != v % 4], allow_empty=True
            )
    r.learn_contexts()
    assert isinstance(r.reasoner, ProbabilisticReasoner)
    return r.reasoner


def look(p: ProbabilisticReasoner, context: str, day: int, *seen: str) -> None:
    lv = np.array([float(x in seen) for x in p.labels_])
    p.observe(Observation(lv, context, day))


def lived_in(p: ProbabilisticReasoner) -> None:
    """Two days of views: the milk is not where it was taught, the book turns up in the
    kitchen, the rest is seen now and then."""
    for day in (1, 2):
        look(p, "kitchen", day, "apple", "cereal", "book")
        look(p, "home_office", day, "mouse", "keyboard")
        look(p, "kitchen", day, "apple", "honey")
        look(p, "dining_area", day)


def entropy_bits(g: float) -> float:
    if g <= 0.0 or g >= 1.0:
        return 0.0
    return -(g * math.log2(g) + (1.0 - g) * math.log2(1.0 - g))


def direct_visit_values(
    p: ProbabilisticReasoner, day: int, decision: bool, visits: int
) -> dict[str, float]:
    """The value of ``visits`` views of each context, item by item and count by count, from
    the documented model: a view detects an item with q = 1 − (1 − p_detect)(1 − p_false)
    in the viewed context and with p_false in every other state."""
    b = np.exp(p.beliefs_on(day))[p.tracked_]
    t = p.decision_threshold()

    def loss(g: float) -> float:
        return min((1 - t) * g, t * (1 - g)) if decision else entropy_bits(g)

    pd, pf = p.p_detect_[p.tracked_], p.p_false_[p.tracked_]
    out = {}
    for c, ctx in enumerate(p.contexts_):
        total = 0.0
        for i in range(b.shape[0]):
            gone, here = b[i, 0], b[i, 1 + c]
            elsewhere = b[i, 1:].sum() - here
            q, f = 1 - (1 - pd[i, c]) * (1 - pf[i]), pf[i]
            after = 0.0
            for k in range(visits + 1):
                f_k = math.comb(visits, k) * f**k * (1 - f) ** (visits - k)
                q_k = math.comb(visits, k) * q**k * (1 - q) ** (visits - k)
                p_k = (gone + elsewhere) * f_k + here * q_k
                after += p_k * loss(gone * f_k / p_k)
            total += max(loss(gone) - after, 0.0)
        out[ctx] = total
    return out


@pytest.mark.parametrize("decision", [False, True])
@pytest.mark.parametrize("visits", [1, 3])
def test_visit_values_are_the_expected_reduction_of_the_loss(decision: bool, visits: int) -> None:
    p = bound()
    lived_in(p)
    for day in (2, 4):  # today, and two days on (the beliefs as they will stand then)
        got = p.visit_values(day, decision=decision, visits=visits)
        want = direct_visit_values(p, day, decision, visits)
        assert list(got) == list(want) == list(p.contexts_)
        np.testing.assert_allclose(list(got.values()), list(want.values()), rtol=1e-9, atol=1e-12)


def test_visit_values_are_information_over_one_view_by_default() -> None:
    p = bound()
    lived_in(p)
    assert p.visit_values(2) == p.visit_values(2, decision=False, visits=1)
    assert p.best_visit(2) == p.best_visit(2, decision=False, visits=1)
    values = p.visit_values(2)
    assert all(v >= 0 for v in values.values())
    assert p.best_visit(2) == max(p.contexts_, key=lambda c: values[c])


@pytest.mark.parametrize("decision", [False, True])
def test_the_best_visit_is_the_most_valued(decision: bool) -> None:
    p = bound()
    lived_in(p)
    for visits in (1, 2, 5):
        values = p.visit_values(2, decision=decision, visits=visits)
        top = max(values.values())
        assert top > 0
        assert p.best_visit(2, decision=decision, visits=visits) == next(
            c for c in p.contexts_ if values[c] == top
        )
    with pytest.raises(Exception, match="'visits' parameter of ProbabilisticReasoner.best_visit"):
        p.best_visit(2, visits=0)


def test_visits_nearly_certain_of_an_item_are_still_worth_a_finite_amount() -> None:
    p = bound()
    for _ in range(400):  # the milk is seen and seen: P(gone) underflows to 0
        look(p, "kitchen", 1, "milk", "apple", "cereal")
    for _ in range(400):  # the honey is nowhere: P(present) underflows to 0
        look(p, "kitchen", 1, "milk", "apple", "cereal")
        look(p, "home_office", 1, "book", "mouse", "keyboard")
        look(p, "dining_area", 1)
    gone = p.missing_probabilities()
    assert gone["milk"] == 0.0 and gone["honey"] == 1.0
    for decision in (False, True):
        values = p.visit_values(1, decision=decision, visits=2)
        assert all(math.isfinite(v) and v >= 0 for v in values.values())
        want = direct_visit_values(p, 1, decision, 2)
        np.testing.assert_allclose(
            list(values.values()), list(want.values()), rtol=1e-9, atol=1e-12
        )


def test_a_later_days_beliefs_are_the_nights_transitions_of_todays() -> None:
    params = BeliefParams(learn_run_out=False, learn_moves=False)
    p = bound(params)
    lived_in(p)
    today = p.log_belief_
    log_home = np.log(p.home_)
    for later in (3, 5):
        np.testing.assert_allclose(
            p.beliefs_on(later), day_transition(today, later - 2, params, log_home), rtol=1e-12
        )
    np.testing.assert_array_equal(p.beliefs_on(2), today)  # no night between
    np.testing.assert_array_equal(p.beliefs_on(1), today)  # nor back in time
    np.testing.assert_array_equal(p.log_belief_, today)  # and nothing changed


def test_beliefs_before_the_first_day_are_the_prior() -> None:
    p = bound()
    prior = p.log_belief_
    np.testing.assert_array_equal(p.beliefs_on(0), prior)
    np.testing.assert_array_equal(p.beliefs_on(9), prior)  # no day has started yet
    p.end_day(0)  # day 0 is a day
    assert p.day_ == 0
    with pytest.raises(Exception, match="'day' parameter of ProbabilisticReasoner.end_day"):
        p.end_day(-1)
    with pytest.raises(Exception, match="'day' parameter of ProbabilisticReasoner.beliefs_on"):
        p.beliefs_on(-1)
    with pytest.raises(Exception, match="'visits' parameter of ProbabilisticReasoner.visit_v"):
        p.visit_values(0, visits=0)
    assert set(p.visit_values(0)) == set(p.contexts_)


def test_zero_days_change_no_belief_bit_for_bit() -> None:
    p = bound()
    b = np.log(np.random.default_rng(1).dirichlet(np.ones(1 + len(p.contexts_)), len(p.labels_)))
    np.testing.assert_array_equal(day_transition(b, 0, p.params, np.log(p.home_)), b)
    np.testing.assert_array_equal(day_transition(b, -3, p.params, np.log(p.home_)), b)


def test_moved_items_go_where_the_destination_says_whatever_its_scale() -> None:
    p = bound()
    lived_in(p)
    b, log_home = p.log_belief_, np.log(p.home_)
    dest = np.array([0.2, 0.5, 0.3])
    moving = replace(p.params, move=0.4)
    np.testing.assert_allclose(
        day_transition(b, 2, moving, log_home, np.log(dest)),
        day_transition(b, 2, moving, log_home, np.log(10.0 * dest)),
        rtol=1e-12,
    )
    assert not np.allclose(
        day_transition(b, 2, moving, log_home, np.log(dest)), day_transition(b, 2, moving, log_home)
    )


def reported(p: ProbabilisticReasoner, gone: dict[str, float], day: int = 1) -> tuple[str, ...]:
    """The report of ``p`` whose beliefs are set to P(gone) = ``gone`` (else 1e-3), each
    present item where it is expected."""
    b = np.exp(p.log_belief_)
    g = np.array([gone.get(x, 1e-3) for x in p.labels_])
    where = b[:, 1:] / b[:, 1:].sum(axis=1, keepdims=True)
    with np.errstate(divide="ignore"):
        p.log_belief_ = np.log(np.column_stack([g, (1 - g)[:, None] * where]))
    return p.report(ShortTermMemory(), day).missing


def test_the_threshold_reports_an_item_at_the_threshold() -> None:
    assert reported(bound(), {"milk": 0.5, "apple": np.nextafter(0.5, 0.0)}) == ("milk",)


def test_the_expected_f1_rule_reports_the_set_of_highest_expected_f1() -> None:
    gone = {"milk": 0.45, "apple": 0.4, "cereal": 0.35, "honey": 0.3, "book": 0.3}
    p = bound(BeliefParams(decision="expected-f1"))
    labels = [x for x in p.labels_ if p.tracked_[p.labels_.index(x)]]
    want = best_f1_set([gone.get(x, 1e-3) for x in labels])
    assert not any(v >= 0.5 for v in gone.values()) and want.any()  # not the threshold's
    assert set(reported(p, gone)) == {x for x, w in zip(labels, want, strict=True) if w}


def test_the_f1_rules_aim_the_patrol_at_half_the_expected_f1_so_far() -> None:
    for rule in ("expected-f1", "pooled-f1"):
        p = bound(BeliefParams(decision=rule))
        assert p.decision_threshold() == 0.5  # no report yet: the threshold
        reported(p, {"milk": 0.9, "apple": 0.6})
        tp, total = p._f1_record
        assert total > 0 and p.decision_threshold() == pytest.approx(tp / total)
        # a report when nothing is likely gone: a poor record's cut, bounded at 0.01
        q = bound(BeliefParams(decision=rule))
        reported(q, {}, day=1)
        assert q.decision_threshold() == 0.01


def test_the_move_rate_is_the_expected_moves_over_the_item_days_present() -> None:
    """The online EM of ``learn_move_rate``, night by night: with P an item's P(present) at
    the end of a day, b its predicted P(in c) the next morning and b' the posterior that
    evening, the night's expected moves are (1 − run_out) move P Σ_c dest_c b'_c / b_c,
    over the (1 − run_out) P item-days, pooled with ``move_pooling`` item-days of ``move``.
    Only tracked items count (the rice, held by storage alone, is not)."""
    params = BeliefParams(
        learn_move_rate=True,
        learn_run_out=False,
        learn_rates=False,
        learn_moves=False,
        move_pooling=6.0,
    )
    p = with_pantry(params)
    tracked, log_home = p.tracked_, np.log(p.home_)
    dest = np.full(len(p.contexts_), 1.0 / len(p.contexts_))
    keep = 1.0 - params.run_out
    moves, days_present, rate = 0.0, 0.0, params.move
    look(p, "kitchen", 1, "milk", "apple", "cereal", "honey")
    look(p, "home_office", 1, "book", "mouse", "keyboard")
    evening = p.log_belief_
    for day, views in (
        (2, [("kitchen", ("apple", "book")), ("home_office", ("mouse",))]),
        (3, [("dining_area", ("book", "milk")), ("kitchen", ("apple",))]),
    ):
        morning = np.exp(day_transition(evening, 1, replace(params, move=rate), log_home))
        for ctx, seen in views:
            look(p, ctx, day, *seen)
        posterior = np.exp(p.log_belief_[:, 1:])
        present = np.exp(evening[:, 1:]).sum(axis=1)
        moved = rate * keep * present * ((posterior / morning[:, 1:]) @ dest)
        moves += moved[tracked].sum()
        days_present += (keep * present)[tracked].sum()
        rate = (moves + 6.0 * params.move) / (days_present + 6.0)
        evening = p.log_belief_
        p.end_day(day + 1)  # the night after: the day's views count its moves
        assert p._dynamics.move == pytest.approx(rate, rel=1e-9)
    assert rate > params.move  # the book and the milk turned up elsewhere


def test_an_item_surely_gone_is_anywhere_if_present() -> None:
    p = bound()
    b = p.log_belief_
    b[0] = [0.0] + [-np.inf] * len(p.contexts_)
    p.log_belief_ = b
    np.testing.assert_allclose(p.location_probabilities()[0], 1.0 / len(p.contexts_))
    assert p.missing_probabilities()[p.labels_[0]] == 1.0


@pytest.mark.parametrize("visits", [1, 3])
def test_values_within_rounding_of_the_best_are_ties_and_no_others(
    visits: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Rounding of the values is bounded by a few ulp per term (the report's comment): two
    values 5e-13 apart over seven items are tied, and the first is chosen; 1e-9 apart they
    are not."""
    p = bound()
    assert int(p.tracked_.sum()) == 7 and len(p.contexts_) == 3
    for gap, choice in ((5e-13, "home_office"), (1e-9, "kitchen")):
        values = np.array([0.2, 0.2 + gap, 0.1])
        monkeypatch.setattr(p, "_visit_values_all", lambda *args, v=values: v)
        assert p.best_visit(1, decision=True, visits=visits) == choice


def with_pantry(params: BeliefParams) -> ProbabilisticReasoner:
    """:func:`bound` with a pantry that alone holds the rice (an item not tracked)."""
    r = GroceryReminder(reasoner=ProbabilisticReasoner(params), storage=("pantry",))
    for v in range(5):
        for ctx, items in HOUSE.items():
            r.teach(
                ctx, [Detection(i) for k, i in enumerate(items) if k != v % 4], allow_empty=True
            )
        r.teach("pantry", [Detection("rice")])
    r.learn_contexts()
    assert isinstance(r.reasoner, ProbabilisticReasoner)
    assert not r.reasoner.tracked_[r.reasoner.labels_.index("rice")]
    return r.reasoner


def test_the_run_out_rate_is_the_expected_run_outs_over_the_item_days_present() -> None:
    """The online EM of ``learn_run_out``, night by night: the run-outs since the shopping
    are the growth of Σ P(gone) from ``prior_missing`` plus ``restock`` × the item-days
    gone; over the item-days present, pooled with ``run_out_pooling`` item-days of
    ``run_out``. The item-days are counted at each night's start; untracked items (the
    rice) do not count."""
    params = BeliefParams(learn_rates=False, learn_moves=False, run_out_pooling=6.0)
    p = with_pantry(params)
    tracked, p0 = p.tracked_, params.prior_missing
    days_present = days_gone = 0.0
    look(p, "kitchen", 1, "apple", "cereal", "honey")  # no milk
    look(p, "home_office", 1, "book", "mouse", "keyboard")
    for day, views in ((2, [("kitchen", ("apple",)), ("dining_area", ())]), (3, [])):
        evening = np.exp(p.log_belief_)
        days_present += evening[tracked, 1:].sum()
        days_gone += evening[tracked, 0].sum()
        p.end_day(day)  # the night before ``day``
        gone = np.exp(p.log_belief_[tracked, 0])
        events = max((gone - p0).sum() + params.restock * days_gone, 0.0)
        rate = (events + 6.0 * params.run_out) / (days_present + 6.0)
        assert p._dynamics.run_out == pytest.approx(rate, rel=1e-9)
        for ctx, seen in views:
            look(p, ctx, day, *seen)


def test_learnt_rates_stay_below_one_whatever_the_evidence() -> None:
    """Without pooling, a day that empties the house estimates a run-out rate above 1, and
    a day on which everything turns up elsewhere a move rate of about 1: both are capped at
    0.999, and the beliefs stay probabilities."""
    p = bound(BeliefParams(run_out_pooling=0.0, learn_rates=False))
    for _ in range(60):
        for ctx in p.contexts_:
            look(p, ctx, 1)
    p.end_day(2)
    assert p._dynamics.run_out == 0.999
    p.end_day(3)
    assert np.isfinite(p.log_belief_).all()
    # every item moves, surely, to the dining area: an estimate of about 1, capped
    q = bound(
        BeliefParams(
            learn_move_rate=True, move_pooling=0.0, learn_rates=False, move=0.5, location_floor=1e-6
        )
    )
    look(q, "kitchen", 1, "milk", "apple", "cereal", "honey")
    look(q, "home_office", 1, "book", "mouse", "keyboard")
    q.end_day(2)
    for _ in range(30):
        look(q, "dining_area", 2, *q.labels_)
        look(q, "home_office", 2)
        look(q, "kitchen", 2)
    q.end_day(3)
    assert q._dynamics.move == 0.999
    q.end_day(4)
    assert np.isfinite(q.log_belief_).all()
    np.testing.assert_allclose(np.exp(q.log_belief_).sum(axis=1), 1.0)


def test_a_report_ranks_probabilities_equal_to_twelve_decimals_by_name() -> None:
    p = bound()
    order = reported(p, {"milk": 0.6 + 1e-13, "apple": 0.6, "honey": 0.7}, day=0)
    assert order == ("honey", "apple", "milk")
    q = bound()
    assert reported(q, {"milk": 0.6 + 1e-11, "apple": 0.6}) == ("milk", "apple")
    with pytest.raises(Exception, match="'day' parameter of ProbabilisticReasoner.report"):
        q.report(ShortTermMemory(), -1)


@pytest.mark.parametrize("homes", ["shared", "own"])
def test_visit_values_follow_a_detection_rate_set_by_hand_anywhere(homes: str) -> None:
    """One rate changed by hand in a context where the item does not live: with every other
    rate the same (``shared``), or with the items' own rates where they live (``own``)."""
    p = bound()
    lived_in(p)
    rates = np.full_like(p.p_detect_, 0.8) if homes == "shared" else p.p_detect_.copy()
    book = p.labels_.index("book")
    rates[book, p.contexts_.index("dining_area")] = 0.3  # the book does not live there
    p.p_detect_ = rates
    for decision in (False, True):
        got = p.visit_values(2, decision=decision, visits=2)
        want = direct_visit_values(p, 2, decision, 2)
        np.testing.assert_allclose(list(got.values()), list(want.values()), rtol=1e-9, atol=1e-12)
