"""The missing-grocery list (paper §II-G): what to buy, what to fetch from storage.

After every processing of the short-term memory the list becomes the
reasoner's latest report: items to buy, and apart from them the items that
are gone from the patrolled contexts but have a spare in storage. The user can
hand over their own list; :meth:`GroceryList.compare` answers what the robot
believes missing that the user's list lacks. After shopping, :meth:`reset`.

Examples
--------
>>> from ctxmem.predict import MissingItem, MissingReport
>>> g = GroceryList()
>>> g.update(MissingReport(2, "product", (MissingItem("milk", 0.4),
...                                       MissingItem("cereal", 0.3, in_storage=True))))
>>> g.missing, g.in_storage
(('milk',), ('cereal',))
>>> g.compare(["bread"])
('milk',)
"""

from __future__ import annotations

import warnings
from collections.abc import Iterable
from typing import Any

from ctxmem._render import html_table, text, text_table
from ctxmem._validation import must
from ctxmem.encoding import normalize_name
from ctxmem.exceptions import ValidationError
from ctxmem.predict import MissingItem, MissingReport

__all__ = ["GroceryList", "ListComparison"]


class ListComparison(tuple[str, ...]):
    """What :meth:`GroceryList.compare` answers: the items the user's list lacks.

    A tuple of those names (the robot's spelling, in its list's order), which also
    keeps both lists: printed, or shown in a notebook, it is a table of every item on
    either list and what to do about it.

    >>> c = ListComparison(("milk",), robot=("milk", "eggs"), user=("eggs", "bread"))
    >>> c
    ('milk',)
    >>> print(c)
    item  | robot's list | your list | to do
    ------+--------------+-----------+--------------------
    milk  | yes          | no        | add it to your list
    eggs  | yes          | yes       | —
    bread | no           | yes       | —
    """

    robot: tuple[str, ...]
    user: tuple[str, ...]

    def __new__(
        cls, lacking: Iterable[str], *, robot: Iterable[str], user: Iterable[str]
    ) -> ListComparison:
        self = super().__new__(cls, lacking)
        self.robot, self.user = tuple(robot), tuple(user)
        return self

    def __getnewargs_ex__(self) -> tuple[tuple[Any, ...], dict[str, Any]]:
        """What pickling and copying rebuild it from (its names and both lists)."""
        return (tuple(self),), {"robot": self.robot, "user": self.user}

    def _rows(self) -> list[list[str]]:
        on_robot = {normalize_name(n) for n in self.robot}
        on_user = {normalize_name(n) for n in self.user}
        names = [*self.robot, *(n for n in self.user if normalize_name(n) not in on_robot)]
        rows = []
        for name in names:
            key = normalize_name(name)
            todo = "add it to your list" if key in on_robot and key not in on_user else "—"
            rows.append([name, text(key in on_robot), text(key in on_user), todo])
        return rows

    def __str__(self) -> str:
        if not self.robot and not self.user:
            return "both lists are empty"
        return text_table(_COMPARISON_HEAD, self._rows())

    def _repr_html_(self) -> str:
        """The table, for Jupyter (every name escaped)."""
        return html_table(_COMPARISON_HEAD, self._rows(), caption="The robot's list and yours")


_COMPARISON_HEAD = ("item", "robot's list", "your list", "to do")


class GroceryList:
    """The robot's current list, with the history of the reports that made it."""

    def __init__(self) -> None:
        self._report: MissingReport | None = None
        self._history: list[MissingReport] = []

    def update(self, report: MissingReport) -> None:
        """Make ``report`` the current list and append it to the history."""
        if not isinstance(report, MissingReport):
            raise ValidationError(must("report", "GroceryList.update", "a MissingReport", report))
        self._report = report
        self._history.append(report)

    @property
    def missing(self) -> tuple[str, ...]:
        """Items to buy, strongest belief first (the report's ``missing``)."""
        return self._report.missing if self._report else ()

    @property
    def items(self) -> tuple[str, ...]:
        """The old name of :attr:`missing` (deprecated: it goes in ctxmem 0.3)."""
        warnings.warn(
            "GroceryList.items is now GroceryList.missing, the name the report uses; "
            "GroceryList.items goes in ctxmem 0.3.",
            DeprecationWarning,
            stacklevel=2,
        )
        return self.missing

    @property
    def unchecked(self) -> tuple[str, ...]:
        """Items not checked recently enough to say they are gone (the report's ``unchecked``)."""
        return self._report.unchecked if self._report else ()

    @property
    def in_storage(self) -> tuple[str, ...]:
        """Items gone from the patrolled contexts with a spare in storage."""
        return self._report.in_storage if self._report else ()

    @property
    def entries(self) -> tuple[MissingItem, ...]:
        """The full records of the current list (to buy and in storage)."""
        return self._report.items if self._report else ()

    @property
    def report(self) -> MissingReport | None:
        """The report the list was made from, or ``None`` since the last reset."""
        return self._report

    @property
    def history(self) -> tuple[MissingReport, ...]:
        """Every report since the list was created (a reset does not clear it)."""
        return tuple(self._history)

    def compare(self, user_list: Iterable[str]) -> ListComparison:
        """Items the robot believes are to buy that ``user_list`` lacks, in list order.

        A :class:`ListComparison`: a tuple of those names that prints as a table of
        both lists.

        Names on both lists are compared through
        :func:`~ctxmem.encoding.normalize_name` (Unicode NFC, case-folded,
        whitespace stripped), so the user's "milk" crosses off the robot's
        " Milk". The answer keeps the robot's spelling.

        Raises
        ------
        ValidationError
            ``user_list`` is a single string or not iterable, or holds a name
            that is not a string or is blank.
        """
        if isinstance(user_list, str) or not isinstance(user_list, Iterable):
            raise ValidationError(
                must("user_list", "GroceryList.compare", "an iterable of item names", user_list)
            )
        names = list(user_list)
        for n in names:
            if not isinstance(n, str) or not normalize_name(n):
                raise ValidationError(
                    must("user_list", "GroceryList.compare", "made of non-blank strings", n)
                )
        wanted = {normalize_name(n) for n in names}
        lacking = (i for i in self.missing if normalize_name(i) not in wanted)
        return ListComparison(lacking, robot=self.missing, user=names)

    def reset(self) -> None:
        """Empty the list (after shopping). The history is kept."""
        self._report = None

    def __len__(self) -> int:
        return len(self.missing)

    def __repr__(self) -> str:
        return f"GroceryList(missing={self.missing!r}, in_storage={self.in_storage!r})"
