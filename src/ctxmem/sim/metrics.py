"""Scores of a report against the truth (``docs/simulator.md``, "Truth and metrics").

For one report, the robot's ``missing`` list (to buy) is compared with the
truly missing items: true positives are predicted and missing, false
positives (false alarms) predicted and not missing, false negatives missing
and not predicted. The headline figures sum the end-of-week reports over the
weeks.

Conventions for empty denominators (so every figure is a finite number and
JSON-safe): precision is 1 when nothing was predicted, recall is 1 when nothing
was missing, and F1 = 2·tp / (2·tp + fp + fn) is 1 when both are empty.

Examples
--------
>>> s = score(["milk", "apple"], ["milk", "banana"])
>>> s.tp, s.fp, s.fn
(('milk',), ('apple',), ('banana',))
>>> t = Totals.of([s])
>>> t.precision, t.recall, t.f1
(0.5, 0.5, 0.5)
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

__all__ = ["Score", "Spread", "Totals", "score", "spread"]


@dataclass(frozen=True, slots=True)
class Score:
    """The comparison of one predicted list with the truth (sorted tuples)."""

    tp: tuple[str, ...]
    fp: tuple[str, ...]
    fn: tuple[str, ...]


def score(predicted: Iterable[str], truth: Iterable[str]) -> Score:
    """Compare a predicted list with the true one, as sets."""
    p, t = set(predicted), set(truth)
    return Score(tp=tuple(sorted(p & t)), fp=tuple(sorted(p - t)), fn=tuple(sorted(t - p)))


def _ratio(num: int, den: int) -> float:
    return num / den if den else 1.0


@dataclass(frozen=True, slots=True)
class Totals:
    """Counts and figures summed over several scores.

    Attributes
    ----------
    tp, fp, fn : int
        Summed counts.
    weeks : int
        How many end-of-week reports were summed.
    precision, recall, f1 : float
        See the module's conventions for empty denominators.
    false_alarms_per_week : float
        ``fp / weeks``.
    """

    tp: int
    fp: int
    fn: int
    weeks: int

    @classmethod
    def of(cls, scores: Sequence[Score]) -> Totals:
        """Sum ``scores`` (one per week)."""
        return cls(
            tp=sum(len(s.tp) for s in scores),
            fp=sum(len(s.fp) for s in scores),
            fn=sum(len(s.fn) for s in scores),
            weeks=len(scores),
        )

    @property
    def precision(self) -> float:
        return _ratio(self.tp, self.tp + self.fp)

    @property
    def recall(self) -> float:
        return _ratio(self.tp, self.tp + self.fn)

    @property
    def f1(self) -> float:
        return _ratio(2 * self.tp, 2 * self.tp + self.fp + self.fn)

    @property
    def false_alarms_per_week(self) -> float:
        return self.fp / self.weeks if self.weeks else 0.0

    def to_dict(self) -> dict[str, float | int]:
        """JSON form: counts and figures."""
        return {
            "tp": self.tp,
            "fp": self.fp,
            "fn": self.fn,
            "weeks": self.weeks,
            "precision": self.precision,
            "recall": self.recall,
            "f1": self.f1,
            "false_alarms_per_week": self.false_alarms_per_week,
        }


@dataclass(frozen=True, slots=True)
class Spread:
    """Mean, sample standard deviation, min and max of a figure over seeds."""

    mean: float
    sd: float
    low: float
    high: float
    n: int

    def to_dict(self) -> dict[str, float | int]:
        return {"mean": self.mean, "sd": self.sd, "min": self.low, "max": self.high, "n": self.n}


def spread(values: Sequence[float]) -> Spread:
    """The :class:`Spread` of ``values`` (sd is 0 for fewer than two values)."""
    n = len(values)
    if n == 0:
        return Spread(math.nan, math.nan, math.nan, math.nan, 0)
    m = math.fsum(values) / n
    sd = math.sqrt(math.fsum((v - m) ** 2 for v in values) / (n - 1)) if n > 1 else 0.0
    return Spread(m, sd, min(values), max(values), n)
