"""One contract every incremental learner of ctxmem honours (the river ``checks`` habit).

SUSTAIN and the nearest-class-mean classifier both learn trial by trial with
``learn_one(x, y)`` and answer ``predict_one`` / ``predict_proba_one``; this suite
runs each through the same checks on the same random streams.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from ctxmem.exceptions import NotFittedError, ShapeError, ValidationError
from ctxmem.perception.ncm import NearestClassMean
from ctxmem.sustain import Sustain, SustainParams

# Random streams repeat trials; the NCM's near-duplicate warning is tested in its own suite.
pytestmark = pytest.mark.filterwarnings("ignore::ctxmem.exceptions.NearDuplicateViewsWarning")

D = 4
LABELS = ("kitchen", "office", "dining")

LEARNERS: dict[str, Callable[[], Any]] = {
    "sustain": lambda: Sustain.continuous(D, SustainParams(), seed=0),
    "ncm-euclidean": lambda: NearestClassMean(metric="euclidean", rejection="none"),
    "ncm-cosine-open-set": lambda: NearestClassMean(metric="cosine", rejection="distance"),
}


def streams() -> st.SearchStrategy[list[tuple[np.ndarray, str]]]:
    """Trials: a feature vector near its label's prototype, and the label."""
    prototypes = np.eye(3, D) + 0.1

    @st.composite
    def trial(draw: st.DrawFn) -> tuple[np.ndarray, str]:
        k = draw(st.integers(0, 2))
        noise = np.array([draw(st.floats(-0.3, 0.3)) for _ in range(D)])
        return np.clip(prototypes[k] + noise, 0.0, None), LABELS[k]

    return st.lists(trial(), min_size=2, max_size=12)


def state_of(m: Any) -> str:
    def plain(v: Any) -> Any:
        if isinstance(v, np.ndarray):
            return v.tolist()
        if isinstance(v, dict):
            return {k: plain(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [plain(x) for x in v]
        return v

    return json.dumps(plain(m.get_state()), sort_keys=True, default=str)


each_learner = pytest.mark.parametrize("name", sorted(LEARNERS))


@each_learner
def test_predicting_before_learning_raises(name: str) -> None:
    m = LEARNERS[name]()
    with pytest.raises(NotFittedError):
        m.predict_one(np.zeros(D))
    with pytest.raises(NotFittedError):
        m.predict_proba_one(np.zeros(D))


@each_learner
@given(trials=streams())
def test_probabilities_and_prediction_agree(name: str, trials: Any) -> None:
    m = LEARNERS[name]()
    for x, y in trials:
        m.learn_one(x, y)
    for x, _ in trials:
        proba = m.predict_proba_one(x)
        values = np.array(list(proba.values()))
        assert ((values >= 0) & (values <= 1)).all()
        assert values.sum() <= 1.0 + 1e-9
        assert set(proba) <= {*LABELS, "unknown"}
        best = max(proba.values())
        assert proba[m.predict_one(x)] == pytest.approx(best)


@each_learner
@given(trials=streams())
def test_bad_input_changes_nothing(name: str, trials: Any) -> None:
    m = LEARNERS[name]()
    for x, y in trials:
        m.learn_one(x, y)
    before = state_of(m)
    for bad in (np.zeros(D + 1), np.full(D, np.inf), np.zeros((2, D))):
        with pytest.raises((ShapeError, ValidationError)):
            m.learn_one(bad, "kitchen")
        with pytest.raises((ShapeError, ValidationError)):
            m.predict_one(bad)
    assert state_of(m) == before


@each_learner
@given(trials=streams())
def test_state_round_trip_and_determinism(name: str, trials: Any) -> None:
    a, b = LEARNERS[name](), LEARNERS[name]()
    for x, y in trials:
        a.learn_one(x, y)
        b.learn_one(x, y)
    assert state_of(a) == state_of(b)  # same trials, same order: same model
    c = type(a).from_state(a.get_state())
    for x, _ in trials:
        assert c.predict_proba_one(x) == pytest.approx(a.predict_proba_one(x))
        assert c.predict_one(x) == a.predict_one(x)
