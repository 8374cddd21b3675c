"""STCM size × visits per day: the trade-off the paper leaves open, over many seeds.

The paper's limitations section: "it is not clear how changes in
hyperparameter values [the size of STCM, number of times a robot visits
different contexts in a day] would affect our system". :func:`sweep` runs a
grid of both over many seeds and :func:`plot_sweep` draws heat maps of F1 and
of false alarms per week.

Every (cell, seed) run is independent and a pure function of its arguments
(see :mod:`ctxmem.sim.runner`), so the work spreads over all cores
(:class:`concurrent.futures.ProcessPoolExecutor`) or over a Dask cluster
(``dask="tcp://scheduler:8786"``), with identical results for identical seeds.

Examples
--------
>>> r = sweep(3, stcm_days=(1, 2), visits_per_day=(3,), seeds=range(2), workers=1)
>>> r.grid("f1").shape
(2, 1)
"""

from __future__ import annotations

import csv
import io
import itertools
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from ctxmem._optional import require
from ctxmem._parallel import DASK_CONNECT_TIMEOUT_S, connect_dask, map_tasks
from ctxmem._validation import describe
from ctxmem.exceptions import ValidationError
from ctxmem.sim.metrics import Spread, spread
from ctxmem.sim.runner import _check_seed, apply_overrides, run_scenario
from ctxmem.sim.scenario import Scenario, resolve_scenario

__all__ = [
    "DASK_CONNECT_TIMEOUT_S",
    "MAX_GRID_VALUES",
    "SweepCell",
    "SweepResult",
    "connect_dask",
    "map_tasks",
    "plot_sweep",
    "sweep",
]

T = TypeVar("T")

_FIGURES: tuple[str, ...] = ("recall", "precision", "f1", "false_alarms_per_week")

#: The most values in one of the grid's axes (``stcm_days``, ``visits_per_day``).
MAX_GRID_VALUES = 50

# -- the sweep -----------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class SweepCell:
    """The figures of one (stcm_days, visits_per_day) cell over the seeds."""

    stcm_days: int
    visits_per_day: int
    recall: Spread
    precision: Spread
    f1: Spread
    false_alarms_per_week: Spread

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"stcm_days": self.stcm_days, "visits_per_day": self.visits_per_day}
        for k in _FIGURES:
            d[k] = getattr(self, k).to_dict()
        return d


@dataclass(frozen=True)
class SweepResult:
    """A grid of cells (rows: STCM sizes; columns: visits per day)."""

    scenario: str
    seeds: tuple[int, ...]
    stcm_days: tuple[int, ...]
    visits_per_day: tuple[int, ...]
    cells: tuple[SweepCell, ...]
    settings: dict[str, Any]

    def cell(self, stcm_days: int, visits_per_day: int) -> SweepCell:
        """The cell of the given settings."""
        for c in self.cells:
            if c.stcm_days == stcm_days and c.visits_per_day == visits_per_day:
                return c
        raise ValidationError(
            f"No sweep cell with stcm_days={stcm_days!r} and visits_per_day={visits_per_day!r}."
        )

    def grid(self, figure: str, stat: str = "mean") -> np.ndarray[Any, np.dtype[np.float64]]:
        """``figure`` (e.g. ``"f1"``) as an array of shape (len(stcm_days), len(visits_per_day))."""
        if figure not in _FIGURES:
            raise ValidationError(
                f"The 'figure' parameter of SweepResult.grid must be one of {_FIGURES}. "
                f"Got {describe(figure)} instead."
            )
        g = np.empty((len(self.stcm_days), len(self.visits_per_day)))
        for i, s in enumerate(self.stcm_days):
            for j, v in enumerate(self.visits_per_day):
                g[i, j] = getattr(getattr(self.cell(s, v), figure), stat)
        return g

    def to_csv(self) -> str:
        """One row per cell: settings, then mean and sd of every figure."""
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        head = ["stcm_days", "visits_per_day", "seeds"]
        for k in _FIGURES:
            head += [f"{k}_mean", f"{k}_sd"]
        w.writerow(head)
        for c in self.cells:
            row: list[Any] = [c.stcm_days, c.visits_per_day, c.f1.n]
            for k in _FIGURES:
                sp = getattr(c, k)
                row += [f"{sp.mean:.4f}", f"{sp.sd:.4f}"]
            w.writerow(row)
        return buf.getvalue()

    def to_dict(self) -> dict[str, Any]:
        """JSON form."""
        return {
            "scenario": self.scenario,
            "seeds": [self.seeds[0], self.seeds[-1] + 1] if self.seeds else [],
            "n_seeds": len(self.seeds),
            "stcm_days": list(self.stcm_days),
            "visits_per_day": list(self.visits_per_day),
            "settings": self.settings,
            "cells": [c.to_dict() for c in self.cells],
        }


def _cell_task(scenario: Scenario, seed: int) -> tuple[float, float, float, float]:
    t = run_scenario(scenario, seed).totals
    return (t.recall, t.precision, t.f1, t.false_alarms_per_week)


def _check_values(name: str, values: Iterable[int]) -> tuple[int, ...]:
    # islice: a huge range is refused without being built
    out = tuple(itertools.islice(values, MAX_GRID_VALUES + 1))
    bad = any(isinstance(v, bool) or not isinstance(v, int) or v < 1 for v in out)
    if not out or bad or len(out) > MAX_GRID_VALUES:
        raise ValidationError(
            f"The {name!r} parameter of sweep must be a list of 1 to {MAX_GRID_VALUES} "
            f"integers >= 1. Got {describe(values)} instead."
        )
    return out


def sweep(
    experiment: int | str | Path | Scenario,
    *,
    stcm_days: Iterable[int] = (1, 2, 3, 4, 5, 6),
    visits_per_day: Iterable[int] = (1, 2, 3, 4, 5, 6),
    seeds: Iterable[int] = range(100),
    workers: int | None = None,
    dask: str | Any | None = None,
    progress: Callable[[int, int], None] | None = None,
    **overrides: Any,
) -> SweepResult:
    """Run every (stcm_days, visits_per_day) cell over ``seeds``.

    Parameters
    ----------
    experiment : int, str, Path or Scenario
    stcm_days, visits_per_day : iterables of int
        The grid's rows and columns.
    seeds : iterable of int
        Each cell runs every seed; a seed gives the same run in every cell's
        random streams (common random numbers), so cells differ by settings only.
    workers, dask, progress
        As for :func:`map_tasks`.
    **overrides
        Other settings for every cell (``patrol``, ``reasoner``, ``noise``, …).
    """
    base = apply_overrides(resolve_scenario(experiment), **overrides)
    rows = _check_values("stcm_days", stcm_days)
    cols = _check_values("visits_per_day", visits_per_day)
    seed_list = tuple(_check_seed(s) for s in seeds)
    if not seed_list:
        raise ValidationError("The 'seeds' parameter of sweep must not be empty. Got [].")
    grid = [(s, v) for s in rows for v in cols]
    scenarios = {(s, v): base.replace(stcm_days=s, visits_per_day=v) for s, v in grid}
    tasks = [(scenarios[cell], seed) for cell in grid for seed in seed_list]
    out = map_tasks(_cell_task, tasks, workers=workers, dask=dask, progress=progress)
    cells = []
    k = len(seed_list)
    for n, (s, v) in enumerate(grid):
        vals = np.array(out[n * k : (n + 1) * k], dtype=np.float64)
        figs = {name: spread(vals[:, i].tolist()) for i, name in enumerate(_FIGURES)}
        cells.append(SweepCell(stcm_days=s, visits_per_day=v, **figs))
    settings = {
        "patrol": base.patrol,
        "reasoner": base.reasoner,
        "window": base.window,
        "perception": base.perception.to_dict(),
    }
    return SweepResult(base.name, seed_list, rows, cols, tuple(cells), settings)


def plot_sweep(result: SweepResult, path: str | Path) -> Path:
    """Write heat maps of mean F1 and mean false alarms per week to a PNG at ``path``."""
    mpl = require("matplotlib", "sim")
    mpl.use("Agg")
    plt = require("matplotlib.pyplot", "sim")
    panels = (
        ("f1", "F1 (mean over seeds)", "viridis"),
        ("false_alarms_per_week", "false alarms per week (mean)", "magma_r"),
    )
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.6), constrained_layout=True)
    for ax, (name, title, cmap) in zip(axes, panels, strict=True):
        g = result.grid(name)
        im = ax.imshow(g, cmap=cmap, origin="lower", aspect="auto")
        ax.set_xticks(range(len(result.visits_per_day)), [str(v) for v in result.visits_per_day])
        ax.set_yticks(range(len(result.stcm_days)), [str(s) for s in result.stcm_days])
        ax.set_xlabel("visits per day")
        ax.set_ylabel("STCM size (days)")
        ax.set_title(title)
        hi = np.nanmax(g) if g.size else 1.0
        lo = np.nanmin(g) if g.size else 0.0
        for i in range(g.shape[0]):
            for j in range(g.shape[1]):
                dark = (g[i, j] - lo) / (hi - lo + 1e-12) < 0.5
                if cmap.endswith("_r"):
                    dark = not dark
                ax.text(
                    j,
                    i,
                    f"{g[i, j]:.2f}",
                    ha="center",
                    va="center",
                    fontsize=8,
                    color="white" if dark else "black",
                )
        fig.colorbar(im, ax=ax, shrink=0.9)
    fig.suptitle(
        f"{result.scenario}: {len(result.seeds)} seeds per cell, "
        f"{result.settings.get('reasoner')} reasoner, {result.settings.get('patrol')} patrol"
    )
    out = Path(path)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
