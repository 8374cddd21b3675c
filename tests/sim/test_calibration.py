"""Calibration of P(gone): the runner's record, figures, diagram and ``ctxmem calibration``."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from ctxmem.cli import main
from ctxmem.exceptions import ShapeError, ValidationError
from ctxmem.sim.calibration import (
    MAX_BINS,
    bin_index,
    calibration,
    calibration_of,
    calibration_pairs,
    plot_reliability,
    wilson_interval,
)
from ctxmem.sim.runner import RunResult, run_experiment, run_seeds

# -- recipes -------------------------------------------------------------------------------

probabilities = st.floats(0.0, 1.0, allow_nan=False)


@st.composite
def pairs(draw: Any, min_size: int = 1, max_size: int = 200) -> tuple[list[float], list[bool]]:
    """Aligned lists of probabilities and truths."""
    n = draw(st.integers(min_size, max_size))
    p = draw(st.lists(probabilities, min_size=n, max_size=n))
    y = draw(st.lists(st.booleans(), min_size=n, max_size=n))
    return p, y


bin_counts = st.integers(1, 50)


@pytest.fixture(scope="module")
def runs() -> list[RunResult]:
    return run_seeds(3, range(3), reasoner="probabilistic", patrol="active")


# -- what the runner records ---------------------------------------------------------------


def test_each_report_records_every_tracked_items_p_gone(runs: list[RunResult]) -> None:
    reasoner_labels = set()
    for run in runs:
        for r in run.reports:
            names = [name for name, _ in r.p_gone]
            assert names == sorted(names) and len(set(names)) == len(names)
            assert all(0.0 <= p <= 1.0 for _, p in r.p_gone)
            reasoner_labels |= set(names)
    # every item of the household the robot was taught about is tracked
    assert set(runs[0].scenario.labels) >= reasoner_labels
    assert reasoner_labels


def test_a_report_names_what_its_p_gone_puts_high(runs: list[RunResult]) -> None:
    for run in runs:
        for r in run.reports:
            p = dict(r.p_gone)
            for item in r.items:
                assert p[item["name"]] == pytest.approx(item["probability"])


def test_recording_p_gone_leaves_the_run_as_it_was(monkeypatch: pytest.MonkeyPatch) -> None:
    import ctxmem.sim.runner

    def strip(r: RunResult) -> dict[str, Any]:
        doc = r.to_dict()
        for report in doc["reports"]:
            report.pop("p_gone")
        return doc

    for exp in (1, 3):
        recorded = run_experiment(exp, seed=4, reasoner="probabilistic", patrol="active")
        monkeypatch.setattr(ctxmem.sim.runner, "_p_gone", lambda reasoner: ())
        unread = run_experiment(exp, seed=4, reasoner="probabilistic", patrol="active")
        monkeypatch.undo()
        assert all(r.p_gone for r in recorded.reports)
        assert strip(recorded) == strip(unread)


def test_the_product_reasoner_records_no_p_gone() -> None:
    r = run_experiment(1, seed=0)
    assert r.reports and all(rep.p_gone == () for rep in r.reports)
    assert all(rep.to_dict()["p_gone"] == {} for rep in r.reports)


def test_p_gone_is_a_mapping_in_the_json(runs: list[RunResult]) -> None:
    doc = runs[0].to_dict()
    assert json.loads(json.dumps(doc)) == doc
    first = runs[0].reports[0]
    assert doc["reports"][0]["p_gone"] == dict(first.p_gone)


# -- the pairs -----------------------------------------------------------------------------


def test_pairs_are_scored_against_the_truth_at_the_report(runs: list[RunResult]) -> None:
    p, y = calibration_pairs(runs, which="reports")
    want_p, want_y = [], []
    for run in runs:
        for r in run.reports:
            gone = set(r.truth_missing) | set(r.truth_in_storage)
            want_p += [q for _, q in r.p_gone]
            want_y += [name in gone for name, _ in r.p_gone]
    assert p.tolist() == want_p and y.tolist() == want_y
    # experiment 3 keeps spares in storage: those items count as gone
    assert any(r.truth_in_storage for run in runs for r in run.reports)


def test_weekly_pairs_are_those_of_each_weeks_handed_over_report(runs: list[RunResult]) -> None:
    p, _ = calibration_pairs(runs, which="weekly")
    every, _ = calibration_pairs(runs, which="reports")
    expected = 0
    for run in runs:
        for w in run.weeks:
            (handed,) = [r for r in run.reports if (r.week, r.day) == (w.week, w.day)]
            assert handed.missing == w.missing
            expected += len(handed.p_gone)
    assert len(p) == expected < len(every)


def test_calibration_of_runs_equals_that_of_its_pairs(runs: list[RunResult]) -> None:
    for which in ("weekly", "reports"):
        cal = calibration(runs, bins=7, which=which)
        p, y = calibration_pairs(runs, which=which)
        bare = calibration_of(p, y, bins=7)
        assert cal.bins == bare.bins and cal.ece == bare.ece and cal.brier == bare.brier
        assert (cal.which, cal.runs, cal.scenarios) == (which, 3, ("paper-exp3",))


# -- the figures ---------------------------------------------------------------------------


def test_a_small_example_by_hand() -> None:
    cal = calibration_of([0.05, 0.05, 0.15, 0.95, 1.0], [False, True, False, True, True], bins=10)
    assert [b.count for b in cal.bins] == [2, 1, 0, 0, 0, 0, 0, 0, 0, 2]
    first, last = cal.bins[0], cal.bins[9]
    assert (first.mean_predicted, first.observed, first.gone) == (0.05, 0.5, 1)
    assert last.mean_predicted == pytest.approx(0.975) and last.observed == 1.0
    assert cal.bins[4].observed is None and cal.bins[4].gap is None
    ece = (2 * 0.45 + 1 * 0.15 + 2 * 0.025) / 5
    assert cal.ece == pytest.approx(ece)
    assert cal.max_calibration_error == pytest.approx(0.45)
    brier = (0.05**2 + 0.95**2 + 0.15**2 + 0.05**2 + 0.0) / 5
    assert cal.brier == pytest.approx(brier)
    assert cal.base_rate == pytest.approx(0.6) and cal.n == 5
    assert cal.mean_predicted == pytest.approx((0.05 + 0.05 + 0.15 + 0.95 + 1.0) / 5)


def test_bin_edges_are_half_open_and_one_is_in_the_last_bin() -> None:
    idx = bin_index(np.array([0.0, 0.1, 0.0999, 0.5, 0.9999, 1.0]), 10)
    assert idx.tolist() == [0, 1, 0, 5, 9, 9]
    cal = calibration_of([0.25], [True], bins=4)
    assert (cal.bins[1].low, cal.bins[1].high, cal.bins[1].count) == (0.25, 0.5, 1)


def test_the_docstring_examples_run() -> None:
    import doctest
    import importlib

    # the module, not the function ctxmem.sim exports under the same name
    module = importlib.import_module("ctxmem.sim.calibration")
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0 and result.failed == 0


def test_wilson_interval() -> None:
    assert wilson_interval(0, 0) == (0.0, 1.0)
    lo, hi = wilson_interval(0, 10)
    assert lo == 0.0 and hi == pytest.approx(0.2775, abs=1e-4)
    lo, hi = wilson_interval(5, 10)
    assert lo == pytest.approx(1 - hi) and lo == pytest.approx(0.2366, abs=1e-4)
    assert wilson_interval(10, 10)[1] == 1.0


@given(st.integers(0, 500), st.integers(1, 500))
def test_the_wilson_interval_holds_the_observed_frequency(k: int, n: int) -> None:
    k = min(k, n)
    lo, hi = wilson_interval(k, n)
    assert 0.0 <= lo <= k / n <= hi <= 1.0


@given(pairs(), bin_counts)
def test_the_bins_partition_the_pairs(data: tuple[list[float], list[bool]], bins: int) -> None:
    p, y = data
    cal = calibration_of(p, y, bins=bins)
    assert len(cal.bins) == bins
    assert sum(b.count for b in cal.bins) == cal.n == len(p)
    assert sum(b.gone for b in cal.bins) == sum(y)
    assert [b.low for b in cal.bins[1:]] == [b.high for b in cal.bins[:-1]]
    assert cal.bins[0].low == 0.0 and cal.bins[-1].high == 1.0
    idx = bin_index(np.asarray(p), bins)
    for i, b in enumerate(cal.bins):
        assert b.count == int(np.sum(idx == i))
        if b.count:
            assert b.mean_predicted is not None
            assert b.low - 1e-12 <= b.mean_predicted <= b.high + 1e-12


@given(pairs(), bin_counts)
def test_the_figures_are_in_range(data: tuple[list[float], list[bool]], bins: int) -> None:
    cal = calibration_of(*data, bins=bins)
    assert 0.0 <= cal.ece <= cal.max_calibration_error + 1e-12 <= 1.0 + 1e-12
    assert 0.0 <= cal.brier <= 1.0
    assert 0.0 <= cal.base_rate <= 1.0
    assert cal.mean_predicted == pytest.approx(float(np.mean(data[0])))


@given(pairs(), bin_counts, st.randoms(use_true_random=False))
def test_the_order_of_the_pairs_does_not_matter(
    data: tuple[list[float], list[bool]], bins: int, rnd: Any
) -> None:
    p, y = data
    order = list(range(len(p)))
    rnd.shuffle(order)
    a = calibration_of(p, y, bins=bins)
    b = calibration_of([p[i] for i in order], [y[i] for i in order], bins=bins)
    assert [x.count for x in a.bins] == [x.count for x in b.bins]
    assert a.ece == pytest.approx(b.ece) and a.brier == pytest.approx(b.brier)


@given(probabilities, st.lists(st.booleans(), min_size=1, max_size=300), bin_counts)
def test_a_constant_predictors_ece_is_its_distance_from_the_base_rate(
    c: float, y: list[bool], bins: int
) -> None:
    cal = calibration_of([c] * len(y), y, bins=bins)
    assert cal.ece == pytest.approx(abs(c - sum(y) / len(y)), abs=1e-12)
    assert cal.max_calibration_error == pytest.approx(cal.ece, abs=1e-12)
    assert sum(b.count > 0 for b in cal.bins) == 1


@given(st.lists(st.integers(1, 40), min_size=10, max_size=10))
def test_pairs_gone_exactly_as_often_as_predicted_have_no_calibration_error(
    per_bin: list[int],
) -> None:
    # bin k: 20 n_k pairs, all predicted (2k + 1) / 20, of which exactly (2k + 1) n_k are gone
    p: list[float] = []
    y: list[bool] = []
    for k, n in enumerate(per_bin):
        p += [k / 10 + 0.05] * 20 * n
        gone = round((k / 10 + 0.05) * 20 * n)
        y += [True] * gone + [False] * (20 * n - gone)
    cal = calibration_of(p, y, bins=10)
    assert cal.ece == pytest.approx(0.0, abs=1e-12)
    assert cal.max_calibration_error == pytest.approx(0.0, abs=1e-12)


@given(st.integers(0, 2**32 - 1), st.integers(1, 20))
def test_outcomes_drawn_with_the_predicted_probability_give_a_small_ece(
    seed: int, bins: int
) -> None:
    rng = np.random.default_rng(seed)
    p = rng.uniform(0.0, 1.0, 20_000)
    y = rng.uniform(0.0, 1.0, p.shape) < p
    cal = calibration_of(p, y, bins=bins)
    assert cal.ece < 0.04
    # the same outcomes against a predictor that is off by 0.2 (kept in [0, 1])
    assert calibration_of(np.clip(p + 0.2, 0, 1), y, bins=bins).ece > 0.1


def test_json_and_table() -> None:
    cal = calibration_of([0.05, 0.95, 0.95], [False, True, False], bins=4)
    doc = cal.to_dict()
    assert json.loads(json.dumps(doc)) == doc
    assert doc["bins"][1] == {
        "low": 0.25,
        "high": 0.5,
        "count": 0,
        "gone": 0,
        "mean_predicted": None,
        "observed": None,
        "interval": [0.0, 1.0],
    }
    assert set(doc) >= {"ece", "max_calibration_error", "brier", "n", "bins", "which"}
    text = repr(cal)
    assert text == cal.table()
    assert (
        text.startswith("calibration of P(gone) over 3 pairs\nECE 0.3167   MCE 0.4500")
        and "[0.75, 1.00]" in text
        and "[0.00, 0.25)" in text
    )
    assert len(text.splitlines()) == 4 + 4
    assert max(len(line) for line in text.splitlines()) <= 100


# -- bad input -----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("predicted", "gone", "bins", "error", "match"),
    [
        ([], [], 10, ValidationError, "at least one pair"),
        ([0.5, 1.5], [True, False], 10, ValidationError, r"in \[0, 1\]"),
        ([-0.1], [True], 10, ValidationError, r"in \[0, 1\]"),
        ([math.nan], [True], 10, ValidationError, "NaN"),
        ([0.5], [2], 10, ValidationError, "booleans"),
        ([0.5, 0.5], [True], 10, ShapeError, "as long as"),
        ([[0.5]], [[True]], 10, ShapeError, "1-D"),
        ([0.5], [True], 0, ValidationError, "'bins'"),
        ([0.5], [True], MAX_BINS + 1, ValidationError, "'bins'"),
        ([0.5], [True], 2.0, ValidationError, "'bins'.*an integer"),
        ([0.5], [True], True, ValidationError, "'bins'"),
    ],
)
def test_calibration_of_refuses_bad_pairs(
    predicted: Any, gone: Any, bins: Any, error: type[Exception], match: str
) -> None:
    with pytest.raises(error, match=match):
        calibration_of(predicted, gone, bins=bins)


def test_calibration_refuses_bad_results(runs: list[RunResult]) -> None:
    with pytest.raises(ValidationError, match="'results'.*non-empty sequence of RunResult"):
        calibration([])
    with pytest.raises(ValidationError, match="'results'"):
        calibration("runs")  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="'results'"):
        calibration([runs[0], "x"])  # type: ignore[list-item]
    product = run_experiment(3, seed=0)
    with pytest.raises(ValidationError, match="record P\\(gone\\).*'product'"):
        calibration([runs[0], product])
    with pytest.raises(ValidationError, match="'bins'"):
        calibration(runs, bins=0)
    with pytest.raises(ValidationError, match="'bins'"):
        calibration(runs, bins="10")  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="'which'.*'weekly', 'reports'"):
        calibration(runs, which="daily")


# -- the diagram ---------------------------------------------------------------------------


def test_the_diagram_is_written(runs: list[RunResult], tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    cal = calibration(runs)
    out = tmp_path / "rel.png"
    ax = plot_reliability(cal, path=out)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert ax.get_xlim() == (0.0, 1.0) and "ECE" in ax.get_title()


def test_the_diagram_draws_into_given_axes(runs: list[RunResult], tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    from matplotlib.figure import Figure

    fig = Figure()
    ax = fig.add_subplot()
    assert plot_reliability(calibration(runs, which="reports"), ax=ax) is ax
    assert len(fig.axes) == 2  # the diagram and the counts along its foot
    fig.savefig(tmp_path / "into.png")


def test_the_diagram_refuses_what_is_not_a_calibration() -> None:
    with pytest.raises(ValidationError, match="'cal'.*a Calibration"):
        plot_reliability({"ece": 0.1})  # type: ignore[arg-type]


# -- the command ---------------------------------------------------------------------------


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_the_command_prints_the_table(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _run(capsys, "calibration", "-e", "1", "--seeds", "0:3", "--patrol", "active")
    assert code == 0
    lines = out.splitlines()
    assert lines[0] == "paper-exp1: seeds 0..2, probabilistic reasoner, active patrol"
    assert "ECE" in lines[2] and "MCE" in lines[2] and "Brier" in lines[2]
    assert sum(line.startswith("[") for line in lines) == 10
    runs = run_seeds(1, range(3), reasoner="probabilistic", patrol="active")
    assert out.rstrip("\n").endswith(calibration(runs).table())


def test_the_command_json_and_plot(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    plot = tmp_path / "rel.png"
    argv = ["calibration", "-e", "3", "--seeds", "0:2", "--bins", "5", "--which", "reports"]
    code, out, _ = _run(capsys, *argv, "--plot", str(plot), "--json", "--workers", "1")
    assert code == 0
    doc = json.loads(out)
    runs = run_seeds(3, range(2), reasoner="probabilistic")
    assert doc["calibration"] == calibration(runs, bins=5, which="reports").to_dict()
    assert doc["scenario"] == "paper-exp3" and doc["seeds"] == [0, 2]
    assert doc["settings"]["reasoner"] == "probabilistic" and doc["plot"] == str(plot)
    assert plot.read_bytes()[:4] == b"\x89PNG"


def test_the_command_runs_a_shipped_household(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _run(capsys, "calibration", "two-places", "--seeds", "0:2", "--json")
    assert code == 0 and json.loads(out)["calibration"]["scenarios"] == ["two-places"]


@pytest.mark.parametrize(
    ("args", "says"),
    [
        ("--bins 0", "'--bins'"),
        ("--bins 1001", "[1, 1000]"),
        ("--bins 2.5", "'2.5'"),
        ("--bins x", "'x'"),
        ("--which daily", "'weekly', 'reports'"),
        ("--seeds 3:3", "'3:3'"),
        ("--seeds -1:3", "never negative"),
        ("--seeds 0:20000", "at most 10,000"),
        ("--reasoner product", "keeps P(gone)"),
        ("--reasoner psychic", "'psychic'"),
        ("--reasoner=", "'--reasoner'"),
        ("--patrol teleport", "'teleport'"),
        ("--noise loud", "'--noise'"),
        ("--workers 0", "'--workers'"),
        ("--max-work 1", "ceiling of 1"),
        ("--plot {dir}", "an existing folder"),
        ("--plot {missing}/deeper/rel.png", "does not exist"),
        ("--plot=", "'--plot'"),
        ("-e 4", "'--experiment'"),
    ],
)
def test_a_bad_flag_is_one_error_line_before_anything_runs(
    args: str,
    says: str,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import ctxmem.sim.runner

    def refuse(*_: Any, **__: Any) -> None:
        raise AssertionError("a run started")

    monkeypatch.setattr(ctxmem.sim.runner, "run_seeds", refuse)
    (tmp_path / "folder").mkdir()
    line = args.replace("{dir}", str(tmp_path / "folder"))
    line = line.replace("{missing}", str(tmp_path / "no"))
    argv = ["calibration", "-e", "1", "--seeds", "0:2", *line.split()]
    if args == "--plot=":
        argv[-1] = "--plot="
    code, out, err = _run(capsys, *argv)
    assert code == 2 and out == ""
    assert len(err.splitlines()) == 1, err
    assert err.startswith("ctxmem calibration: error: ") and says in err, err


def test_the_command_needs_exactly_one_scenario(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = _run(capsys, "calibration", "--seeds", "0:2")
    assert code == 2 and out == "" and "exactly one" in err
