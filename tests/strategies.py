"""Hypothesis strategies shared by the test suite, as small named recipes.

Append new recipes at the end; keep each one short and documented.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from hypothesis import strategies as st

from ctxmem.sustain import CONTINUOUS, SustainParams

# --------------------------------------------------------------------------- SUSTAIN


@st.composite
def sustain_params(draw: Any, *, tau: float | None = None) -> SustainParams:
    """Valid SUSTAIN parameters over the ranges fits in the literature use."""
    return SustainParams(
        r=draw(st.floats(0.5, 12.0)),
        beta=draw(st.floats(0.5, 8.0)),
        d=draw(st.floats(0.5, 20.0)),
        eta=draw(st.floats(0.01, 1.0)),
        tau=draw(st.floats(0.0, 1.0)) if tau is None else tau,
    )


def nominal_dims(max_dims: int = 4) -> st.SearchStrategy[list[int]]:
    """A ``dims`` declaration of 1 to ``max_dims`` nominal dimensions of 2 to 4 values."""
    return st.lists(st.integers(2, 4), min_size=1, max_size=max_dims)


def mixed_dims(max_dims: int = 4) -> st.SearchStrategy[list[Any]]:
    """A ``dims`` declaration mixing nominal dimensions and ``"continuous"`` ones."""
    return st.lists(
        st.one_of(st.integers(2, 4), st.just(CONTINUOUS)), min_size=1, max_size=max_dims
    )


@st.composite
def stimulus(
    draw: Any, dims: Sequence[Any], *, nan_rate: float = 0.0, high: float = 3.0
) -> np.ndarray:
    """One stimulus for ``dims``: a one-hot code per nominal dimension, a float in
    [0, ``high``] per continuous one; with ``nan_rate`` > 0 some dimensions (never
    all) are unknown (NaN on all their units)."""
    parts: list[np.ndarray] = []
    unknown = [nan_rate > 0 and draw(st.floats(0.0, 1.0)) < nan_rate for _ in range(len(dims))]
    if all(unknown):
        unknown[draw(st.integers(0, len(dims) - 1))] = False
    for spec, gone in zip(dims, unknown, strict=True):
        n = 1 if spec == CONTINUOUS else int(spec)
        if gone:
            parts.append(np.full(n, np.nan))
        elif spec == CONTINUOUS:
            parts.append(np.array([draw(st.floats(0.0, high))]))
        else:
            code = np.zeros(n)
            code[draw(st.integers(0, n - 1))] = 1.0
            parts.append(code)
    return np.concatenate(parts)


@st.composite
def labelled_trials(
    draw: Any,
    dims: Sequence[Any],
    *,
    n_labels: int = 3,
    min_size: int = 1,
    max_size: int = 25,
    nan_rate: float = 0.0,
    high: float = 3.0,
) -> list[tuple[np.ndarray, str]]:
    """A sequence of (stimulus, label) trials, labels drawn from "c0" … "c{n-1}"."""
    n = draw(st.integers(min_size, max_size))
    return [
        (
            draw(stimulus(dims, nan_rate=nan_rate, high=high)),
            f"c{draw(st.integers(0, n_labels - 1))}",
        )
        for _ in range(n)
    ]


# --------------------------------------------------------------------------- the algebra


@st.composite
def missing_models(draw: Any, d: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(centroids (k, d) in [0, 1], lambdas (d,) > 0) for the missing-item algebra."""
    from hypothesis.extra import numpy as hnp

    d = d if d is not None else draw(st.integers(1, 6))
    k = draw(st.integers(1, 5))
    c = draw(hnp.arrays(np.float64, (k, d), elements=st.floats(0.0, 1.0)))
    lam = draw(hnp.arrays(np.float64, (d,), elements=st.floats(0.01, 50.0)))
    return c, lam


@st.composite
def missing_problems(draw: Any, presence: bool = False) -> tuple[np.ndarray, ...]:
    """(window LVs (N, d), centroids, lambdas); presence LVs and 0.1-rounded centroids
    when ``presence``, so that some centroids are exactly 0."""
    from hypothesis.extra import numpy as hnp

    c, lam = draw(missing_models())
    n = draw(st.integers(0, 8))
    elements = st.sampled_from([0.0, 1.0]) if presence else st.floats(0.0, 5.0)
    x = draw(hnp.arrays(np.float64, (n, c.shape[1]), elements=elements))
    if presence:
        c = np.round(c, 1)
    return x, c, lam


# --------------------------------------------------------------------------- patrol views


def patrol_views(
    n_contexts: int, n_items: int, max_days: int = 4, max_views: int = 4
) -> st.SearchStrategy[list[list[tuple[int, tuple[bool, ...]]]]]:
    """Days of patrol views: per day a list of (context index, detected flag per item)."""
    view = st.tuples(
        st.integers(0, n_contexts - 1),
        st.tuples(*[st.booleans() for _ in range(n_items)]),
    )
    return st.lists(st.lists(view, max_size=max_views), min_size=1, max_size=max_days)


# --------------------------------------------------------------------------- item names

#: Words of item names, with letters whose case folds oddly (ß, Σ) and a composed é.
_NAME_WORDS = ["milk", "Orange", "JUICE", "straße", "ΣΟΦΙΑ", "café", "Crème"]


@st.composite
def spelling_variants(draw: Any) -> tuple[str, str]:
    """(a name, the same name spelt differently): other case, extra or other whitespace
    around and between its words, and composed or decomposed accents (NFC vs NFD)."""
    import unicodedata

    words = draw(st.lists(st.sampled_from(_NAME_WORDS), min_size=1, max_size=3))
    space = st.text(alphabet=" \t\n\u00a0\u3000", min_size=1, max_size=3)

    def spell(ws: list[str]) -> str:
        cased = [draw(st.sampled_from([w, w.upper(), w.lower(), w.title()])) for w in ws]
        inner = [draw(space) for _ in ws[1:]]
        joined = cased[0] + "".join(s + w for s, w in zip(inner, cased[1:], strict=True))
        form = draw(st.sampled_from(["NFC", "NFD"]))
        edge = st.text(alphabet=" \t", max_size=2)
        return draw(edge) + unicodedata.normalize(form, joined) + draw(edge)

    return spell(words), spell(words)
