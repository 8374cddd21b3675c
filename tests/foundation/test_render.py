"""Reports, runs and comparisons show as HTML tables in Jupyter and fit a terminal."""

from __future__ import annotations

import dataclasses
from html.parser import HTMLParser

import pytest
from hypothesis import given
from hypothesis import strategies as st

from ctxmem._render import WIDTH, explain, html_table, text_table
from ctxmem.encoding import Detection as D
from ctxmem.predict import MissingItem, MissingReport
from ctxmem.runtime import GroceryReminder
from ctxmem.sim import RunResult, run_experiment
from ctxmem.sim.compare import Comparison, compare

SCRIPT = "<script>alert('milk')</script>"


class _Cells(HTMLParser):
    """The tags and the text of each cell of an HTML fragment."""

    def __init__(self) -> None:
        super().__init__()
        self.tags: list[str] = []
        self.cells: list[str] = []
        self.caption = ""
        self._in: str | None = None

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self.tags.append(tag)
        if tag in ("td", "th", "caption"):
            self._in = tag
            if tag != "caption":
                self.cells.append("")

    def handle_endtag(self, tag: str) -> None:
        self._in = None

    def handle_data(self, data: str) -> None:
        if self._in == "caption":
            self.caption += data
        elif self._in is not None:
            self.cells[-1] += data


def parsed(fragment: str) -> _Cells:
    p = _Cells()
    p.feed(fragment)
    p.close()
    return p


def fits(text: str) -> bool:
    return all(len(line) <= WIDTH for line in text.splitlines())


def taught_robot(reasoner: str, item: str = "milk") -> GroceryReminder:
    robot = GroceryReminder(reasoner=reasoner)
    for _ in range(5):
        robot.teach("kitchen", [D(item), D("apple"), D("cereal")])
        robot.teach("home_office", [D("book"), D("mouse")])
        robot.teach("storage_space", [D("cereal")])
    robot.learn_contexts()
    return robot


def week_report(robot: GroceryReminder) -> MissingReport:
    robot.observe([D("apple")], "kitchen", day=1)
    robot.observe([D("book"), D("mouse")], "home_office", day=1)
    robot.end_day(1)
    robot.observe([D("apple")], "kitchen", day=2)
    report = robot.end_day(2, look=lambda context: [D("cereal")])
    assert report is not None
    return report


# -- MissingReport --------------------------------------------------------------------------


@pytest.mark.parametrize("reasoner", ["product", "probabilistic"])
def test_a_report_reads_in_a_terminal_and_in_jupyter(reasoner: str) -> None:
    report = week_report(taught_robot(reasoner))
    assert (report.missing, report.in_storage) == (("milk",), ("cereal",))
    plain = repr(report)
    assert fits(plain)
    assert f"day 2 · {reasoner} reasoner" in plain
    assert "to buy: milk" in plain
    assert "fetch: storage_space" in plain
    cells = parsed(report._repr_html_())
    assert cells.tags.count("tr") == 1 + len(report.items)
    assert "milk" in cells.cells and "cereal" in cells.cells
    assert "buy" in cells.cells
    column = "P(gone)" if reasoner == "probabilistic" else "strength"
    assert column in cells.cells
    # the explanation in words, not a dict
    why = cells.cells[cells.cells.index("milk") + 3]
    assert "expected in: kitchen" in why and "{" not in why


def test_an_item_named_like_a_script_is_escaped() -> None:
    report = MissingReport(
        4,
        "probabilistic",
        (
            MissingItem(SCRIPT, 0.9, probability=0.9, explanation={"expected_in": ["<b>k</b>"]}),
            MissingItem("milk", 0.8, True, 0.8, {"spare_in": "<i>cupboard</i>"}),
        ),
    )
    page = report._repr_html_()
    assert "<script" not in page and "<b>" not in page and "<i>" not in page
    assert "&lt;script&gt;" in page
    cells = parsed(page)
    assert set(cells.tags) <= {"table", "caption", "thead", "tbody", "tr", "th", "td"}
    assert SCRIPT in cells.cells
    assert "fetch: <i>cupboard</i>" in cells.cells
    assert SCRIPT in cells.caption
    assert SCRIPT in repr(report)  # a terminal shows the name as it is


def test_a_taught_item_named_like_a_script_is_escaped_end_to_end() -> None:
    report = week_report(taught_robot("probabilistic", item=SCRIPT))
    assert report.missing == (SCRIPT,)
    page = report._repr_html_()
    assert "<script" not in page
    assert fits(repr(report))


def test_an_empty_report_says_nothing_is_missing() -> None:
    report = MissingReport(2, "product")
    assert "nothing missing" in repr(report)
    assert "nothing missing" in report._repr_html_()
    assert fits(repr(report))


def test_a_long_report_still_fits_a_terminal() -> None:
    names = [f"item_with_a_rather_long_name_{k}" for k in range(30)]
    report = MissingReport(
        6,
        "probabilistic",
        tuple(MissingItem(n, 0.5, probability=0.5, explanation={"why": n * 5}) for n in names),
    )
    plain = repr(report)
    assert fits(plain)
    assert all(n in plain for n in names)  # the names come whole; explanations are cut


# -- RunResult ------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def run_exp1() -> RunResult:
    return run_experiment(1, seed=0, reasoner="probabilistic")


@pytest.mark.parametrize("experiment", [1, 2, 3])
@pytest.mark.parametrize("reasoner", ["product", "probabilistic"])
def test_a_run_fits_a_terminal(experiment: int, reasoner: str) -> None:
    result = run_experiment(experiment, seed=3, reasoner=reasoner)
    plain = repr(result)
    assert fits(plain)
    assert f"seed 3 · {reasoner} reasoner" in plain
    assert f"F1 {result.totals.f1:.2f}" in plain
    assert len(plain.splitlines()) == 4 + len(result.weeks)


def test_a_run_shows_its_weeks_in_html(run_exp1: RunResult) -> None:
    cells = parsed(run_exp1._repr_html_())
    assert cells.tags.count("tr") == 1 + len(run_exp1.weeks)
    assert f"F1 {run_exp1.totals.f1:.2f}" in cells.caption
    week = run_exp1.weeks[0]
    assert ", ".join(week.truth_missing) in cells.cells


def test_names_of_a_run_are_escaped(run_exp1: RunResult) -> None:
    weeks = tuple(
        dataclasses.replace(w, missing=(SCRIPT, *w.missing), truth_missing=(SCRIPT,))
        for w in run_exp1.weeks
    )
    result = dataclasses.replace(run_exp1, weeks=weeks)
    page = result._repr_html_()
    assert "<script" not in page
    assert any(c.startswith(SCRIPT) for c in parsed(page).cells)


# -- Comparison -----------------------------------------------------------------------------


@pytest.fixture(scope="module")
def comparison() -> Comparison:
    arms = [("product", "random"), ("probabilistic", "random"), ("probabilistic", "active")]
    return compare(1, range(3), arms)


def test_a_comparison_fits_a_terminal_and_names_the_baseline(comparison: Comparison) -> None:
    plain = repr(comparison)
    assert fits(plain)
    lines = plain.splitlines()
    assert "3 seeds (0..2)" in lines[0]
    assert lines[3].startswith("product + random") and lines[3].rstrip().endswith("baseline")
    d = comparison.difference(2, "f1")
    assert lines[5].startswith("probabilistic + active")
    assert f"{d.mean:+.3f}" in lines[5]


def test_a_comparison_shows_its_arms_in_html(comparison: Comparison) -> None:
    cells = parsed(comparison._repr_html_())
    assert cells.tags.count("tr") == 1 + len(comparison.arms)
    for arm in comparison.arms:
        assert arm.label in cells.cells
    f1 = comparison.arms[1].summary.total["f1"]
    assert f"{f1.mean:.2f} ± {f1.sd:.2f}" in cells.cells


def test_names_of_a_comparison_are_escaped(comparison: Comparison) -> None:
    arm = dataclasses.replace(comparison.arms[0], reasoner=SCRIPT)
    c = dataclasses.replace(comparison, scenario=SCRIPT, arms=(arm, *comparison.arms[1:]))
    page = c._repr_html_()
    assert "<script" not in page
    cells = parsed(page)
    assert SCRIPT in cells.caption
    assert f"{SCRIPT} + random" in cells.cells


# -- the helpers ----------------------------------------------------------------------------


def test_explanations_read_as_words() -> None:
    text = explain(
        {
            "last_seen": None,
            "expected_in": ["kitchen", "dining_area"],
            "believed_in": {"context": "kitchen", "probability": 0.987},
            "informative_visits_since": 4,
        }
    )
    assert text == (
        "last seen: never; expected in: kitchen, dining_area; believed in: kitchen (0.99); "
        "informative visits since: 4"
    )
    assert explain({"last_seen": {"day": 3, "context": "kitchen"}}) == (
        "last seen: day 3 in kitchen"
    )


@given(
    st.lists(
        st.lists(st.text(max_size=60), min_size=3, max_size=3),  # control characters too
        min_size=1,
        max_size=6,
    )
)
def test_every_line_of_a_text_table_fits(rows: list[list[str]]) -> None:
    table = text_table(["a", "bb", "ccc"], rows, width=40)
    assert all(len(line) <= 40 for line in table.splitlines())
    assert len(table.splitlines()) == 2 + len(rows)


PRINTABLE = st.text(st.characters(blacklist_categories=("Cc", "Cs")), max_size=20)


@given(st.lists(PRINTABLE, min_size=1, max_size=4))
def test_html_cells_round_trip_through_a_parser(cells: list[str]) -> None:
    page = html_table([f"h{k}" for k in range(len(cells))], [cells], caption="<c>")
    p = parsed(page)
    assert p.caption == "<c>"
    assert p.cells[len(cells) :] == cells  # a parser reads back exactly what was given


def test_the_helpers_docstring_examples_run() -> None:
    import doctest

    import ctxmem._render

    result = doctest.testmod(ctxmem._render)
    assert result.attempted > 0 and result.failed == 0
