"""The probabilistic reasoner's fast paths agree with the straightforward computation.

``observe``, the day's transition, the end-of-day rate refinement, ``report`` and
``visit_values`` were restructured so that a view costs O(items) logs and exps plus O(items
x contexts) additions, a day O(items x contexts) exps and logs, and valuing every context for
the active patrol O(items x contexts x visits) instead of O(items x contexts^2 x visits). The
reference below is the earlier, direct code (beliefs held as one (n, 1 + C) array of
log-probabilities, every view and day normalised by a log-sum-exp over it), kept verbatim.
Both round differently, by an ulp or so per step: beliefs, rates and the reports' figures
agree to 1e-12, visit values to rounding, and every decision (what a report lists, in which
order, and where the active patrol goes) is the same.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ctxmem.encoding import Detection
from ctxmem.predict import MissingItem, MissingReport
from ctxmem.reasoning import (
    REASONERS,
    BeliefParams,
    ProbabilisticReasoner,
    day_transition,
    observation_log_likelihood,
)
from ctxmem.reasoning.belief import _entropy, _logsumexp, _shrunk, _shrunk_to
from ctxmem.reasoning.patrol import ActivePatrol
from ctxmem.runtime import GroceryReminder
from ctxmem.sim.runner import run_experiment
from ctxmem.stcm import Observation, ShortTermMemory

#: How closely the fast paths' figures follow the reference (relative, and absolute near 0).
RTOL, ATOL = 1e-12, 1e-15


def reference_log_likelihood(
    detected: np.ndarray, visited: int, p_detect: np.ndarray, p_false: np.ndarray
) -> np.ndarray:
    n_ctx = p_detect.shape[1]
    p = np.repeat(p_false[:, None], 1 + n_ctx, axis=1)
    p[:, 1 + visited] = 1.0 - (1.0 - p_detect[:, visited]) * (1.0 - p_false)
    out: np.ndarray = np.where(detected[:, None], np.log(p), np.log1p(-p))
    return out


def reference_day_transition(
    log_belief: np.ndarray,
    days: int,
    params: BeliefParams,
    log_home: np.ndarray,
    log_destination: np.ndarray | None = None,
) -> np.ndarray:
    n_ctx = log_belief.shape[1] - 1
    with np.errstate(divide="ignore"):
        l_ro, l_keep = np.log(params.run_out), np.log1p(-params.run_out)
        l_rs, l_stay_gone = np.log(params.restock), np.log1p(-params.restock)
        l_mv, l_stay = np.log(params.move), np.log1p(-params.move)
    l_dest = np.full(n_ctx, -np.log(n_ctx)) if log_destination is None else log_destination
    b = log_belief
    for _ in range(days):
        g, loc = b[:, :1], b[:, 1:]
        present = _logsumexp(loc, axis=1)[:, None]
        g_new = np.logaddexp(g + l_stay_gone, present + l_ro)
        loc_new = np.logaddexp(
            l_keep + np.logaddexp(loc + l_stay, present + l_mv + l_dest),
            g + l_rs + log_home,
        )
        b = np.concatenate([g_new, loc_new], axis=1)
        b = b - _logsumexp(b, axis=1)[:, None]
    return b


def tie_tolerance(n: int, n_states: int, visits: int) -> float:
    """The rounding within which best_visit takes two values for equal."""
    return 2.0 * 8.0 * (n_states + 20) * (visits + 1) * max(n, 1) * np.finfo(float).eps


class ReferenceReasoner(ProbabilisticReasoner):
    """The reasoner with the direct computations: one joint array, log-sum-exps over it."""

    def _advance(self, day: int) -> None:
        if self.day_ is not None and day > self.day_:
            if self.params.learn_rates and self._day_views:
                self._learn_from_day()
            steps = [1] * (day - self.day_) if self.params.learn_run_out else [day - self.day_]
            for days in steps:
                if self.params.learn_run_out:
                    self._count_exposure()
                self.log_belief_ = reference_day_transition(
                    self.log_belief_, days, self._dynamics, np.log(self.home_), self._log_dest()
                )
                if self.params.learn_run_out:
                    self._learn_run_out()
        if self.day_ is None or day > self.day_:
            self.day_ = day

    def beliefs_on(self, day: int) -> np.ndarray:
        if self.day_ is not None and day > self.day_:
            return reference_day_transition(
                self.log_belief_,
                day - self.day_,
                self._dynamics,
                np.log(self.home_),
                self._log_dest(),
            )
        return self.log_belief_.copy()

    def _learn_from_day(self) -> None:
        here = np.exp(self.log_belief_[:, 1:])
        away = self.home_ < 0.5 * self.home_.max(axis=1)[:, None]
        for c, detected in self._day_views:
            self._online[0, :, c] += here[:, c] * detected
            self._online[1, :, c] += here[:, c]
            if self.params.learn_false_rates:
                self._online_false[0] += (1.0 - here[:, c]) * detected
                self._online_false[1] += 1.0 - here[:, c]
            self._moved_to[c] += float(np.sum((here[:, c] * detected * away[:, c])[self.tracked_]))
        self._day_views = []
        self.p_detect_, self.p_false_, self.p_item_ = self._rates()

    def _rates(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        pr = self.params
        k_det, n_views, there = self._taught
        on_k, on_n = self._online
        k_own = there * k_det + on_k
        n_own = there * n_views + on_n
        p_all = _shrunk(np.sum(k_own), np.sum(n_own), *pr.detection_prior)
        p_item = _shrunk_to(
            np.sum(k_own, axis=1), np.sum(n_own, axis=1), p_all, strength=pr.item_pooling
        )
        p_ctx = np.where(
            there >= 0.5,
            _shrunk_to(k_det + on_k, n_views + on_n, p_item[:, None], strength=pr.context_pooling),
            p_item[:, None],
        )
        other = 1.0 - there
        k_off = np.sum(other * k_det, axis=1) + self._online_false[0]
        n_off = np.sum(other * n_views, axis=1) + self._online_false[1]
        f_all = _shrunk(np.sum(k_off), np.sum(n_off), *pr.false_detection_prior)
        p_false = _shrunk_to(k_off, n_off, f_all, strength=pr.false_pooling)
        if pr.detection_rate is not None:
            p_ctx = np.full_like(p_ctx, pr.detection_rate)
            p_item = np.full_like(p_item, pr.detection_rate)
        if pr.false_detection_rate is not None:
            p_false = np.full_like(p_false, pr.false_detection_rate)
        p_false = np.clip(p_false, 1e-4, 0.5)
        p_ctx = np.clip(p_ctx, np.minimum(p_false[:, None] + 1e-3, 0.999), 0.999)
        p_item = np.clip(p_item, p_false + 1e-3, 0.999)
        return p_ctx, p_false, p_item

    def observe(self, observation: Observation) -> None:
        if observation.context not in self.contexts_:
            return
        n = len(self.labels_)
        lv = observation.lv[:n]
        detected = np.zeros(n, dtype=bool)
        detected[: lv.shape[0]] = lv > 0
        self._advance(observation.day)
        c = self.contexts_.index(observation.context)
        expected_here = (self.home_[:, c] >= 0.5 * self.home_.max(axis=1)) | (
            self.location_probabilities()[:, c] >= 0.2
        )
        if self.params.learn_rates:
            self._day_views.append((c, detected))
        post = self.log_belief_ + reference_log_likelihood(
            detected, c, self.p_detect_, self.p_false_
        )
        self.log_belief_ = post - _logsumexp(post, axis=1)[:, None]
        self._informative = np.where(detected, 0, self._informative + expected_here)
        for j in np.flatnonzero(detected):
            self._last_seen[int(j)] = (observation.day, observation.context)

    def location_probabilities(self) -> np.ndarray:
        loc = self.log_belief_[:, 1:]
        out: np.ndarray = np.exp(loc - _logsumexp(loc, axis=1)[:, None])
        return out

    def visit_values(
        self, day: int, *, decision: bool = False, visits: int = 1
    ) -> dict[str, float]:
        b = np.exp(self.beliefs_on(day))[self.tracked_]
        t = self.params.threshold

        def loss(p: np.ndarray) -> np.ndarray:
            if decision:
                out: np.ndarray = np.minimum((1 - t) * p, t * (1 - p))
                return out
            return _entropy(p)

        before = loss(b[:, 0])
        ks = np.arange(visits + 1)
        binom = np.array([math.comb(visits, int(k)) for k in ks], dtype=np.float64)
        detected = np.ones(len(self.labels_), dtype=bool)
        out: dict[str, float] = {}
        for c, ctx in enumerate(self.contexts_):
            like = np.exp(reference_log_likelihood(detected, c, self.p_detect_, self.p_false_))[
                self.tracked_
            ]
            pk_s = binom * like[..., None] ** ks * (1 - like[..., None]) ** (visits - ks)
            joint = b[..., None] * pk_s
            pk = joint.sum(axis=1)
            g_k = joint[:, 0, :] / np.where(pk > 0, pk, 1.0)
            gain = before - np.sum(pk * loss(g_k), axis=1)
            out[ctx] = float(np.sum(np.maximum(gain, 0.0)))
        return out

    def best_visit(self, day: int, *, decision: bool = False, visits: int = 1) -> str:
        values = self.visit_values(day, decision=decision, visits=visits)
        top = max(values.values())
        n_states = 1 + len(self.contexts_)
        tolerance = tie_tolerance(int(self.tracked_.sum()), n_states, visits)
        return next(c for c in self.contexts_ if values[c] >= top - tolerance)

    def report(self, stcm: ShortTermMemory, day: int) -> MissingReport:
        self._advance(day)
        p_gone = np.exp(self.log_belief_[:, 0])
        loc = self.location_probabilities()
        items = []
        for j in np.flatnonzero(self.tracked_ & (p_gone >= self.params.threshold)):
            seen = self._last_seen.get(int(j))
            items.append(
                MissingItem(
                    self.labels_[j],
                    float(p_gone[j]),
                    probability=float(p_gone[j]),
                    explanation={
                        "last_seen": None if seen is None else {"day": seen[0], "context": seen[1]},
                        "expected_in": [
                            c
                            for c, h in zip(self.contexts_, self.home_[j], strict=True)
                            if h >= 0.5 * self.home_[j].max()
                        ],
                        "believed_in": {
                            "context": self.contexts_[int(np.argmax(loc[j]))],
                            "probability": float(loc[j].max()),
                        },
                        "informative_visits_since": int(self._informative[j]),
                        "p_detect": float(self.p_detect_[j].max()),
                        "p_false": float(self.p_false_[j]),
                    },
                )
            )
        # the one change: probabilities equal to 12 decimals are ranked by name, so that
        # rounding does not order items that are alike
        items.sort(key=lambda i: (-round(i.strength, 12), i.name))
        return MissingReport(day, self.name, tuple(items))


def assert_agree(new: Any, old: Any, where: str = "") -> None:
    """Equal JSON-like structures, but floats only to RTOL (relative) or ATOL."""
    if isinstance(new, float) and isinstance(old, float):
        assert math.isclose(new, old, rel_tol=RTOL, abs_tol=ATOL), (where, new, old)
    elif isinstance(new, dict) and isinstance(old, dict):
        assert list(new) == list(old), where
        for key in new:
            assert_agree(new[key], old[key], f"{where}/{key}")
    elif isinstance(new, list | tuple) and isinstance(old, list | tuple):
        assert type(new) is type(old) and len(new) == len(old), (where, new, old)
        for i, (a, b) in enumerate(zip(new, old, strict=True)):
            assert_agree(a, b, f"{where}[{i}]")
    else:
        assert new == old, (where, new, old)


def assert_beliefs_agree(new: ProbabilisticReasoner, old: ProbabilisticReasoner) -> None:
    # in logs: an absolute difference there is a relative one of the probabilities
    np.testing.assert_allclose(new.log_belief_, old.log_belief_, rtol=RTOL, atol=RTOL)
    assert np.array_equal(new._informative, old._informative)


def household(
    seed: int, n_contexts: int, per_context: int, vocabulary: int, reasoner: Any
) -> tuple[GroceryReminder, list[list[str]]]:
    rng = np.random.default_rng(seed)
    names = [f"item{i}" for i in range(vocabulary)]
    holds = [
        [names[j] for j in rng.choice(vocabulary, min(per_context, vocabulary), replace=False)]
        for _ in range(n_contexts)
    ]
    r = GroceryReminder(reasoner=reasoner, storage=(), epochs=2)
    for c, items in enumerate(holds):
        for _ in range(2):
            r.teach(
                f"place{c}", [Detection(i) for i in items if rng.random() < 0.9], allow_empty=True
            )
    if not any(len(r.ltcm.examples(f"place{c}")[0]) for c in range(len(holds))):
        r.teach("place0", [Detection(holds[0][0])])  # learning needs an object somewhere
    r.learn_contexts()
    return r, holds


def compare_patrol(
    seed: int, n_contexts: int, per_context: int, vocabulary: int, learn_false_rates: bool = False
) -> None:
    params = BeliefParams(learn_false_rates=learn_false_rates)
    new, holds = household(seed, n_contexts, per_context, vocabulary, ProbabilisticReasoner(params))
    old, _ = household(seed, n_contexts, per_context, vocabulary, ReferenceReasoner(params))
    assert isinstance(new.reasoner, ProbabilisticReasoner)
    assert isinstance(old.reasoner, ReferenceReasoner)
    rng = np.random.default_rng(seed + 1)
    contexts = new.patrolled_contexts
    for day in range(1, 7):
        for _ in range(3):
            c = int(rng.integers(len(contexts)))
            # now and then an item is gone, or turns up elsewhere
            seen = [i for i in holds[c] if rng.random() < 0.7]
            seen += [i for i in holds[(c + 1) % len(holds)] if rng.random() < 0.05]
            for r in (new, old):
                r.observe([Detection(i) for i in seen], contexts[c], day)
            assert_beliefs_agree(new.reasoner, old.reasoner)
            for decision in (False, True):
                for visits in (1, 3):
                    a = new.reasoner.visit_values(day, decision=decision, visits=visits)
                    b = old.reasoner.visit_values(day, decision=decision, visits=visits)
                    assert list(a) == list(b)
                    np.testing.assert_allclose(
                        list(a.values()), list(b.values()), rtol=1e-9, atol=1e-12
                    )
                    assert new.reasoner.best_visit(
                        day, decision=decision, visits=visits
                    ) == old.reasoner.best_visit(day, decision=decision, visits=visits)
        ra, rb = new.end_day(day), old.end_day(day)
        assert (ra is None) == (rb is None)
        if ra is not None and rb is not None:
            assert_agree(ra.to_dict(), rb.to_dict())
        assert_beliefs_agree(new.reasoner, old.reasoner)
        np.testing.assert_allclose(new.reasoner.p_detect_, old.reasoner.p_detect_, rtol=RTOL)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 2**16),
    n_contexts=st.integers(1, 6),
    per_context=st.integers(1, 8),
    vocabulary=st.integers(1, 20),
    learn_false_rates=st.booleans(),
)
def test_beliefs_reports_and_visit_values_agree_with_the_direct_computation(
    seed: int, n_contexts: int, per_context: int, vocabulary: int, learn_false_rates: bool
) -> None:
    compare_patrol(seed, n_contexts, per_context, vocabulary, learn_false_rates)


@pytest.mark.parametrize("learn_false_rates", [False, True])
def test_a_larger_household_agrees_with_the_direct_computation(learn_false_rates: bool) -> None:
    compare_patrol(7, 25, 12, 120, learn_false_rates)


@settings(max_examples=50, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(1, 30),
    n_ctx=st.integers(1, 8),
    data=st.data(),
)
def test_log_likelihood_equals_the_direct_computation(
    seed: int, n: int, n_ctx: int, data: st.DataObject
) -> None:
    rng = np.random.default_rng(seed)
    p_false = rng.uniform(1e-4, 0.5, n)
    p_detect = rng.uniform(0.5, 0.999, (n, n_ctx))
    detected = rng.random(n) < 0.5
    c = data.draw(st.integers(0, n_ctx - 1))
    assert np.array_equal(
        observation_log_likelihood(detected, c, p_detect, p_false),
        reference_log_likelihood(detected, c, p_detect, p_false),
    )


rates = st.sampled_from([0.0, 1e-300, 0.02, 0.1, 0.5, 0.9])


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(1, 12),
    n_ctx=st.integers(1, 6),
    days=st.integers(0, 4),
    run_out=rates,
    restock=rates,
    move=rates,
    spread=st.sampled_from([1.0, 30.0, 800.0, 3000.0]),
)
def test_day_transition_agrees_with_the_log_space_formula(
    seed: int,
    n: int,
    n_ctx: int,
    days: int,
    run_out: float,
    restock: float,
    move: float,
    spread: float,
) -> None:
    # spread 800 or 3000: probabilities far below the smallest double, where a day's mix in
    # probabilities would lose them and the rows are mixed in logs instead
    rng = np.random.default_rng(seed)
    params = BeliefParams(run_out=run_out, restock=restock, move=move)
    b = -spread * rng.random((n, 1 + n_ctx))
    b -= _logsumexp(b, axis=1)[:, None]
    log_home = (
        np.log(rng.dirichlet(np.ones(n_ctx), n)) + np.log(rng.choice([1.0, 0.05], n))[:, None]
    )
    log_dest = np.log(rng.dirichlet(np.ones(n_ctx)))
    for dest in (None, log_dest):
        np.testing.assert_allclose(
            day_transition(b, days, params, log_home, dest),
            reference_day_transition(b, days, params, log_home, dest),
            rtol=RTOL,
            atol=RTOL,
        )


def test_the_beliefs_read_as_they_were_written() -> None:
    r, _ = household(3, 4, 5, 12, "probabilistic")
    p = r.reasoner
    assert isinstance(p, ProbabilisticReasoner)
    rng = np.random.default_rng(0)
    b = -30.0 * rng.random(p.log_belief_.shape)
    b -= _logsumexp(b, axis=1)[:, None]
    p.log_belief_ = b
    np.testing.assert_allclose(p.log_belief_, b, rtol=RTOL, atol=RTOL)
    np.testing.assert_allclose(p.missing_probabilities()[p.labels_[0]], np.exp(b[0, 0]))
    np.testing.assert_allclose(
        p.location_probabilities(), np.exp(b[:, 1:] - _logsumexp(b[:, 1:], axis=1)[:, None])
    )


def test_a_long_day_stays_normalised_and_agrees() -> None:
    new, holds = household(5, 3, 4, 10, "probabilistic")
    old, _ = household(5, 3, 4, 10, ReferenceReasoner())
    rng = np.random.default_rng(2)
    for _ in range(400):  # a robot that patrols all day long
        c = int(rng.integers(3))
        seen = [Detection(i) for i in holds[c] if rng.random() < 0.5]
        for r in (new, old):
            r.observe(seen, new.patrolled_contexts[c], 1)
    assert np.isfinite(new.reasoner.log_belief_).all()
    np.testing.assert_allclose(np.exp(new.reasoner.log_belief_).sum(axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(
        new.reasoner.log_belief_, old.reasoner.log_belief_, rtol=1e-10, atol=1e-10
    )
    assert_agree(new.end_day(2).to_dict(), old.end_day(2).to_dict())  # type: ignore[union-attr]


@pytest.mark.parametrize("experiment", [1, 2, 3])
@pytest.mark.parametrize("patrol", ["active", "random"])
def test_the_papers_experiments_simulate_as_with_the_direct_computation(
    experiment: int, patrol: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    new = run_experiment(experiment, seed=3, reasoner="probabilistic", patrol=patrol)
    monkeypatch.setitem(REASONERS, "probabilistic", ReferenceReasoner)
    old = run_experiment(experiment, seed=3, reasoner="probabilistic", patrol=patrol)
    assert_agree(new.to_dict(), old.to_dict())


def test_the_active_patrol_chooses_as_with_the_direct_computation() -> None:
    new, holds = household(11, 12, 6, 40, "probabilistic")
    old, _ = household(11, 12, 6, 40, ReferenceReasoner())
    rng_new, rng_old = np.random.default_rng(0), np.random.default_rng(0)
    p_new, p_old = ActivePatrol(), ActivePatrol()
    seen_rng = np.random.default_rng(5)
    for day in range(1, 9):
        for left in (3, 2, 1):
            a = p_new.next_context(new, day, left, rng_new)
            b = p_old.next_context(old, day, left, rng_old)
            assert a == b
            c = new.patrolled_contexts.index(a)
            seen = [Detection(i) for i in holds[c] if seen_rng.random() < 0.75]
            new.observe(seen, a, day)
            old.observe(seen, b, day)
        new.end_day(day)
        old.end_day(day)


def test_tied_contexts_go_to_the_first() -> None:
    # two contexts taught alike are worth the same visit: rounding alone would pick one
    r = GroceryReminder(reasoner="probabilistic", storage=())
    ref = GroceryReminder(reasoner=ReferenceReasoner(), storage=())
    for reminder in (r, ref):
        for _ in range(3):
            for ctx in ("pantry_shelf", "fridge", "hall"):
                items = ["jam", "tea"] if ctx != "hall" else ["keys"]
                reminder.teach(ctx, [Detection(i) for i in items], allow_empty=True)
        reminder.learn_contexts()
    assert isinstance(r.reasoner, ProbabilisticReasoner)
    for visits in (1, 2, 3):
        for decision in (False, True):
            values = r.reasoner.visit_values(1, decision=decision, visits=visits)
            assert math.isclose(values["pantry_shelf"], values["fridge"], rel_tol=1e-9)
            choice = r.reasoner.best_visit(1, decision=decision, visits=visits)
            assert choice == ref.reasoner.best_visit(1, decision=decision, visits=visits)
            if values["pantry_shelf"] >= values["hall"]:
                assert choice == "pantry_shelf"


def test_values_equal_but_for_rounding_choose_the_first_context(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    r, _ = household(1, 4, 3, 8, "probabilistic")
    p = r.reasoner
    assert isinstance(p, ProbabilisticReasoner)
    noise = np.array([0.0, 3e-17, 1e-17, 0.0])  # no visit is worth anything
    monkeypatch.setattr(p, "_visit_values_all", lambda *args: noise)
    assert p.best_visit(1, decision=True, visits=3) == p.contexts_[0]
    worth = np.array([0.0, 3e-17, 0.2, 0.2 + 1e-17])  # two equal, but for rounding
    monkeypatch.setattr(p, "_visit_values_all", lambda *args: worth)
    assert p.best_visit(1, decision=True, visits=3) == p.contexts_[2]


@pytest.mark.parametrize("changed", ["one", "all"])
def test_visit_values_follow_detection_rates_set_by_hand(changed: str) -> None:
    new, _ = household(4, 6, 5, 20, "probabilistic")
    old, _ = household(4, 6, 5, 20, ReferenceReasoner())
    rng = np.random.default_rng(1)
    rates = new.reasoner.p_detect_.copy()  # type: ignore[attr-defined]
    if changed == "one":  # a context the item does not live in
        rates[0, int(np.argmin(new.reasoner.home_[0]))] = 0.5  # type: ignore[attr-defined]
    else:
        rates = rng.uniform(0.3, 0.99, rates.shape)
    for r in (new, old):
        r.reasoner.p_detect_ = rates.copy()  # type: ignore[attr-defined]
    for decision in (False, True):
        a = new.reasoner.visit_values(1, decision=decision, visits=2)  # type: ignore[attr-defined]
        b = old.reasoner.visit_values(1, decision=decision, visits=2)  # type: ignore[attr-defined]
        np.testing.assert_allclose(list(a.values()), list(b.values()), rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("spread", [30.0, 3000.0])
def test_beliefs_far_below_the_smallest_double_agree(spread: float) -> None:
    new, holds = household(6, 4, 5, 15, "probabilistic")
    old, _ = household(6, 4, 5, 15, ReferenceReasoner())
    rng = np.random.default_rng(3)
    b = -spread * rng.random(new.reasoner.log_belief_.shape)  # type: ignore[attr-defined]
    b -= _logsumexp(b, axis=1)[:, None]
    for r in (new, old):
        r.reasoner.log_belief_ = b  # type: ignore[attr-defined]
    for day in (1, 2, 4):
        for c in (0, 2, 3):
            seen = [Detection(i) for i in holds[c] if rng.random() < 0.6]
            for r in (new, old):
                r.observe(seen, new.patrolled_contexts[c], day)
            assert_beliefs_agree(new.reasoner, old.reasoner)  # type: ignore[arg-type]
        ra, rb = new.end_day(day), old.end_day(day)
        assert (ra is None) == (rb is None)
        if ra is not None and rb is not None:
            assert_agree(ra.to_dict(), rb.to_dict())
