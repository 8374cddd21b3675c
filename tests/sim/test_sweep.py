"""The sweep: identical results serially, in processes and on a Dask cluster."""

from __future__ import annotations

import pytest

from ctxmem.exceptions import ValidationError
from ctxmem.sim.runner import run_experiment
from ctxmem.sim.sweep import map_tasks, sweep

GRID = {"stcm_days": (1, 2), "visits_per_day": (2, 3), "seeds": range(3)}


def test_cells_equal_the_matching_single_runs() -> None:
    r = sweep(3, workers=1, **GRID)  # type: ignore[arg-type]
    assert r.grid("f1").shape == (2, 2)
    for s in (1, 2):
        for v in (2, 3):
            f1 = [
                run_experiment(3, seed=k, stcm_days=s, visits_per_day=v).totals.f1 for k in range(3)
            ]
            assert r.cell(s, v).f1.mean == pytest.approx(sum(f1) / 3)


def test_processes_and_dask_give_identical_results() -> None:
    distributed = pytest.importorskip("distributed")
    serial = sweep(3, workers=1, **GRID)  # type: ignore[arg-type]
    procs = sweep(3, workers=2, **GRID)  # type: ignore[arg-type]
    assert procs.to_dict() == serial.to_dict()
    with (
        distributed.LocalCluster(
            processes=False, n_workers=2, threads_per_worker=1, dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        on_dask = sweep(3, dask=client, **GRID)  # type: ignore[arg-type]
        by_address = sweep(3, dask=cluster.scheduler_address, **GRID)  # type: ignore[arg-type]
    assert on_dask.to_dict() == serial.to_dict() == by_address.to_dict()
    assert on_dask.to_csv() == serial.to_csv()


def test_progress_reaches_the_total() -> None:
    seen: list[tuple[int, int]] = []
    out = map_tasks(
        pow, [(2, k) for k in range(10)], workers=2, progress=lambda d, t: seen.append((d, t))
    )
    assert out == [2**k for k in range(10)]
    assert seen[-1] == (10, 10)


def test_bad_grid() -> None:
    with pytest.raises(ValidationError, match="'stcm_days'"):
        sweep(1, stcm_days=(0,), seeds=range(1))
    with pytest.raises(ValidationError, match="'seeds'"):
        sweep(1, seeds=())
    with pytest.raises(ValidationError, match="'workers'"):
        map_tasks(pow, [(1, 1)], workers=0)
