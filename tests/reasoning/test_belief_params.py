"""BeliefParams: every parameter's range, at its edges, and the defaults it documents."""

from __future__ import annotations

from typing import Any

import pytest

from ctxmem.exceptions import ValidationError
from ctxmem.reasoning import DECISIONS, BeliefParams

#: parameter -> (values on the edge of its range that are accepted, values just outside)
RANGES: dict[str, tuple[list[Any], list[Any]]] = {
    # open (0, 1)
    "prior_missing": ([1e-9, 1 - 1e-9], [0.0, 1.0, -0.1]),
    "threshold": ([1e-9, 1 - 1e-9], [0.0, 1.0, 1.5]),
    "spare_prior": ([1e-9, 1 - 1e-9], [0.0, 1.0]),
    # [0, 1)
    "run_out": ([0.0, 1 - 1e-9], [1.0, -1e-9]),
    "restock": ([0.0, 1 - 1e-9], [1.0, -1e-9]),
    "move": ([0.0, 1 - 1e-9], [1.0, -1e-9]),
    "spare_run_out": ([0.0, 1 - 1e-9], [1.0, -1e-9]),
    # (0, 1]
    "location_floor": ([1e-9, 1.0], [0.0, 1.0 + 1e-9]),
    # [0, inf)
    "item_pooling": ([0.0, 1e6], [-1e-9, float("inf")]),
    "context_pooling": ([0.0, 1e6], [-1e-9]),
    "false_pooling": ([0.0, 1e6], [-1e-9]),
    "run_out_pooling": ([0.0, 1e6], [-1e-9]),
    "move_pooling": ([0.0, 1e6], [-1e-9]),
    # (0, inf)
    "false_alarm_cost": ([1e-9, 1e6], [0.0, -1.0, float("nan")]),
    "miss_cost": ([1e-9, 1e6], [0.0, -1.0]),
    # None, or open (0, 1)
    "detection_rate": ([None, 1e-9 + 0.5, 1 - 1e-9], [0.0, 1.0]),
    "false_detection_rate": ([None, 1e-9, 0.5 - 1e-9], [0.0, 1.0]),
    # pairs of positive numbers
    "detection_prior": ([(1e-9, 1e-9), (2.0, 1.0)], [(0.0, 1.0), (1.0, 0.0), (1.0,), [2.0, 1.0]]),
    "false_detection_prior": ([(1e-9, 5.0)], [(1.0, -1.0), (1.0, 2.0, 3.0), 0.5]),
    # bools, not numbers
    "learn_rates": ([True, False], [1, 0, None]),
    "learn_false_rates": ([True, False], [1, "yes"]),
    "learn_run_out": ([True, False], [0]),
    "learn_move_rate": ([True, False], [1]),
    "learn_moves": ([True, False], [0]),
    "decision": (list(DECISIONS), ["f1", "", None]),
}


@pytest.mark.parametrize("name", sorted(RANGES))
def test_each_parameter_is_accepted_inside_its_range_and_refused_outside(name: str) -> None:
    ok, bad = RANGES[name]
    for value in ok:
        assert getattr(BeliefParams(**{name: value}), name) == value
    for value in bad:
        with pytest.raises(ValidationError, match=f"The '{name}' parameter of BeliefParams"):
            BeliefParams(**{name: value})


def test_the_detection_rate_must_exceed_the_false_detection_rate() -> None:
    BeliefParams(detection_rate=0.3, false_detection_rate=0.2)
    for fa in (0.3, 0.4):
        with pytest.raises(ValidationError, match="'detection_rate' .* above false_detection"):
            BeliefParams(detection_rate=0.3, false_detection_rate=fa)


def test_the_documented_defaults() -> None:
    assert BeliefParams() == BeliefParams(
        prior_missing=0.05,
        run_out=0.10,
        restock=0.02,
        move=0.05,
        location_floor=0.05,
        detection_prior=(2.0, 1.0),
        false_detection_prior=(0.5, 10.0),
        threshold=0.5,
        learn_rates=True,
        learn_false_rates=False,
        learn_run_out=True,
        run_out_pooling=60.0,
        learn_move_rate=False,
        move_pooling=60.0,
        learn_moves=True,
        item_pooling=30.0,
        context_pooling=30.0,
        false_pooling=20.0,
        spare_prior=0.9,
        spare_run_out=0.1,
        detection_rate=None,
        false_detection_rate=None,
        decision="threshold",
        false_alarm_cost=1.0,
        miss_cost=1.0,
    )
    assert DECISIONS == ("threshold", "expected-f1", "pooled-f1", "cost")
