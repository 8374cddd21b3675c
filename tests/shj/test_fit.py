"""Tests of ctxmem.fit: the SHJ objective, both searches, parallel runs, the command."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ctxmem.bench import load_nosofsky1994, run_shj
from ctxmem.cli import main
from ctxmem.exceptions import ShapeError, ValidationError
from ctxmem.fit import DEFAULT_BOUNDS, FITTED_PARAMETERS, ShjFit, ShjObjective, fit_shj
from ctxmem.sustain import SustainParams

#: A tiny differential evolution: 8 candidates a generation, 2 generations (24 evaluations).
TINY_DE: dict[str, Any] = {"subjects": 4, "maxiter": 2, "popsize": 2}

OFF_DEFAULT = SustainParams(r=4.0, beta=2.5, d=8.0, eta=0.2)


def same_fit(a: ShjFit, b: ShjFit) -> None:
    assert a.params == b.params
    assert a.rmse == b.rmse and a.holdout_rmse == b.holdout_rmse
    assert a.evaluations == b.evaluations and a.iterations == b.iterations
    np.testing.assert_array_equal(a.curves, b.curves)


@pytest.fixture
def evaluated(monkeypatch: pytest.MonkeyPatch) -> list[SustainParams]:
    """Every parameter set the objective is called with (in this process)."""
    seen: list[SustainParams] = []
    call = ShjObjective.__call__

    def recording(self: ShjObjective, params: SustainParams) -> float:
        seen.append(params)
        return call(self, params)

    monkeypatch.setattr(ShjObjective, "__call__", recording)
    return seen


def within(params: SustainParams, bounds: dict[str, tuple[float, float]]) -> bool:
    return all(lo <= getattr(params, k) <= hi for k, (lo, hi) in bounds.items())


def inside(fit: ShjFit) -> bool:
    return all(
        lo <= getattr(fit.params, k) <= hi
        for k, (lo, hi) in fit.bounds.items()  # every fitted parameter is listed
    ) and set(fit.bounds) == set(FITTED_PARAMETERS)


# -- the objective ---------------------------------------------------------------------------


@pytest.mark.parametrize("params", [SustainParams(), OFF_DEFAULT])
def test_the_objective_is_run_shjs_rmse_on_the_same_plan(params: SustainParams) -> None:
    objective = ShjObjective(subjects=15, seed=4)
    report = run_shj(15, 4, params)
    assert objective(params) == report.rmse
    np.testing.assert_array_equal(objective.curves(params), report.curves)
    np.testing.assert_array_equal(objective.target, load_nosofsky1994())


def test_the_objective_is_deterministic_and_zero_at_its_own_curves() -> None:
    target = run_shj(10, 2, OFF_DEFAULT).curves
    objective = ShjObjective(10, 2, target)
    assert objective(OFF_DEFAULT) == 0.0
    assert objective(SustainParams()) == objective(SustainParams()) > 0.0
    assert ShjObjective(10, 3, target)(OFF_DEFAULT) > 0.0  # another plan, other responses


def test_the_objective_keeps_its_own_copy_of_the_target() -> None:
    table = load_nosofsky1994()
    objective = ShjObjective(5, 0, table)
    table[:] = 0.5
    np.testing.assert_array_equal(objective.target, load_nosofsky1994())
    with pytest.raises(ValueError):
        objective.target[0, 0] = 1.0  # read-only


@pytest.mark.parametrize(
    ("kwargs", "error", "says"),
    [
        ({"subjects": 0}, ValidationError, "'subjects' parameter of ShjObjective"),
        ({"subjects": 5, "seed": -1}, ValidationError, "'seed'"),
        ({"subjects": 5, "target": np.zeros((6, 15))}, ShapeError, "shape (6, 16)"),
        ({"subjects": 5, "target": np.full((6, 16), 1.5)}, ValidationError, "[0, 1]"),
        ({"subjects": 5, "target": np.full((6, 16), np.nan)}, ValidationError, "NaN"),
    ],
)
def test_the_objective_checks_its_arguments(
    kwargs: dict[str, Any], error: type[Exception], says: str
) -> None:
    with pytest.raises(error) as info:
        ShjObjective(**kwargs)
    assert says in str(info.value)


# -- the searches ------------------------------------------------------------------------------


def test_the_same_seed_gives_the_same_fit_and_another_seed_another() -> None:
    a, b = fit_shj(seed=3, **TINY_DE), fit_shj(seed=3, **TINY_DE)
    same_fit(a, b)
    assert fit_shj(seed=4, **TINY_DE).params != a.params


def test_differential_evolution_spends_its_budget_inside_the_bounds(
    evaluated: list[SustainParams],
) -> None:
    bounds = {"r": (2.0, 12.0), "eta": (0.05, 0.3)}
    fit = fit_shj(bounds=bounds, **TINY_DE)
    searched = evaluated[: fit.evaluations]  # then come the scores of the winner and Love's
    assert SustainParams() in searched  # the start is in the first generation
    assert all(within(p, fit.bounds) for p in searched)
    assert fit.evaluations == 3 * 8 and fit.iterations == 2 and fit.popsize == 2
    assert fit.bounds["r"] == (2.0, 12.0) and fit.bounds["d"] == DEFAULT_BOUNDS["d"]
    assert inside(fit)
    assert fit.rmse <= fit.start_rmse  # Love et al.'s parameters are in the first generation
    assert fit.rmse == ShjObjective(4, 0)(fit.params)


def test_nelder_mead_is_never_worse_than_its_start_and_stays_inside_the_bounds(
    evaluated: list[SustainParams],
) -> None:
    start = SustainParams(r=3.0, beta=2.0, d=6.0, eta=0.05)
    bounds = {"r": (2.9, 3.2), "beta": (1.5, 2.1), "eta": (0.04, 0.06)}  # start near a face
    fit = fit_shj(method="nelder-mead", subjects=8, maxiter=6, start=start, bounds=bounds)
    searched = evaluated[: fit.evaluations]  # then come the scores of the winner and Love's
    assert searched[0] == start and len(searched) > 5
    assert all(within(p, fit.bounds) for p in searched)
    assert fit.start == start and fit.start_rmse == ShjObjective(8, 0)(start)
    assert fit.rmse <= fit.start_rmse
    assert fit.iterations <= 6 and fit.popsize is None
    assert inside(fit)
    assert fit.params.tau == start.tau


def test_a_start_on_the_bounds_is_its_own_value() -> None:
    start = SustainParams(r=2.0, beta=1.0, d=10.0, eta=0.1)
    bounds = {"r": (2.0, 3.0), "beta": (1.0, 2.0), "d": (5.0, 10.0), "eta": (0.05, 0.1)}
    fit = fit_shj(method="nelder-mead", subjects=4, maxiter=1, start=start, bounds=bounds)
    assert fit.rmse <= fit.start_rmse == ShjObjective(4, 0)(start)
    assert inside(fit)


def test_fitting_curves_of_known_parameters_recovers_them() -> None:
    # The SHJ curves pin the product d * eta far better than d and eta apart (a larger
    # decision gain with a smaller learning rate gives nearly the same curves), so the
    # start is off that ridge and the check is on the product, then on every parameter.
    target = run_shj(20, 5, OFF_DEFAULT).curves
    start = SustainParams(r=5.0, beta=2.0, d=12.0, eta=0.2)
    fit = fit_shj(method="nelder-mead", subjects=20, seed=5, target=target, maxiter=30, start=start)
    assert fit.target_name == "given"
    assert fit.start_rmse > 0.012
    assert fit.rmse < 0.5 * fit.start_rmse and fit.rmse < 0.01
    assert abs(fit.params.d * fit.params.eta / (OFF_DEFAULT.d * OFF_DEFAULT.eta) - 1) < 0.2
    for k in FITTED_PARAMETERS:
        assert abs(np.log(getattr(fit.params, k) / getattr(OFF_DEFAULT, k))) < np.log(1.8), k


def test_the_winner_is_scored_on_a_fresh_plan() -> None:
    fit = fit_shj(holdout_seed=11, **TINY_DE)
    assert fit.holdout_seed == 11
    assert fit.holdout_rmse == ShjObjective(4, 11)(fit.params)
    assert fit.reference == SustainParams()
    assert fit.reference_rmse == ShjObjective(4, 0)(SustainParams())
    assert fit.reference_holdout_rmse == ShjObjective(4, 11)(SustainParams())
    assert fit_shj(**TINY_DE).holdout_seed == 1


def test_the_result_as_json_and_text() -> None:
    fit = fit_shj(**TINY_DE)
    doc = json.loads(json.dumps(fit.as_dict()))
    assert doc["method"] == "differential-evolution" and doc["target"] == "nosofsky1994"
    assert doc["params"] == fit.params.as_dict()
    assert doc["reference_love2004"] == SustainParams().as_dict()
    assert np.array(doc["error_curves"]).shape == (6, 16)
    assert doc["evaluations"] == 24 and doc["subjects_per_type"] == 4 and doc["seed"] == 0
    text = fit.format_text()
    assert "best" in text and "Love 2004" in text and "held out" in text
    assert f"{fit.rmse:7.4f}" in text and "24 evaluations in 2 generations" in text


# -- parallel runs -------------------------------------------------------------------------


def test_two_worker_processes_give_the_one_process_fit() -> None:
    same_fit(fit_shj(workers=2, **TINY_DE), fit_shj(workers=1, **TINY_DE))


@pytest.fixture(scope="module")
def dask_client() -> Iterator[Any]:
    distributed = pytest.importorskip("distributed")
    with (
        distributed.LocalCluster(
            processes=False, n_workers=1, threads_per_worker=2, dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        yield client


def test_a_dask_cluster_gives_the_local_fit_and_stays_open(dask_client: Any) -> None:
    fit = fit_shj(dask=dask_client, **TINY_DE)
    assert fit.dask
    same_fit(fit, fit_shj(**TINY_DE))
    assert dask_client.status == "running"  # a client the caller gave is the caller's


def test_a_dask_address_is_connected_to_for_the_fit(dask_client: Any) -> None:
    address = dask_client.scheduler.address
    same_fit(fit_shj(dask=address, **TINY_DE), fit_shj(**TINY_DE))
    assert dask_client.status == "running"


def test_a_dask_address_that_does_not_answer_names_fit_shj() -> None:
    with pytest.raises(ValidationError, match="'dask' parameter of fit_shj") as info:
        fit_shj(dask="tcp://127.0.0.1:9", **TINY_DE)
    assert "tcp://127.0.0.1:9" in str(info.value)


# -- validation ----------------------------------------------------------------------------


class _NoClient:
    pass


@pytest.mark.parametrize(
    ("kwargs", "says"),
    [
        ({"method": "simplex"}, "'method' parameter of fit_shj"),
        ({"subjects": 0}, "'subjects'"),
        ({"subjects": 10**6}, "'subjects'"),
        ({"subjects": 2.5}, "'subjects'"),
        ({"seed": -1}, "'seed'"),
        ({"seed": True}, "'seed'"),
        ({"maxiter": 0}, "'maxiter'"),
        ({"maxiter": 10**6}, "'maxiter'"),
        ({"popsize": 1}, "'popsize'"),
        ({"workers": 0}, "'workers'"),
        ({"workers": "2"}, "'workers'"),
        ({"holdout_seed": 0}, "'holdout_seed'"),
        ({"holdout_seed": -2}, "'holdout_seed'"),
        ({"bounds": [(1, 2)]}, "'bounds'"),
        ({"bounds": {"tau": (0.1, 0.2)}}, "'bounds'"),
        ({"bounds": {"r": (0.0, 2.0)}}, "\"bounds['r']\""),
        ({"bounds": {"r": (3.0, 2.0)}}, "(3.0, 2.0)"),
        ({"bounds": {"r": (1.0, float("inf"))}}, "\"bounds['r']\""),
        ({"bounds": {"r": (1.0, float("nan"))}}, "\"bounds['r']\""),
        ({"bounds": {"r": "1:2"}}, "'1:2'"),
        ({"bounds": {"r": (1.0, 2.0, 3.0)}}, "\"bounds['r']\""),
        ({"bounds": {"eta": (0.1, 1.5)}}, "<= 1"),
        ({"bounds": {"d": (True, 3.0)}}, "\"bounds['d']\""),
        ({"bounds": {"r": (1.0, 2.0)}}, "'start' parameter of fit_shj must be inside"),
        ({"start": (9.0, 1.2, 17.0, 0.09)}, "'start'"),
        ({"target": np.zeros(96)}, "'target'"),
        ({"target": -np.ones((6, 16))}, "'target'"),
        ({"dask": ""}, "'dask'"),
        ({"dask": _NoClient()}, "'dask'"),
        ({"progress": 3}, "'progress'"),
        ({"method": "nelder-mead", "workers": 2}, "'workers' parameter of fit_shj"),
        ({"method": "nelder-mead", "dask": "tcp://127.0.0.1:9"}, "'dask' parameter of fit_shj"),
    ],
)
def test_every_argument_is_checked_before_anything_runs(kwargs: dict[str, Any], says: str) -> None:
    calls: list[tuple[int, int]] = []
    kwargs = {
        "subjects": 4,
        "maxiter": 1,
        "popsize": 2,
        "progress": lambda i, n: calls.append((i, n)),
        **kwargs,
    }
    with pytest.raises(ValidationError) as info:
        fit_shj(**kwargs)
    message = str(info.value)
    assert says in message, message
    assert message.startswith(("The '", 'The "')), message
    assert calls == []  # no generation ran


def test_a_failed_call_leaves_the_callers_client_open(dask_client: Any) -> None:
    with pytest.raises(ValidationError):
        fit_shj(dask=dask_client, subjects=0)
    assert dask_client.status == "running"


def test_progress_is_reported_after_each_generation() -> None:
    calls: list[tuple[int, int]] = []
    fit_shj(progress=lambda i, n: calls.append((i, n)), **TINY_DE)
    assert calls == [(1, 2), (2, 2)]


# -- the command ---------------------------------------------------------------------------


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


TINY_ARGS = ("--subjects", "4", "--maxiter", "2", "--popsize", "2")


def test_the_command_prints_the_fit(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(capsys, "fit", "shj", *TINY_ARGS)
    assert code == 0 and err == ""
    expected = fit_shj(**TINY_DE).format_text()
    timed = " s; "  # the one line that holds the wall time

    assert [x for x in out.splitlines() if timed not in x] == [
        x for x in expected.splitlines() if timed not in x
    ]
    assert out.splitlines()[0].startswith("SUSTAIN fitted to Nosofsky et al. (1994)")
    assert "24 evaluations in 2 generations on 1 process" in out


def test_the_command_prints_json(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(capsys, "fit", "shj", *TINY_ARGS, "--json", "--workers", "2")
    assert code == 0 and err == ""
    doc = json.loads(out)
    expected = fit_shj(**TINY_DE).as_dict()
    for key in ("params", "rmse", "holdout_rmse", "reference_rmse", "evaluations", "bounds"):
        assert doc[key] == expected[key], key
    assert doc["workers"] == 2


def test_the_command_takes_a_start_and_bounds(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(
        capsys,
        "fit",
        "shj",
        "--method",
        "nelder-mead",
        "--subjects",
        "4",
        "--maxiter",
        "2",
        "--start",
        "4,2.5,8,0.2",
        "--bounds",
        "r=1:20, eta=0.01:0.3",
        "--json",
    )
    assert code == 0
    doc = json.loads(out)
    assert doc["start"] == OFF_DEFAULT.as_dict()
    assert doc["bounds"]["r"] == [1.0, 20.0] and doc["bounds"]["eta"] == [0.01, 0.3]
    assert doc["bounds"]["d"] == list(DEFAULT_BOUNDS["d"])
    assert doc["method"] == "nelder-mead" and doc["popsize"] is None


HUGE = "1" + "0" * 12
LINE_ERRORS = [
    ("--subjects 0", "'--subjects'"),
    ("--subjects " + HUGE, "[1, 100000]"),
    ("--subjects nan", "'nan'"),
    ("--seed -1", "'--seed'"),
    ("--method simplex", "'differential-evolution', 'nelder-mead'"),
    ("--maxiter 0", "'--maxiter'"),
    ("--popsize 1", "'--popsize'"),
    ("--workers 0", "'--workers'"),
    ("--workers 257", "[1, 256]"),
    ("--dask=", "'--dask'"),
    ("--start 1,2,3", "'1,2,3'"),
    ("--start 1,2,3,x", "'--start'"),
    ("--start 1,2,3,1.5", "eta at most 1"),
    ("--start 0,2,3,0.1", "'0,2,3,0.1'"),
    ("--start nan,2,3,0.1", "'--start'"),
    ("--bounds r=2", "'r=2'"),
    ("--bounds tau=0:1", "'tau=0:1'"),
    ("--bounds r=3:2", "'--bounds'"),
    ("--bounds r=0:2", "'r=0:2'"),
    ("--bounds eta=0.1:2", "'--bounds'"),
    ("--bounds r=1:2,r=1:3", "'--bounds'"),
    ("--bounds r=a:b", "'r=a:b'"),
    ("--bounds=", "'--bounds'"),
    ("--start 9,1.2,17,0.09 --bounds r=1:2", "The '--start' option must be inside the bounds"),
    ("--method nelder-mead --workers 2", "The '--workers' option must be 1 with method"),
]


@pytest.mark.parametrize(("line", "says"), LINE_ERRORS, ids=[x for x, _ in LINE_ERRORS])
def test_a_bad_value_is_one_error_line(
    line: str, says: str, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["fit", "shj", *("" if w == "''" else w for w in line.split())]
    code, out, err = run(capsys, *argv)
    assert code == 2 and out == ""
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("ctxmem fit shj: error: "), err
    assert says in lines[0], err


@pytest.mark.parametrize(
    ("line", "prog"),
    [("fit", "ctxmem fit"), ("fit --bogus", "ctxmem fit"), ("fit shj --bogus", "ctxmem fit shj")],
)
def test_a_malformed_command_line_shows_the_usage(
    line: str, prog: str, capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, err = run(capsys, *line.split())
    assert code == 2 and out == ""
    assert err.startswith(f"usage: {prog} "), err
    assert err.splitlines()[-1].startswith(f"{prog}: error: "), err


CTXMEM = Path(sys.executable).with_name("ctxmem")


@pytest.mark.skipif(not CTXMEM.exists(), reason="the ctxmem script is not installed")
def test_ctrl_c_during_a_parallel_fit_exits_130_quietly_and_ends_the_workers() -> None:
    argv = [str(CTXMEM), "fit", "shj", "--subjects", "400", "--workers", "2"]
    with subprocess.Popen(
        argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True
    ) as p:
        time.sleep(4)  # imports, Love et al.'s baseline, the first generation's pool
        os.killpg(p.pid, signal.SIGINT)  # Ctrl-C reaches the whole process group
        out, err = p.communicate(timeout=60)  # EOF only once every worker is gone too
    assert p.returncode == 130 and err == b"" and out == b""


# -- the search box ----------------------------------------------------------------------


@settings(max_examples=50)
@given(
    u=st.lists(st.floats(-2.0, 3.0), min_size=4, max_size=4),
    lows=st.lists(st.floats(0.01, 0.5), min_size=4, max_size=4),
    spans=st.lists(st.floats(1.01, 100.0), min_size=4, max_size=4),
)
def test_the_log_box_maps_the_unit_cube_onto_the_bounds_and_back(
    u: list[float], lows: list[float], spans: list[float]
) -> None:
    from ctxmem.fit import _LogBox

    low = tuple(lows)
    high = tuple(a * s for a, s in zip(lows, spans, strict=True))
    high = (*high[:3], max(min(high[3], 1.0), low[3] * 1.01))  # eta stays at most 1
    start = SustainParams(*low)
    box = _LogBox(low, high, start)
    p = box.to_params(u)
    for k, lo, hi in zip(FITTED_PARAMETERS, low, high, strict=True):
        assert lo <= getattr(p, k) <= hi, k
    np.testing.assert_allclose(box.to_unit(p), np.clip(u, 0, 1), atol=1e-9)
    assert box.to_params(box.to_unit(start)) is start  # the start comes back exactly


def test_the_docstring_examples_run() -> None:
    import doctest

    import ctxmem.fit

    result = doctest.testmod(ctxmem.fit, optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0 and result.failed == 0


def test_the_guide_states_the_defaults_and_limits_the_code_applies() -> None:
    from ctxmem.bench import MAX_SUBJECTS
    from ctxmem.fit import (
        DEFAULT_MAXITER,
        DEFAULT_POPSIZE,
        DEFAULT_SUBJECTS,
        MAX_MAXITER,
        MAX_POPSIZE,
        MAX_WORKERS,
    )

    text = (Path(__file__).parents[2] / "docs" / "fit.md").read_text(encoding="utf-8")
    guide = " ".join(text.split())
    de, nm = DEFAULT_MAXITER["differential-evolution"], DEFAULT_MAXITER["nelder-mead"]
    for line in (
        f"| 1 to {MAX_SUBJECTS:,} (`ctxmem.bench.MAX_SUBJECTS`) per type | {DEFAULT_SUBJECTS} |",
        f"| 1 to {MAX_MAXITER:,} (`MAX_MAXITER`) generations or iterations | {de} or {nm} |",
        f"| 2 to {MAX_POPSIZE} (`MAX_POPSIZE`), differential evolution only | {DEFAULT_POPSIZE} |",
        f"| 1 to {MAX_WORKERS} (`MAX_WORKERS`) local processes",
        f"`maxiter` generations (default {de}), `popsize` (default {DEFAULT_POPSIZE})",
        f"`maxiter` iterations (default {nm})",
        "| " + " | ".join(f"{lo:g} – {hi:g}" for lo, hi in DEFAULT_BOUNDS.values()) + " |",
    ):
        assert line in guide, line
