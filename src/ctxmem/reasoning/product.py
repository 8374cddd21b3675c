"""The paper's reasoner: the product rule over the short-term memory's window.

:class:`ProductReasoner` applies :func:`ctxmem.predict.window_missing` to the views of
the window that ends on the report's day: an item some cluster holds is missing when no
view of the window shows it. A storage context counts an item in storage when its view
detects it.

References
----------
Ayub, Nehaniv, Dautenhahn, "Don't Forget to Buy Milk", §II-F and §II-G.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np

from ctxmem._typing import FloatArray
from ctxmem._validation import check_int, must
from ctxmem.exceptions import NotFittedError, ValidationError
from ctxmem.predict import MissingItem, MissingReport, saturate_seen, window_missing

if TYPE_CHECKING:
    from ctxmem.ltcm import LongTermMemory
    from ctxmem.stcm import Observation, ShortTermMemory

__all__ = ["ProductReasoner", "seen_in"]


def seen_in(
    views: Mapping[str, FloatArray], items: Sequence[str], labels: Sequence[str]
) -> dict[str, str]:
    """Items of ``items`` detected in some view: name -> the first context that shows it."""
    index = {name: j for j, name in enumerate(labels)}
    found: dict[str, str] = {}
    for context, lv in views.items():
        for name in items:
            j = index.get(name)
            if j is not None and j < len(lv) and lv[j] > 0:
                found.setdefault(name, context)
    return found


class ProductReasoner:
    """The paper's reasoner: the product rule of :func:`window_missing` over the STCM window.

    It reasons over the clusters of the patrolled contexts: a storage context
    is never patrolled, so an item only storage holds would always look missing.

    Parameters
    ----------
    min_strength : float, default 0.0
        Report only items whose strength exceeds this (0 reproduces the paper).
    """

    name = "product"

    def __init__(self, min_strength: float = 0.0) -> None:
        if not 0.0 <= float(min_strength) < 1.0:
            raise ValidationError(
                must("min_strength", "ProductReasoner", "a number in [0, 1)", min_strength)
            )
        self.min_strength = float(min_strength)
        self._ltcm: LongTermMemory | None = None

    def bind(self, ltcm: LongTermMemory) -> None:
        """Reason over the clusters ``ltcm`` learned."""
        ltcm.check_learned("ProductReasoner.bind")
        self._ltcm = ltcm

    def observe(self, observation: Observation) -> None:
        """Nothing to do: the product rule reads the window at report time."""

    def end_day(self, day: int) -> None:
        """Nothing to do between days."""

    def reset(self) -> None:
        """Nothing is kept between reports."""

    def spares(self, views: Mapping[str, FloatArray], items: Sequence[str]) -> dict[str, str]:
        """The paper's storage check: an item is in storage if a storage view detects it."""
        return seen_in(views, items, self._labels())

    def _labels(self) -> tuple[str, ...]:
        if self._ltcm is None:
            raise NotFittedError("ProductReasoner needs bind(ltcm) after learning first.")
        return self._ltcm.vocabulary.labels

    def report(self, stcm: ShortTermMemory, day: int) -> MissingReport:
        """Apply the product rule to the window that ends on ``day``."""
        check_int(day, "day", "ProductReasoner.report", low=0)
        if self._ltcm is None:
            raise NotFittedError("ProductReasoner.report needs bind(ltcm) after learning first.")
        ltcm = self._ltcm
        centroids, lambdas, contexts = ltcm.patrolled_model()
        d = centroids.shape[1]
        window = stcm.window_of(day)
        if not window:
            # No view since the last processing (the robot was off, or every visit failed):
            # the empty product would flag every item, yet nothing was seen gone.
            return MissingReport(day, self.name, ())
        lvs = stcm.lvs(day, size=d)
        # Seen is seen: a count or confidence below the taught one still zeroes the factor.
        missing, strength = window_missing(saturate_seen(lvs, centroids), centroids, lambdas)
        labels = ltcm.vocabulary.labels
        items = []
        for j in np.flatnonzero(missing & (strength > self.min_strength)):
            expected = sorted({contexts[i] for i in np.flatnonzero(centroids[:, j] > 0)})
            items.append(
                MissingItem(
                    labels[j],
                    float(strength[j]),
                    explanation={
                        "expected_in": expected,
                        "window": [stcm.window_start(day), day],
                        "observations": len(window),
                        "visits_to_expected": sum(o.context in expected for o in window),
                    },
                )
            )
        items.sort(key=lambda i: (-i.strength, i.name))
        return MissingReport(day, self.name, tuple(items))


# -- the probabilistic reasoner --------------------------------------------------------------
