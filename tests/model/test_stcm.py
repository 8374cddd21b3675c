from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from ctxmem.exceptions import ShapeError, ValidationError
from ctxmem.stcm import Observation, ShortTermMemory
from strategies import closed_days, view_days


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


def test_a_tumbling_flush_keeps_the_views_of_later_days() -> None:
    m = ShortTermMemory(days=2)
    m.extend([obs(1), obs(2), obs(3, [0.0, 1.0]), obs(4)])
    m.flush(2)
    assert [o.day for o in m] == [3, 4]
    np.testing.assert_array_equal(m.lvs(4), [[0, 1], [1, 0]])


def test_a_sliding_flush_keeps_what_the_next_window_holds() -> None:
    m = ShortTermMemory(days=3, window="sliding")
    m.extend([obs(d) for d in (1, 2, 3, 4, 5)])
    m.flush(4)  # the next window, on day 5, is days 3-5
    assert [o.day for o in m] == [3, 4, 5]
    assert m.window_start(5) == 3 and m.processed_day_ == 4


def test_extend_stores_every_view_in_order_after_those_held() -> None:
    m = ShortTermMemory(days=3)
    m.add(obs(2))
    m.extend([obs(2, [0.0, 1.0]), obs(3), obs(3, [0.5, 0.5])])
    assert [o.day for o in m.observations] == [2, 2, 3, 3]
    assert len(m) == 4 and [o.lv.tolist() for o in m][1] == [0.0, 1.0]
    m.extend([])
    assert len(m) == 4
    with pytest.raises(ValidationError, match="'observations' parameter of ShortTermMemory.extend"):
        m.extend([obs(1)])  # earlier than the last held view
    with pytest.raises(ValidationError, match="Observation objects"):
        m.extend([obs(4), "view"])  # type: ignore[list-item]
    assert len(m) == 4
    fresh = ShortTermMemory()
    fresh.extend(o for o in [obs(0), obs(0)])  # any iterable, day 0 included
    assert [o.day for o in fresh] == [0, 0]


def test_iteration_and_observations_are_snapshots() -> None:
    m = ShortTermMemory()
    m.add(obs(1))
    held = m.observations
    seen = iter(m)
    m.add(obs(2))
    assert len(held) == 1 and len(list(seen)) == 1
    assert repr(m) == "ShortTermMemory(days=2, window='tumbling', held=2)"


def test_windows_of_a_fresh_memory_start_at_the_start_day() -> None:
    m = ShortTermMemory(days=3, start_day=4)
    assert [m.due(d) for d in (5, 6, 7)] == [False, True, True]
    assert m.window_start(6) == 4  # nothing held: the window opens the day after start - 1
    m.add(obs(5))
    assert m.window_start(6) == 4 and [o.day for o in m.window_of(6)] == [5]
    early = ShortTermMemory(days=2, start_day=5)
    early.add(obs(2))  # a view older than the start day still belongs to the first window
    assert early.window_start(6) == 2 and len(early.window_of(6)) == 1
    assert ShortTermMemory(days=2, window="sliding").window_start(1) == 0


def test_day_arguments_are_checked() -> None:
    m = ShortTermMemory()
    for call in (m.due, m.window_start, m.window_of, m.flush):
        # the error names the method called
        with pytest.raises(ValidationError, match=f"'day' parameter of {call.__qualname__}"):
            call(-1)
    with pytest.raises(ValidationError, match="'observation' parameter of ShortTermMemory.add"):
        m.add((np.ones(2), "kitchen", 1))  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="'day' parameter of Observation"):
        Observation(np.ones(2), "kitchen", -1)
    with pytest.raises(ValidationError, match="'start_day' parameter of ShortTermMemory"):
        ShortTermMemory(start_day=-1)
    assert Observation(np.ones(2), "kitchen", np.int64(3)).day == 3


@given(view_days(), closed_days(), st.integers(1, 4))
def test_a_tumbling_window_processes_every_view_once(
    views: list[int], closed: list[int], days: int
) -> None:
    """However days are skipped, the windows processed are disjoint, hold every view up to
    the last processing, and each spans at least ``days`` days."""
    m = ShortTermMemory(days=days, start_day=0)
    processed: list[int] = []
    held = list(views)
    last = -1
    for day in range(13):
        while held and held[0] == day:
            m.add(obs(held.pop(0)))
        if day in closed and m.due(day):
            window = m.window_of(day)
            assert all(last < o.day <= day for o in window)
            assert day - max(last, -1) >= days
            processed += [o.day for o in window]
            m.flush(day)
            last = day
        else:
            assert day not in closed or day - last < days
    assert processed == [d for d in views if d <= last]
    assert [o.day for o in m] == [d for d in views if d > last]


@given(view_days(), st.integers(1, 4), st.integers(0, 12))
def test_a_sliding_window_is_the_last_days(views: list[int], days: int, day: int) -> None:
    m = ShortTermMemory(days=days, window="sliding")
    m.extend([obs(d) for d in views])
    assert m.due(day)
    assert [o.day for o in m.window_of(day)] == [d for d in views if day - days < d <= day]
    m.flush(day)
    assert [o.day for o in m] == [d for d in views if d > day - days + 1]


def test_a_cleared_memory_may_start_again_on_day_zero() -> None:
    m = ShortTermMemory(days=2, start_day=3)
    m.clear(start_day=0)
    assert m.start_day == 0 and closed_on(m, [0, 1, 2, 3]) == [1, 3]
    m.clear()  # the start day is kept
    assert m.start_day == 0 and m.processed_day_ is None


def test_observation_errors_name_the_parameter_and_the_value() -> None:
    with pytest.raises(ValidationError) as bad_lv:
        Observation(np.array([0.5, -1.0]), "kitchen", 1)
    assert str(bad_lv.value) == (
        "The 'lv' parameter of Observation must be non-negative. "
        "Got an array of shape (2,) and dtype float64 instead. (minimum -1)"
    )
    with pytest.raises(ValidationError) as bad_context:
        Observation(np.ones(1), 3, 1)  # type: ignore[arg-type]
    assert str(bad_context.value) == (
        "The 'context' parameter of Observation must be a non-empty string. Got 3 instead."
    )
    with pytest.raises(ValidationError) as bad_day:
        Observation(np.ones(1), "kitchen", 1.5)  # type: ignore[arg-type]
    assert str(bad_day.value) == (
        "The 'day' parameter of Observation must be an integer. Got 1.5 instead."
    )
    with pytest.raises(ShapeError, match="'lv' parameter of Observation must be a 1-D array"):
        Observation(np.ones((1, 2)), "kitchen", 1)
    o = Observation([1, 0], "kitchen", 2)  # type: ignore[arg-type]
    assert o.lv.dtype == np.float64 and o.lv.tolist() == [1.0, 0.0]
    assert "lv" not in repr(o) and repr(o) == "Observation(context='kitchen', day=2)"
