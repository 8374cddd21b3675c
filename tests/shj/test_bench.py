"""Tests of ctxmem.bench: the SHJ problems, the batch engine against Sustain, the command."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ctxmem.bench import (
    BLOCK_SIZE,
    CRITERION_BLOCKS,
    N_BLOCKS,
    SHJ_CATEGORIES,
    SHJ_STIMULI,
    load_nosofsky1994,
    make_shj_plan,
    run_shj,
    simulate_shj_batch,
    simulate_shj_loop,
)
from ctxmem.cli import main
from ctxmem.exceptions import ValidationError
from ctxmem.sustain import SustainParams
from strategies import sustain_params


def bits(stim: int) -> tuple[int, int, int]:
    return (stim >> 2) & 1, (stim >> 1) & 1, stim & 1


def test_stimuli_are_one_hot_codes_of_three_binary_dimensions() -> None:
    assert SHJ_STIMULI.shape == (8, 6)
    np.testing.assert_array_equal(SHJ_STIMULI.reshape(8, 3, 2).sum(axis=2), np.ones((8, 3)))
    for s in range(8):
        np.testing.assert_array_equal(SHJ_STIMULI[s, 1::2], bits(s))


def test_problem_structures() -> None:
    assert (SHJ_CATEGORIES.sum(axis=1) == 4).all()
    for s in range(8):
        a, b, c = bits(s)
        assert SHJ_CATEGORIES[0, s] == a  # I: one dimension
        assert SHJ_CATEGORIES[1, s] == a ^ b  # II: exclusive or
        assert SHJ_CATEGORIES[3, s] == int(a + b + c >= 2)  # IV: prototypes 000 / 111
        assert SHJ_CATEGORIES[5, s] == a ^ b ^ c  # VI: parity


def test_human_table() -> None:
    h = load_nosofsky1994()
    assert h.shape == (6, 16)
    assert ((h >= 0) & (h <= 0.5)).all()
    assert h[0, 0] == 0.211 and h[5, 15] == 0.106
    totals = h.sum(axis=1)
    assert totals[0] < totals[1] < totals[2:5].min() and totals[2:5].max() < totals[5]


def test_plan_is_deterministic_and_blocks_are_permutations() -> None:
    a, b = make_shj_plan(3, 11), make_shj_plan(3, 11)
    np.testing.assert_array_equal(a.orders, b.orders)
    np.testing.assert_array_equal(a.uniforms, b.uniforms)
    assert a.n_subjects == 18
    np.testing.assert_array_equal(
        np.sort(a.orders, axis=-1), np.broadcast_to(np.arange(8), (18, 32, 8))
    )
    assert not np.array_equal(a.orders, make_shj_plan(3, 12).orders)


@pytest.mark.parametrize(("n", "types", "match"), [(0, None, "n_per_type"), (2, [6], "types")])
def test_bad_plan_arguments(n: int, types: list[int] | None, match: str) -> None:
    with pytest.raises(ValidationError, match=match):
        make_shj_plan(n, 0, types)


def test_batch_engine_reproduces_per_trial_sustain() -> None:
    plan = make_shj_plan(4, 2024)
    batch = simulate_shj_batch(plan)
    loop = simulate_shj_loop(plan)
    np.testing.assert_array_equal(batch.errors, loop.errors)
    np.testing.assert_array_equal(batch.n_clusters, loop.n_clusters)
    np.testing.assert_array_equal(batch.blocks_run, loop.blocks_run)
    np.testing.assert_allclose(batch.expected_errors, loop.expected_errors, atol=1e-12)
    np.testing.assert_allclose(batch.lambdas, loop.lambdas, rtol=1e-12)


@settings(max_examples=10, deadline=None)
@given(params=sustain_params(), seed=st.integers(0, 2**32 - 1))
def test_batch_engine_reproduces_sustain_for_any_parameters(
    params: SustainParams, seed: int
) -> None:
    plan = make_shj_plan(1, seed)
    batch = simulate_shj_batch(plan, params)
    loop = simulate_shj_loop(plan, params)
    np.testing.assert_array_equal(batch.n_clusters, loop.n_clusters)
    np.testing.assert_allclose(batch.expected_errors, loop.expected_errors, atol=1e-9)
    np.testing.assert_allclose(batch.lambdas, loop.lambdas, rtol=1e-9)


def test_criterion_stops_learning_and_later_errors_are_zero() -> None:
    run = simulate_shj_batch(make_shj_plan(20, 5))
    for i in range(run.errors.shape[0]):
        k = int(run.blocks_run[i])
        assert (run.errors[i, k:] == 0).all()
        assert (run.expected_errors[i, k:] == 0).all()
        if k < N_BLOCKS:
            assert (run.errors[i, k - CRITERION_BLOCKS : k] == 0).all()
    assert (run.errors <= BLOCK_SIZE).all()
    # Type I is learned fast: most subjects stop well before 32 blocks
    assert np.median(run.blocks_run[:20]) < 12


def test_report_reproduces_the_published_pattern() -> None:
    report = run_shj(150, seed=1)
    assert report.curves.shape == (6, 16)
    assert ((report.curves >= 0) & (report.curves <= 1)).all()
    expect = float(np.sqrt(np.mean((report.curves - report.human) ** 2)))
    assert report.rmse == pytest.approx(expect)
    assert report.rmse < 0.05
    totals = report.curves.sum(axis=1)
    assert totals[0] < totals[1] < totals[2:5].min() and totals[2:5].max() < totals[5]
    assert report.cluster_mode[0] == 2 and report.cluster_mode[5] == 8
    data = json.loads(json.dumps(report.as_dict()))
    assert data["clusters_mode"] == list(report.cluster_mode)


def test_loop_engine_gives_the_same_report() -> None:
    a = run_shj(2, seed=4, engine="batch")
    b = run_shj(2, seed=4, engine="loop")
    np.testing.assert_allclose(a.curves, b.curves)
    assert a.cluster_mode == b.cluster_mode


def test_command_prints_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "shj", "--subjects", "3", "--seed", "9", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["subjects_per_type"] == 3 and data["seed"] == 9
    assert np.array(data["error_curves"]).shape == (6, 16)
    reported = {"rmse", "clusters_mode", "clusters_mean", "seconds"}  # keys, not a timing check
    assert set(data) >= reported


def test_command_prints_a_table(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "shj", "--subjects", "2"]) == 0
    out = capsys.readouterr().out
    assert "RMSE" in out and "clusters (mode)" in out and out.count("human") == 6


def test_command_refuses_bad_subjects(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "shj", "--subjects", "0"]) == 2
    assert "'--subjects'" in capsys.readouterr().err
