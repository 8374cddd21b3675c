"""Short-term contextual memory (paper §II-D): what the robot saw in the last days.

Observations are kept with the logical day they were made on. The paper's
STCM is a *tumbling* window: once ``days`` days have passed since the last
processing, the reasoner processes what the memory holds and the memory is
emptied. With a day closed every day that is every ``days`` days; when days
are skipped, the window simply spans every day since the last processing, so
no view is dropped unprocessed. A *sliding* window keeps the last ``days``
days at every processing instead and drops only what has grown older.

Examples
--------
>>> import numpy as np
>>> m = ShortTermMemory(days=2)
>>> m.add(Observation(np.array([1.0, 0.0]), "kitchen", day=1))
>>> m.due(1), m.due(2)
(False, True)
>>> m.lvs(2).shape
(1, 2)
>>> m.flush(2)
>>> m.due(3), m.due(5)  # day 4 was skipped: at least two days have passed by day 5
(False, True)
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from ctxmem._typing import FloatArray
from ctxmem._validation import as_float_array, check_in, check_int, must
from ctxmem.encoding import pad_lv
from ctxmem.exceptions import ValidationError

__all__ = ["Observation", "ShortTermMemory", "WindowKind"]

WindowKind = Literal["tumbling", "sliding"]
WINDOW_KINDS: tuple[str, ...] = ("tumbling", "sliding")


@dataclass(frozen=True, slots=True)
class Observation:
    """One encoded view: its LV, the context it was taken in, and the logical day.

    Parameters
    ----------
    lv : array of shape (d,)
        Non-negative conceptual-space LV (see :mod:`ctxmem.encoding`).
    context : str
        Where the robot was.
    day : int
        Logical day index (>= 0).
    """

    lv: FloatArray = field(repr=False)
    context: str
    day: int

    def __post_init__(self) -> None:
        lv = as_float_array(self.lv, "lv", "Observation", ndim=1, nonnegative=True).copy()
        lv.setflags(write=False)
        object.__setattr__(self, "lv", lv)
        if not isinstance(self.context, str) or not self.context:
            raise ValidationError(
                must("context", "Observation", "a non-empty string", self.context)
            )
        object.__setattr__(self, "day", check_int(self.day, "day", "Observation", low=0))


class ShortTermMemory:
    """Observations of the last ``days`` logical days.

    Parameters
    ----------
    days : int, default 2
        Size of the window in days (the paper uses 2).
    window : {"tumbling", "sliding"}, default "tumbling"
        ``tumbling``: processed at the end of a day once ``days`` days have
        passed since the last processing (or since ``start_day - 1``), over
        everything held, and emptied after; ``sliding``: processed at the end of
        every day over the last ``days`` days.
    start_day : int, default 1
        The first logical day; the first tumbling window ends on
        ``start_day + days - 1``.

    Attributes
    ----------
    processed_day_ : int or None
        The last day the memory was processed (:meth:`flush`), ``None`` before
        the first processing and after :meth:`clear`.
    """

    def __init__(self, days: int = 2, window: WindowKind = "tumbling", start_day: int = 1) -> None:
        check_int(days, "days", "ShortTermMemory", low=1)
        check_in(window, "window", "ShortTermMemory", WINDOW_KINDS)
        check_int(start_day, "start_day", "ShortTermMemory", low=0)
        self.days = days
        self.window = window
        self.start_day = start_day
        self.processed_day_: int | None = None
        self._obs: list[Observation] = []

    # -- filling -------------------------------------------------------------------------
    def add(self, observation: Observation) -> None:
        """Store one observation. Days must not go backwards."""
        if not isinstance(observation, Observation):
            raise ValidationError(
                must("observation", "ShortTermMemory.add", "an Observation", observation)
            )
        if self._obs and observation.day < self._obs[-1].day:
            raise ValidationError(
                must(
                    "observation",
                    "ShortTermMemory.add",
                    f"from day {self._obs[-1].day} or later",
                    observation.day,
                )
            )
        self._obs.append(observation)

    # -- windows -------------------------------------------------------------------------
    def _anchor(self) -> int:
        """The day a tumbling window's count starts after (the last processing)."""
        return self.start_day - 1 if self.processed_day_ is None else self.processed_day_

    def due(self, day: int) -> bool:
        """Whether the memory is to be processed at the end of ``day``.

        Sliding: every day. Tumbling: when at least ``days`` days have passed
        since the last processing (for the first window, since ``start_day - 1``).
        """
        check_int(day, "day", "ShortTermMemory.due", low=0)
        if self.window == "sliding":
            return True
        return day - self._anchor() >= self.days

    def window_start(self, day: int) -> int:
        """The first day of the window processed at the end of ``day``.

        Sliding: ``day - days + 1``. Tumbling: the day after the last processing
        (or the first day held, if earlier): the window holds every view since,
        so it is longer than ``days`` days when days were skipped.
        """
        check_int(day, "day", "ShortTermMemory.window_start", low=0)
        if self.window == "sliding":
            return day - self.days + 1
        first_held = self._obs[0].day if self._obs else day
        return min(self._anchor() + 1, first_held)

    def window_of(self, day: int) -> list[Observation]:
        """The observations processed at the end of ``day``, from :meth:`window_start` on."""
        check_int(day, "day", "ShortTermMemory.window_of", low=0)
        first = self.window_start(day)
        return [o for o in self._obs if first <= o.day <= day]

    def lvs(self, day: int, size: int | None = None) -> FloatArray:
        """The window's LVs stacked, shape ``(N, size)``; older, shorter LVs padded with zeros.

        ``size`` defaults to the widest LV held.
        """
        obs = self.window_of(day)
        width = max((o.lv.shape[0] for o in obs), default=0) if size is None else size
        if not obs:
            return np.zeros((0, width))
        return np.stack([pad_lv(o.lv, width) for o in obs])

    def flush(self, day: int) -> None:
        """Forget after processing at the end of ``day``, and remember ``day`` as processed.

        Tumbling: everything up to ``day``; sliding: what falls out of the next window.
        """
        check_int(day, "day", "ShortTermMemory.flush", low=0)
        keep_from = day + 1 if self.window == "tumbling" else day - self.days + 2
        self._obs = [o for o in self._obs if o.day >= keep_from]
        self.processed_day_ = day

    def clear(self, start_day: int | None = None) -> None:
        """Forget everything, processing history included (after shopping).

        Parameters
        ----------
        start_day : int, optional
            The first day of what comes next: the first tumbling window ends on
            ``start_day + days - 1``. Default: keep :attr:`start_day`.
        """
        if start_day is not None:
            self.start_day = check_int(start_day, "start_day", "ShortTermMemory.clear", low=0)
        self._obs.clear()
        self.processed_day_ = None

    def relabel(self, old: str, new: str | None) -> None:
        """The views of context ``old`` now belong to ``new`` (``None``: they are forgotten).

        What a renamed or forgotten context does to the views held.
        """
        owner = "ShortTermMemory.relabel"
        if not isinstance(old, str):
            raise ValidationError(must("old", owner, "a context name", old))
        if new is not None and (not isinstance(new, str) or not new):
            raise ValidationError(must("new", owner, "a context name or None", new))
        if new is None:
            self._obs = [o for o in self._obs if o.context != old]
        else:
            self._obs = [
                Observation(o.lv, new, o.day) if o.context == old else o for o in self._obs
            ]

    def replace_observations(self, observations: Sequence[Observation]) -> None:
        """Hold exactly ``observations`` (in day order); the processing history stays."""
        held, self._obs = self._obs, []
        try:
            self.extend(observations)
        except BaseException:
            self._obs = held
            raise

    # -- reading -------------------------------------------------------------------------
    @property
    def observations(self) -> tuple[Observation, ...]:
        """Every observation held, oldest first."""
        return tuple(self._obs)

    def extend(self, observations: Sequence[Observation]) -> None:
        """Store several observations (all checked before any is stored)."""
        batch = list(observations)
        last = self._obs[-1].day if self._obs else -1
        for o in batch:
            if not isinstance(o, Observation):
                raise ValidationError(
                    must("observations", "ShortTermMemory.extend", "Observation objects", o)
                )
            if o.day < last:
                raise ValidationError(
                    must("observations", "ShortTermMemory.extend", "in day order", o.day)
                )
            last = o.day
        self._obs.extend(batch)

    def __len__(self) -> int:
        return len(self._obs)

    def __iter__(self) -> Iterator[Observation]:
        return iter(tuple(self._obs))

    def __repr__(self) -> str:
        return f"ShortTermMemory(days={self.days}, window={self.window!r}, held={len(self)})"
