from __future__ import annotations

import numpy as np
import pytest

from ctxmem.exceptions import ValidationError
from ctxmem.stcm import Observation, ShortTermMemory


def obs(day: int, lv: list[float] | None = None, context: str = "kitchen") -> Observation:
    return Observation(np.array(lv if lv is not None else [1.0, 0.0]), context, day)


def closed_on(m: ShortTermMemory, days: list[int]) -> list[int]:
    """The days among ``days`` (closed in order) on which ``m`` was processed."""
    processed = []
    for d in days:
        if m.due(d):
            m.flush(d)
            processed.append(d)
    return processed


def test_tumbling_window_processes_every_n_days_and_empties() -> None:
    assert closed_on(ShortTermMemory(days=2), list(range(1, 7))) == [2, 4, 6]
    assert closed_on(ShortTermMemory(days=3, start_day=5), list(range(5, 12))) == [7, 10]
    m = ShortTermMemory(days=2)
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
    assert m.lvs(3, size=4).shape == (2, 4)
    assert ShortTermMemory(days=3).lvs(10).shape == (0, 0)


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


def test_tumbling_window_reports_when_days_are_skipped() -> None:
    # end of day only every other day: each processing spans the days since the last one
    m = ShortTermMemory(days=2)
    for d in (1, 3, 5, 7):
        m.add(obs(d))
    assert m.due(1) is False and m.due(3) is True
    assert [o.day for o in m.window_of(3)] == [1, 3]  # day 1 is not dropped unprocessed
    assert m.window_start(3) == 1
    m.flush(3)
    assert m.processed_day_ == 3 and m.due(4) is False and m.due(5) is True
    assert [o.day for o in m.window_of(5)] == [5]
    assert closed_on(ShortTermMemory(days=2), [1, 3, 5, 7]) == [3, 5, 7]


def test_gaps_longer_than_the_window_still_report() -> None:
    assert closed_on(ShortTermMemory(days=2), [1, 10, 11, 12, 30]) == [10, 12, 30]
    m = ShortTermMemory(days=3)
    m.add(obs(1))
    m.add(obs(9))
    assert m.due(9) and [o.day for o in m.window_of(9)] == [1, 9]
    m.flush(9)
    assert len(m) == 0 and m.window_start(20) == 10


def test_clear_forgets_the_processing_history_and_can_restart_the_count() -> None:
    m = ShortTermMemory(days=2)
    m.add(obs(5))
    m.flush(6)
    m.clear(start_day=1)
    assert m.processed_day_ is None and m.start_day == 1
    assert closed_on(m, [1, 2, 3, 4]) == [2, 4]
    with pytest.raises(ValidationError, match="'start_day'"):
        m.clear(start_day=-1)
    assert m.start_day == 1
