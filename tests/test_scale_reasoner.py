"""The probabilistic reasoner's fast paths equal the straightforward computation.

``observe``, ``report`` and ``visit_values`` were restructured so that a view costs
O(items x contexts) and valuing every context for the active patrol O(items x contexts x
visits) instead of O(items x contexts^2 x visits). The reference below is that earlier,
direct code, kept verbatim: beliefs and reports must be equal bit for bit, visit values
equal to rounding and the active patrol's choices the same.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ctxmem.encoding import Detection
from ctxmem.household import GroceryReminder
from ctxmem.patrol import ActivePatrol
from ctxmem.predict import (
    REASONERS,
    MissingItem,
    MissingReport,
    ProbabilisticReasoner,
    _entropy,
    _logsumexp,
    observation_log_likelihood,
)
from ctxmem.sim.runner import run_experiment
from ctxmem.stcm import Observation, ShortTermMemory


def reference_log_likelihood(
    detected: np.ndarray, visited: int, p_detect: np.ndarray, p_false: np.ndarray
) -> np.ndarray:
    n_ctx = p_detect.shape[1]
    p = np.repeat(p_false[:, None], 1 + n_ctx, axis=1)
    p[:, 1 + visited] = 1.0 - (1.0 - p_detect[:, visited]) * (1.0 - p_false)
    out: np.ndarray = np.where(detected[:, None], np.log(p), np.log1p(-p))
    return out


class ReferenceReasoner(ProbabilisticReasoner):
    """The reasoner with the direct computations of observe, report and visit_values."""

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
        contexts = self.contexts_
        return max(contexts, key=lambda c: (values[c], -contexts.index(c)))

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
        items.sort(key=lambda i: (-i.strength, i.name))
        return MissingReport(day, self.name, tuple(items))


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
            r.teach(f"place{c}", [Detection(i) for i in items if rng.random() < 0.9])
    r.learn_contexts()
    return r, holds


def compare_patrol(seed: int, n_contexts: int, per_context: int, vocabulary: int) -> None:
    new, holds = household(seed, n_contexts, per_context, vocabulary, "probabilistic")
    old, _ = household(seed, n_contexts, per_context, vocabulary, ReferenceReasoner())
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
            assert np.array_equal(new.reasoner.log_belief_, old.reasoner.log_belief_)
            assert np.array_equal(new.reasoner._informative, old.reasoner._informative)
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
            assert ra.to_dict() == rb.to_dict()
        assert np.array_equal(new.reasoner.log_belief_, old.reasoner.log_belief_)
        assert np.array_equal(new.reasoner.p_detect_, old.reasoner.p_detect_)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 2**16),
    n_contexts=st.integers(1, 6),
    per_context=st.integers(1, 8),
    vocabulary=st.integers(1, 20),
)
def test_beliefs_reports_and_visit_values_equal_the_direct_computation(
    seed: int, n_contexts: int, per_context: int, vocabulary: int
) -> None:
    compare_patrol(seed, n_contexts, per_context, vocabulary)


def test_a_larger_household_equals_the_direct_computation() -> None:
    compare_patrol(7, 25, 12, 120)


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


@pytest.mark.parametrize("experiment", [1, 2, 3])
@pytest.mark.parametrize("patrol", ["active", "random"])
def test_the_papers_experiments_simulate_as_with_the_direct_computation(
    experiment: int, patrol: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    new = run_experiment(experiment, seed=3, reasoner="probabilistic", patrol=patrol)
    monkeypatch.setitem(REASONERS, "probabilistic", ReferenceReasoner)
    old = run_experiment(experiment, seed=3, reasoner="probabilistic", patrol=patrol)
    assert new.to_dict() == old.to_dict()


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


def test_tied_contexts_are_settled_by_the_direct_sum() -> None:
    # two contexts taught alike are worth the same visit: rounding alone would pick one
    r = GroceryReminder(reasoner="probabilistic", storage=())
    ref = GroceryReminder(reasoner=ReferenceReasoner(), storage=())
    for reminder in (r, ref):
        for _ in range(3):
            for ctx in ("pantry_shelf", "fridge", "hall"):
                items = ["jam", "tea"] if ctx != "hall" else ["keys"]
                reminder.teach(ctx, [Detection(i) for i in items])
        reminder.learn_contexts()
    assert isinstance(r.reasoner, ProbabilisticReasoner)
    for visits in (1, 2, 3):
        for decision in (False, True):
            values = r.reasoner.visit_values(1, decision=decision, visits=visits)
            assert math.isclose(values["pantry_shelf"], values["fridge"], rel_tol=1e-9)
            assert r.reasoner.best_visit(
                1, decision=decision, visits=visits
            ) == ref.reasoner.best_visit(1, decision=decision, visits=visits)
