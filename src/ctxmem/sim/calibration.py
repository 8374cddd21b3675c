"""How well the probabilistic reasoner's P(gone) matches how often items really are gone.

A reasoner is *calibrated* when, of the items it gives P(gone) ≈ p, about a fraction p
are gone. :func:`calibration` measures that on simulator runs: every report of a run
(:class:`~ctxmem.sim.runner.ReportRecord`) records every tracked item's P(gone from
the patrolled contexts) in ``p_gone`` and the truth at that moment, so each (report,
item) is one pair (predicted probability, truly gone). *Gone* is the truth's
:attr:`~ctxmem.sim.world.Truth.gone`: no patrolled context holds the item, whether a
spare waits in storage or not, since that is the event P(gone) is about.

The pairs are put in ``bins`` equal-width bins of [0, 1]; each bin's observed frequency
(with a 95 % Wilson interval) is compared with its mean prediction. The summary figures:

* ``ece``, the expected calibration error: the count-weighted mean over bins of
  ``|observed - predicted|`` (0 for a calibrated reasoner, up to 1);
* ``max_calibration_error``: the largest such gap over the bins that hold pairs;
* ``brier``: the mean of ``(P(gone) - gone)²`` over the pairs, calibration and
  sharpness together (0 is perfect).

:func:`plot_reliability` draws the reliability diagram (matplotlib, the ``sim`` extra).

Examples
--------
>>> cal = calibration_of([0.1, 0.1, 0.9, 0.9], [False, False, True, True], bins=10)
>>> cal.n, round(cal.ece, 3)
(4, 0.1)
>>> from ctxmem.sim.runner import run_seeds
>>> runs = run_seeds(1, range(2), reasoner="probabilistic", patrol="active")
>>> 0.0 <= calibration(runs).ece <= 1.0
True
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ctxmem._typing import BoolArray, FloatArray, IntArray
from ctxmem._validation import as_float_array, check_in, check_int, must
from ctxmem.exceptions import ShapeError, ValidationError
from ctxmem.sim.runner import ReportRecord, RunResult

__all__ = [
    "CALIBRATION_SOURCES",
    "MAX_BINS",
    "Calibration",
    "CalibrationBin",
    "bin_index",
    "calibration",
    "calibration_of",
    "calibration_pairs",
    "plot_reliability",
    "wilson_interval",
]

#: Which reports :func:`calibration` reads: each week's handed-over one, or every one.
CALIBRATION_SOURCES: tuple[str, ...] = ("weekly", "reports")

#: The most bins (a bin narrower than a thousandth of [0, 1] holds too few pairs to say much).
MAX_BINS = 1000

#: The standard normal quantile of a two-sided 95 % interval.
_Z95 = 1.959963984540054


def wilson_interval(successes: int, trials: int, z: float = _Z95) -> tuple[float, float]:
    """The Wilson score interval of a binomial proportion (95 % for the default ``z``).

    Unlike the normal approximation ``p ± z sqrt(p(1-p)/n)``, it stays inside [0, 1] and
    does not shrink to a point when ``successes`` is 0 or ``trials``. With ``p = k/n``:

        centre = (p + z²/2n) / (1 + z²/n),
        half   = z / (1 + z²/n) · sqrt(p(1 - p)/n + z²/4n²).

    ``trials == 0`` gives the uninformative (0, 1).

    Examples
    --------
    >>> lo, hi = wilson_interval(0, 10)
    >>> lo, round(hi, 3)
    (0.0, 0.278)
    """
    if trials == 0:
        return 0.0, 1.0
    n = float(trials)
    p = successes / n
    z2 = z * z
    denom = 1.0 + z2 / n
    centre = (p + z2 / (2.0 * n)) / denom
    half = z / denom * math.sqrt(p * (1.0 - p) / n + z2 / (4.0 * n * n))
    # Exact at the ends (0 and 1 where k is 0 or n), and never short of p by rounding.
    lo = 0.0 if successes == 0 else min(p, max(0.0, centre - half))
    hi = 1.0 if successes == trials else max(p, min(1.0, centre + half))
    return lo, hi


@dataclass(frozen=True, slots=True)
class CalibrationBin:
    """One bin of the reliability diagram.

    Attributes
    ----------
    low, high : float
        The bin's edges: ``[low, high)``, the last bin ``[low, 1]``.
    count : int
        The pairs whose P(gone) falls in the bin.
    gone : int
        Of those, the items truly gone.
    mean_predicted : float or None
        The mean P(gone) of the bin's pairs (``None`` for an empty bin).
    observed : float or None
        ``gone / count``, the observed frequency (``None`` for an empty bin).
    interval : (float, float)
        The 95 % Wilson interval of ``observed`` ((0, 1) for an empty bin).
    """

    low: float
    high: float
    count: int
    gone: int
    mean_predicted: float | None
    observed: float | None
    interval: tuple[float, float]

    @property
    def gap(self) -> float | None:
        """``|observed - mean_predicted|`` (``None`` for an empty bin)."""
        if self.observed is None or self.mean_predicted is None:
            return None
        return abs(self.observed - self.mean_predicted)

    def to_dict(self) -> dict[str, Any]:
        """JSON form (``None`` for the figures of an empty bin)."""
        return {
            "low": self.low,
            "high": self.high,
            "count": self.count,
            "gone": self.gone,
            "mean_predicted": self.mean_predicted,
            "observed": self.observed,
            "interval": list(self.interval),
        }


@dataclass(frozen=True)
class Calibration:
    """The reliability of a set of (P(gone), truly gone) pairs.

    Attributes
    ----------
    bins : tuple of CalibrationBin
        Equal-width bins of [0, 1], lowest first; together they hold every pair once.
    n : int
        The pairs.
    ece : float
        Expected calibration error: ``sum(count / n * |observed - mean_predicted|)``.
    max_calibration_error : float
        The largest ``|observed - mean_predicted|`` over the non-empty bins.
    brier : float
        Mean squared difference of P(gone) and the 0/1 truth.
    base_rate : float
        The fraction of pairs truly gone.
    which : str or None
        The reports the pairs came from (``"weekly"`` or ``"reports"``; ``None`` when
        built from bare pairs by :func:`calibration_of`).
    runs : int
        The runs the pairs came from (0 for bare pairs).
    scenarios : tuple of str
        Their scenarios' names, in first-seen order.
    """

    bins: tuple[CalibrationBin, ...]
    n: int
    ece: float
    max_calibration_error: float
    brier: float
    base_rate: float
    which: str | None = None
    runs: int = 0
    scenarios: tuple[str, ...] = ()

    @property
    def mean_predicted(self) -> float:
        """The mean P(gone) over the pairs (above ``base_rate``: too quick to call items gone)."""
        return (
            sum(b.count * b.mean_predicted for b in self.bins if b.mean_predicted is not None)
            / self.n
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON form: the figures and every bin."""
        return {
            "which": self.which,
            "runs": self.runs,
            "scenarios": list(self.scenarios),
            "n": self.n,
            "ece": self.ece,
            "max_calibration_error": self.max_calibration_error,
            "brier": self.brier,
            "base_rate": self.base_rate,
            "mean_predicted": self.mean_predicted,
            "bins": [b.to_dict() for b in self.bins],
        }

    def table(self) -> str:
        """The bins as a text table under a line of the summary figures."""
        head = f"calibration of P(gone) over {self.n:,} pairs"
        if self.which is not None:
            source = "each week's handed-over report" if self.which == "weekly" else "every report"
            runs = f", {self.runs} runs of {', '.join(self.scenarios)}" if self.runs else ""
            head += f" ({source}{runs})"
        lines = [
            head,
            f"ECE {self.ece:.4f}   MCE {self.max_calibration_error:.4f}   "
            f"Brier {self.brier:.4f}   base rate {self.base_rate:.4f}   "
            f"mean P(gone) {self.mean_predicted:.4f}",
            "",
            f"{'P(gone) bin':<14}{'count':>9}{'predicted':>11}{'observed':>10}  95% interval",
        ]
        last = len(self.bins) - 1
        for i, b in enumerate(self.bins):
            edge = f"[{b.low:.2f}, {b.high:.2f}{']' if i == last else ')'}"
            if b.count == 0:
                lines.append(f"{edge:<14}{0:>9}{'-':>11}{'-':>10}  -")
                continue
            lo, hi = b.interval
            lines.append(
                f"{edge:<14}{b.count:>9,}{b.mean_predicted:>11.3f}{b.observed:>10.3f}"
                f"  [{lo:.3f}, {hi:.3f}]"
            )
        return "\n".join(lines)

    def __repr__(self) -> str:
        """The text table of :meth:`table`."""
        return self.table()


# -- the pairs --------------------------------------------------------------------------


def _report_pairs(r: ReportRecord) -> tuple[list[float], list[bool]]:
    gone = set(r.truth_missing) | set(r.truth_in_storage)
    return [p for _, p in r.p_gone], [name in gone for name, _ in r.p_gone]


def _handed_over(run: RunResult) -> list[ReportRecord]:
    """Each week's report whose list was handed over (weeks without a report give none)."""
    at = {(r.week, r.day): r for r in run.reports}
    return [at[(w.week, w.day)] for w in run.weeks if w.day is not None and (w.week, w.day) in at]


def _check_results(results: Any, owner: str) -> list[RunResult]:
    if (
        isinstance(results, (str, bytes))
        or not isinstance(results, Sequence)
        or not results
        or not all(isinstance(r, RunResult) for r in results)
    ):
        raise ValidationError(must("results", owner, "a non-empty sequence of RunResult", results))
    out = list(results)
    for r in out:
        if not any(rep.p_gone for rep in r.reports):
            raise ValidationError(
                must(
                    "results",
                    owner,
                    "runs whose reports record P(gone) (run with reasoner='probabilistic', "
                    "or any reasoner with missing_probabilities)",
                    f"a run of {r.scenario.name!r} with seed {r.seed} and reasoner "
                    f"{r.scenario.reasoner!r}, whose reports record none",
                )
            )
    return out


def calibration_pairs(
    results: Sequence[RunResult], *, which: str = "weekly"
) -> tuple[FloatArray, BoolArray]:
    """The (P(gone), truly gone) pairs of ``results``, as two aligned 1-D arrays.

    Parameters
    ----------
    results : sequence of RunResult
        Runs whose reports record ``p_gone``.
    which : {"weekly", "reports"}, default "weekly"
        ``"weekly"``: the report each week's list was handed over from (the headline
        figures' list); ``"reports"``: every report. Either way each pair is scored
        against the truth at that report's moment.

    Returns
    -------
    predicted : ndarray of float, shape (n,)
    gone : ndarray of bool, shape (n,)

    Raises
    ------
    ValidationError
        ``results`` is empty, not RunResults, or holds a run without P(gone); ``which``
        is unknown.
    """
    owner = "calibration"
    check_in(which, "which", owner, CALIBRATION_SOURCES)
    runs = _check_results(results, owner)
    predicted: list[float] = []
    gone: list[bool] = []
    for run in runs:
        for r in _handed_over(run) if which == "weekly" else run.reports:
            p, g = _report_pairs(r)
            predicted += p
            gone += g
    return np.asarray(predicted, dtype=np.float64), np.asarray(gone, dtype=bool)


# -- the figures -------------------------------------------------------------------------


def _check_bins(bins: Any, owner: str) -> int:
    return check_int(bins, "bins", owner, low=1, high=MAX_BINS)


def bin_index(predicted: FloatArray, bins: int) -> IntArray:
    """The bin of each probability: ``floor(p * bins)``, with ``p == 1`` in the last bin."""
    idx: IntArray = np.minimum(np.floor(predicted * bins).astype(np.int64), bins - 1)
    return idx


def calibration_of(
    predicted: Any,
    gone: Any,
    *,
    bins: int = 10,
    which: str | None = None,
    runs: int = 0,
    scenarios: Sequence[str] = (),
) -> Calibration:
    """The reliability of bare pairs: ``predicted[i]`` = P(gone), ``gone[i]`` = the truth.

    Parameters
    ----------
    predicted : array_like of float, shape (n,)
        Probabilities in [0, 1].
    gone : array_like of bool, shape (n,)
        Whether each item truly was gone (0/1 or bools).
    bins : int, default 10
        Equal-width bins of [0, 1], 1 to :data:`MAX_BINS`.
    which, runs, scenarios
        Where the pairs came from, kept in the result (see :class:`Calibration`).

    Raises
    ------
    ValidationError
        No pairs, a probability outside [0, 1] or not finite, a truth other than 0/1,
        or ``bins`` not an integer in [1, MAX_BINS].
    ShapeError
        ``predicted`` and ``gone`` are not 1-D arrays of one length.

    Examples
    --------
    >>> cal = calibration_of([0.3] * 10, [True] * 3 + [False] * 7, bins=5)
    >>> round(cal.ece, 12), cal.bins[1].count
    (0.0, 10)
    """
    owner = "calibration_of"
    nb = _check_bins(bins, owner)
    p = as_float_array(predicted, "predicted", owner, ndim=1)
    y = as_float_array(gone, "gone", owner, ndim=1)
    if y.shape != p.shape:
        raise ShapeError(must("gone", owner, f"a 1-D array as long as 'predicted' ({len(p)})", y))
    if len(p) == 0:
        raise ValidationError(must("predicted", owner, "at least one pair", p))
    if ((p < 0.0) | (p > 1.0)).any():
        raise ValidationError(must("predicted", owner, "probabilities in [0, 1]", p))
    if ((y != 0.0) & (y != 1.0)).any():
        raise ValidationError(must("gone", owner, "booleans (or 0 and 1)", y))
    idx = bin_index(p, nb)
    count = np.bincount(idx, minlength=nb)
    n_gone = np.bincount(idx, weights=y, minlength=nb)
    sum_p = np.bincount(idx, weights=p, minlength=nb)
    out: list[CalibrationBin] = []
    ece = 0.0
    mce = 0.0
    n = len(p)
    for b in range(nb):
        c, k = int(count[b]), round(float(n_gone[b]))
        if c == 0:
            out.append(CalibrationBin(b / nb, (b + 1) / nb, 0, 0, None, None, (0.0, 1.0)))
            continue
        mean_p, observed = float(sum_p[b]) / c, k / c
        gap = abs(observed - mean_p)
        ece += c / n * gap
        mce = max(mce, gap)
        out.append(
            CalibrationBin(b / nb, (b + 1) / nb, c, k, mean_p, observed, wilson_interval(k, c))
        )
    return Calibration(
        bins=tuple(out),
        n=n,
        ece=min(1.0, ece),  # a sum of n terms each at most c/n: rounding alone can pass 1
        max_calibration_error=mce,
        brier=float(np.mean((p - y) ** 2)),
        base_rate=float(np.mean(y)),
        which=which,
        runs=runs,
        scenarios=tuple(scenarios),
    )


def calibration(
    results: Sequence[RunResult], *, bins: int = 10, which: str = "weekly"
) -> Calibration:
    """The calibration of P(gone) over simulator runs.

    Parameters
    ----------
    results : sequence of RunResult
        Runs of a reasoner that records P(gone) (``reasoner="probabilistic"``), e.g.
        from :func:`~ctxmem.sim.runner.run_seeds`; they may mix scenarios.
    bins : int, default 10
        Equal-width bins of [0, 1], 1 to :data:`MAX_BINS`.
    which : {"weekly", "reports"}, default "weekly"
        Each week's handed-over report only, or every report (see
        :func:`calibration_pairs`).

    Returns
    -------
    Calibration

    Raises
    ------
    ValidationError
        No results, a run without P(gone), ``bins`` not an integer in [1, MAX_BINS],
        an unknown ``which``, or no pairs at all (no run made a report).
    """
    owner = "calibration"
    nb = _check_bins(bins, owner)
    check_in(which, "which", owner, CALIBRATION_SOURCES)
    p, y = calibration_pairs(results, which=which)
    if len(p) == 0:
        raise ValidationError(
            must("results", owner, "runs with at least one report to score", results)
        )
    names = tuple(dict.fromkeys(r.scenario.name for r in results))
    return calibration_of(p, y, bins=nb, which=which, runs=len(results), scenarios=names)


# -- the diagram -------------------------------------------------------------------------


def _draw_points(ax: Any, cal: Calibration) -> None:
    full = [b for b in cal.bins if b.count > 0]
    x = [b.mean_predicted for b in full]
    y = [b.observed for b in full]
    below = [b.observed - b.interval[0] for b in full if b.observed is not None]
    above = [b.interval[1] - b.observed for b in full if b.observed is not None]
    ax.plot([0, 1], [0, 1], linestyle="--", color="0.5", linewidth=1, label="calibrated")
    ax.errorbar(
        x,
        y,
        yerr=[below, above],
        fmt="o-",
        color="C0",
        capsize=3,
        markersize=5,
        label="observed (95% Wilson interval)",
    )
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1)
    ax.set_ylabel("fraction truly gone")
    ax.set_title(
        f"ECE {cal.ece:.3f}, MCE {cal.max_calibration_error:.3f}, Brier {cal.brier:.3f} "
        f"(n = {cal.n:,})",
        fontsize=10,
    )
    ax.legend(loc="upper left", fontsize=8)
    ax.grid(True, alpha=0.3)


def _draw_counts(ax: Any, cal: Calibration, *, behind: Any | None) -> None:
    """The pairs per bin as bars: on a log axis of their own, or faint along ``behind``'s foot."""
    lefts = [b.low for b in cal.bins]
    widths = [b.high - b.low for b in cal.bins]
    counts = [b.count for b in cal.bins]
    top = max(1, max(counts))
    if behind is None:
        ax.bar(lefts, counts, width=widths, align="edge", color="C1", alpha=0.5, edgecolor="C1")
        ax.set_yscale("log")
        ax.set_ylim(0.8, top * 1.5)
        ax.set_ylabel("pairs (log)")
        return
    ax.bar(lefts, counts, width=widths, align="edge", color="C1", alpha=0.25, edgecolor="C1")
    ax.set_ylim(0, top * 4)  # the tallest bar a quarter of the way up
    ax.set_yticks([])
    ax.set_zorder(behind.get_zorder() - 1)  # under the diagram, which lets it show through
    behind.patch.set_visible(False)


def plot_reliability(
    cal: Calibration, ax: Any | None = None, path: str | Path | None = None
) -> Any:
    """Draw the reliability diagram of ``cal``: the diagonal, each bin with its interval,
    and the pairs per bin under it.

    Parameters
    ----------
    cal : Calibration
    ax : matplotlib Axes, optional
        Draw into it (the counts as faint bars along its bottom). Default: a new figure,
        the diagram above a histogram of the counts. No pyplot state is touched either
        way.
    path : str or Path, optional
        Also save the figure there (a PNG, or any format matplotlib reads from the suffix).

    Returns
    -------
    matplotlib Axes
        The axes of the diagram.

    Raises
    ------
    ValidationError
        ``cal`` is not a Calibration.
    MissingDependencyError
        matplotlib is not installed (``pip install 'ctxmem[sim]'``).
    """
    from ctxmem._optional import require

    if not isinstance(cal, Calibration):
        raise ValidationError(must("cal", "plot_reliability", "a Calibration", cal))
    require("matplotlib", "sim")
    figure = require("matplotlib.figure", "sim")
    if ax is None:
        fig = figure.Figure(figsize=(5.6, 6.2), layout="constrained")
        grid = fig.add_gridspec(2, 1, height_ratios=(3, 1))
        top = fig.add_subplot(grid[0])
        bottom = fig.add_subplot(grid[1], sharex=top)
        _draw_points(top, cal)
        top.tick_params(labelbottom=False)
        _draw_counts(bottom, cal, behind=None)
        bottom.set_xlabel("predicted P(gone)")
    else:
        top, fig = ax, ax.figure
        _draw_points(top, cal)
        top.set_xlabel("predicted P(gone)")
        _draw_counts(top.twinx(), cal, behind=top)
    if path is not None:
        fig.savefig(Path(path), dpi=110)
    return top
