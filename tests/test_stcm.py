from __future__ import annotations

import numpy as np
import pytest

from ctxmem.exceptions import ValidationError
from ctxmem.stcm import Observation, ShortTermMemory


def obs(day: int, lv: list[float] | None = None, context: str = "kitchen") -> Observation:
    return Observation(np.array(lv if lv is not None else [1.0, 0.0]), context, day)


def test_tumbling_window_processes_every_n_days_and_empties() -> None:
    m = ShortTermMemory(days=2)
    assert [d for d in range(1, 7) if m.due(d)] == [2, 4, 6]
    for d in (1, 1, 2):
        m.add(obs(d))
    assert len(m.window_of(2)) == 3
    m.flush(2)
    assert len(m) == 0


def test_sliding_window_keeps_the_last_days() -> None:
    m = ShortTermMemory(days=2, window="sliding")
    for d in (1, 2, 3):
        m.add(obs(d))
    assert all(m.due(d) for d in (1, 2, 3))
    assert [o.day for o in m.window_of(3)] == [2, 3]
    m.flush(3)
    assert [o.day for o in m] == [3]


def test_lvs_pad_older_shorter_lvs() -> None:
    m = ShortTermMemory(days=3)
    m.add(obs(1, [1.0]))
    m.add(obs(2, [0.0, 1.0, 1.0]))
    np.testing.assert_array_equal(m.lvs(3), [[1, 0, 0], [0, 1, 1]])
    assert m.lvs(10).shape == (0, 0)


def test_bad_input_changes_nothing() -> None:
    m = ShortTermMemory()
    m.add(obs(3))
    with pytest.raises(ValidationError, match="day 3 or later"):
        m.add(obs(2))
    with pytest.raises(ValidationError, match="in day order"):
        m.extend([obs(4), obs(3)])
    assert len(m) == 1
    with pytest.raises(ValidationError, match="'days' parameter of ShortTermMemory"):
        ShortTermMemory(days=0)
    with pytest.raises(ValidationError, match="'window'"):
        ShortTermMemory(window="hopping")  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="non-negative"):
        Observation(np.array([-1.0]), "kitchen", 1)
    with pytest.raises(ValidationError, match="NaN"):
        Observation(np.array([np.nan]), "kitchen", 1)
    with pytest.raises(ValidationError, match="'context'"):
        Observation(np.array([1.0]), "", 1)


def test_observation_lv_is_read_only() -> None:
    o = obs(1)
    with pytest.raises(ValueError):
        o.lv[0] = 5.0
