"""Reasoning: from what the robot saw to what is gone, and where to look next.

Every reasoner follows :class:`ctxmem.predict.Reasoner` and returns a
:class:`~ctxmem.predict.MissingReport`:

* :class:`ProductReasoner` (:mod:`~ctxmem.reasoning.product`): the paper's product rule
  over the short-term memory's window;
* :class:`ProbabilisticReasoner` (:mod:`~ctxmem.reasoning.probabilistic`): P(gone) for
  every item, filtered visit by visit, with its model in :mod:`~ctxmem.reasoning.belief`
  and its decision rules in :mod:`~ctxmem.reasoning.decision`.

:data:`REASONERS` names them (:mod:`~ctxmem.reasoning.registry`); the patrol policies of
:mod:`~ctxmem.reasoning.patrol` choose the next context to visit from the same beliefs.
Nothing here knows the runtime that calls it.
"""

from __future__ import annotations

from ctxmem.reasoning.belief import (
    DECISIONS,
    BeliefParams,
    day_transition,
    observation_log_likelihood,
)
from ctxmem.reasoning.decision import best_f1_set, cost_set, expected_f1, expected_f1_by_size
from ctxmem.reasoning.patrol import (
    PATROL_POLICIES,
    ActivePatrol,
    CyclicPatrol,
    PatrolPolicy,
    RandomPatrol,
    ScheduledPatrol,
    make_patrol,
    register_patrol,
)
from ctxmem.reasoning.probabilistic import ProbabilisticReasoner
from ctxmem.reasoning.product import ProductReasoner
from ctxmem.reasoning.registry import REASONERS, make_reasoner

__all__ = [
    "DECISIONS",
    "PATROL_POLICIES",
    "REASONERS",
    "ActivePatrol",
    "BeliefParams",
    "CyclicPatrol",
    "PatrolPolicy",
    "ProbabilisticReasoner",
    "ProductReasoner",
    "RandomPatrol",
    "ScheduledPatrol",
    "best_f1_set",
    "cost_set",
    "day_transition",
    "expected_f1",
    "expected_f1_by_size",
    "make_patrol",
    "make_reasoner",
    "observation_log_likelihood",
    "register_patrol",
]
