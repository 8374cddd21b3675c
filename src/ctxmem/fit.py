"""Fit SUSTAIN's parameters to the Shepard, Hovland & Jenkins (1961) learning curves.

:func:`fit_shj` searches SUSTAIN's four free parameters (r, β, d, η; τ stays
fixed, 0 in the supervised SHJ task) for the error curves of the SHJ benchmark
of :mod:`ctxmem.bench` that come closest to a target table: by default the
human curves of Nosofsky et al. (1994), the table Love et al. (2004) fit by
hand; ``ctxmem fit shj`` runs it from the command line.

The objective (:class:`ShjObjective`) is the RMSE over the 6 × 16 cells between
the simulated error proportions and the target. Every candidate runs on the same
plan (one :func:`~ctxmem.bench.make_shj_plan` draw of block orders and response
draws: common random numbers), so the objective is a deterministic function of
the parameters and two candidates differ by their parameters only. Sampled
responses make it piecewise constant at a fine scale, which is why the searches
are derivative-free:

- ``method="differential-evolution"`` (:func:`scipy.optimize.differential_evolution`,
  deferred updating: a generation's candidates are independent, so they run in
  parallel on local processes or a Dask cluster, with the same result);
- ``method="nelder-mead"`` (:func:`scipy.optimize.minimize`), from Love et al.'s
  parameters or a given start, one candidate at a time.

Both search the *log box*: each parameter p in its bounds [lo, hi] is the
coordinate u = (log p − log lo) / (log hi − log lo) in [0, 1], so a step means
the same relative change for every parameter (r ≈ 9 and η ≈ 0.09 live on
different scales) and the search space is the unit cube. Differential evolution
draws and mutates inside the cube; Nelder–Mead uses scipy's bounded variant,
which clips every vertex onto the cube's faces. Both start from (or include)
the start point, and keep the best point seen, so a fit is never worse in
sample than its start.

A fitted parameter set is then scored on a fresh plan (another seed): the
held-out RMSE shows how much of the in-sample fit is the plan's noise.

Examples
--------
>>> fit = fit_shj(method="nelder-mead", subjects=5, maxiter=2)
>>> fit.rmse <= fit.start_rmse
True

References
----------
.. [1] R. M. Nosofsky, M. A. Gluck, T. J. Palmeri, S. C. McKinley, P. Glauthier,
   "Comparing models of rule-based classification learning: A replication and
   extension of Shepard, Hovland, and Jenkins (1961)", Memory & Cognition 22(3), 1994.
.. [2] B. C. Love, D. L. Medin, T. M. Gureckis, "SUSTAIN: A Network Model of
   Category Learning", Psychological Review 111(2), 2004.
.. [3] R. Storn, K. Price, "Differential Evolution - a simple and efficient heuristic
   for global optimization over continuous spaces", J. Global Optimization 11, 1997.
.. [4] J. A. Nelder, R. Mead, "A simplex method for function minimization",
   The Computer Journal 7(4), 1965.
"""

from __future__ import annotations

import functools
import inspect
import math
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Final

import numpy as np

from ctxmem._parallel import connect_dask, map_tasks
from ctxmem._typing import FloatArray
from ctxmem._validation import as_float_array, check_in, check_int, must
from ctxmem.bench import (
    MAX_SUBJECTS,
    SHJ_TYPES,
    ShjPlan,
    _paired_curves,
    load_nosofsky1994,
    make_shj_plan,
    simulate_shj_batch,
)
from ctxmem.exceptions import ValidationError
from ctxmem.sustain import SustainParams

__all__ = [
    "DEFAULT_BOUNDS",
    "DEFAULT_MAXITER",
    "DEFAULT_POPSIZE",
    "DEFAULT_SUBJECTS",
    "FITTED_PARAMETERS",
    "FIT_METHODS",
    "MAX_MAXITER",
    "MAX_POPSIZE",
    "MAX_WORKERS",
    "ShjFit",
    "ShjObjective",
    "fit_shj",
]

#: The parameters a fit searches, in the order of ``--start`` and of the search vector.
FITTED_PARAMETERS: Final = ("r", "beta", "d", "eta")

#: The searches :func:`fit_shj` offers.
FIT_METHODS: Final = ("differential-evolution", "nelder-mead")

#: Default search box, wide around Love et al.'s values (r 9.0, β 1.25, d 16.9, η 0.092).
DEFAULT_BOUNDS: Final[Mapping[str, tuple[float, float]]] = {
    "r": (0.5, 30.0),
    "beta": (0.25, 10.0),
    "d": (1.0, 50.0),
    "eta": (0.005, 1.0),
}

#: Subjects per type of the default fit (an evaluation takes about 0.25 s on one core).
DEFAULT_SUBJECTS: Final = 100

#: Default iterations: generations of differential evolution, or Nelder–Mead iterations.
DEFAULT_MAXITER: Final[Mapping[str, int]] = {"differential-evolution": 12, "nelder-mead": 60}

#: Differential evolution's population per parameter (population = popsize × 4).
DEFAULT_POPSIZE: Final = 8

#: Upper limits of the budgets.
MAX_MAXITER: Final = 10_000
MAX_POPSIZE: Final = 100
MAX_WORKERS: Final = 256

_OWNER: Final = "fit_shj"


# --------------------------------------------------------------------------- the objective


@functools.lru_cache(maxsize=2)  # the fitting plan and the held-out one
def _cached_plan(n_per_type: int, seed: int) -> ShjPlan:
    """The plan of (subjects, seed), drawn once per process (a worker draws it once too)."""
    return make_shj_plan(n_per_type, seed)


def _check_target(target: Any, owner: str) -> FloatArray:
    if target is None:
        table = load_nosofsky1994()
    else:
        table = as_float_array(target, "target", owner, shape=(6, 16)).copy()
        if (table < 0).any() or (table > 1).any():
            raise ValidationError(
                must("target", owner, "a table of error proportions in [0, 1]", target)
            )
    table.setflags(write=False)
    return table


@dataclass(frozen=True, eq=False)
class ShjObjective:
    """The RMSE between SUSTAIN's SHJ error curves and a target, on one fixed plan.

    Calling it runs :func:`~ctxmem.bench.simulate_shj_batch` on the plan of
    ``make_shj_plan(subjects, seed)``, averages the sampled errors into the 6 × 16
    curves of :func:`~ctxmem.bench.run_shj`, and returns the root mean squared
    difference from ``target``: with the human table, ``run_shj(subjects, seed,
    params).rmse``. The plan is drawn once per process and reused, so equal
    parameters give equal values (common random numbers).

    Parameters
    ----------
    subjects : int
        Simulated subjects per problem type, 1 to ``MAX_SUBJECTS``.
    seed : int
        Seed of the plan (≥ 0).
    target : array-like of shape (6, 16), optional
        Error proportions in [0, 1], rows I … VI, blocks of 16 trials; default
        :func:`~ctxmem.bench.load_nosofsky1994`.

    Raises
    ------
    ValidationError
        ``subjects`` or ``seed`` out of range, or ``target`` not proportions.
    ShapeError
        ``target`` is not of shape (6, 16).

    Examples
    --------
    >>> from ctxmem.bench import run_shj
    >>> objective = ShjObjective(subjects=5, seed=3)
    >>> objective(SustainParams()) == run_shj(5, 3).rmse
    True
    """

    subjects: int
    seed: int = 0
    target: Any = None

    def __post_init__(self) -> None:
        owner = "ShjObjective"
        object.__setattr__(
            self, "subjects", check_int(self.subjects, "subjects", owner, low=1, high=MAX_SUBJECTS)
        )
        object.__setattr__(self, "seed", check_int(self.seed, "seed", owner, low=0))
        object.__setattr__(self, "target", _check_target(self.target, owner))

    @property
    def plan(self) -> ShjPlan:
        """The plan every evaluation runs."""
        return _cached_plan(self.subjects, self.seed)

    def curves(self, params: SustainParams) -> FloatArray:
        """Simulated error proportions, shape (6, 16), rows I … VI."""
        plan = self.plan
        run = simulate_shj_batch(plan, params)
        return _paired_curves(run.errors.astype(np.float64), plan.types)

    def __call__(self, params: SustainParams) -> float:
        """The RMSE of ``params`` against the target over the 96 cells."""
        return float(np.sqrt(np.mean((self.curves(params) - self.target) ** 2)))


# --------------------------------------------------------------------------- the search box


@dataclass(frozen=True)
class _LogBox:
    """Bounds of the fitted parameters and the map between them and the unit cube.

    ``start`` maps to ``to_unit(start)`` and back to itself exactly (the logarithms
    would otherwise round its last digits), so the start's objective is the start's;
    so does any point within 1e-12 of it.
    """

    low: tuple[float, ...]
    high: tuple[float, ...]
    start: SustainParams

    def to_params(self, u: Any) -> SustainParams:
        x = np.clip(np.asarray(u, dtype=np.float64), 0.0, 1.0)
        # scipy rescales its points (x - 0.5) + 0.5, which may move the start by an ulp
        if np.allclose(x, self.to_unit(self.start), rtol=0.0, atol=1e-12):
            return self.start
        lo = np.log(np.asarray(self.low))
        hi = np.log(np.asarray(self.high))
        v = np.exp(lo + x * (hi - lo))
        # exp(log(x)) may round a hair past a bound: keep the value inside the box
        v = np.clip(v, self.low, self.high)
        values = dict(zip(FITTED_PARAMETERS, (float(x) for x in v), strict=True))
        return SustainParams(**values, tau=self.start.tau)

    def to_unit(self, params: SustainParams) -> FloatArray:
        p = np.log([getattr(params, k) for k in FITTED_PARAMETERS])
        lo = np.log(np.asarray(self.low))
        hi = np.log(np.asarray(self.high))
        return np.asarray(np.clip((p - lo) / (hi - lo), 0.0, 1.0), dtype=np.float64)


@dataclass(frozen=True, eq=False)
class _UnitObjective:
    """The objective of a point of the unit cube (picklable: workers receive it)."""

    objective: ShjObjective
    box: _LogBox

    def __call__(self, u: Any) -> float:
        return self.objective(self.box.to_params(u))


def _call(fn: Callable[[Any], float], x: Any) -> float:
    return fn(x)


@dataclass(frozen=True)
class _TaskMap:
    """The ``map`` differential evolution evaluates a generation with (ctxmem.sim.sweep's)."""

    workers: int
    client: Any

    def __call__(self, fn: Callable[[Any], float], points: Iterable[Any]) -> list[float]:
        tasks = [(fn, np.array(x, dtype=np.float64)) for x in points]
        return map_tasks(_call, tasks, workers=self.workers, dask=self.client)


# --------------------------------------------------------------------------- the result


def _params_row(p: SustainParams) -> str:
    return f"{p.r:9.4f} {p.beta:9.4f} {p.d:9.4f} {p.eta:9.5f}"


@dataclass(frozen=True, eq=False)
class ShjFit:
    """The outcome of :func:`fit_shj`.

    Attributes
    ----------
    params : SustainParams
        The best parameters found (τ as given by the start).
    rmse : float
        Their RMSE on the fitting plan (in sample).
    holdout_rmse : float
        Their RMSE on a fresh plan of the same size (seed ``holdout_seed``).
    start, start_rmse
        The start point (Love et al.'s parameters unless given) and its in-sample RMSE.
    reference, reference_rmse, reference_holdout_rmse
        Love et al.'s (2004) parameters, ``SustainParams()``, scored on both plans.
    curves : FloatArray, shape (6, 16)
        The fitted error proportions on the fitting plan, rows I … VI.
    target : FloatArray, shape (6, 16)
        The table fitted.
    target_name : str
        ``"nosofsky1994"`` for the human data, ``"given"`` for a user table.
    method, subjects, seed, holdout_seed, bounds, maxiter, popsize, workers, dask
        The settings (``popsize`` is None for Nelder–Mead; ``dask`` is True when a
        Dask cluster ran the evaluations).
    evaluations : int
        Objective evaluations the search made.
    iterations : int
        Generations (differential evolution) or iterations (Nelder–Mead) run.
    converged : bool
        Whether the search met its tolerance before its budget ran out.
    message : str
        scipy's reason for stopping.
    seconds : float
        Wall time of the search.
    """

    params: SustainParams
    rmse: float
    holdout_rmse: float
    start: SustainParams
    start_rmse: float
    reference: SustainParams
    reference_rmse: float
    reference_holdout_rmse: float
    curves: FloatArray
    target: FloatArray
    target_name: str
    method: str
    subjects: int
    seed: int
    holdout_seed: int
    bounds: dict[str, tuple[float, float]]
    maxiter: int
    popsize: int | None
    workers: int
    dask: bool
    evaluations: int
    iterations: int
    converged: bool
    message: str
    seconds: float

    def as_dict(self) -> dict[str, Any]:
        """The fit as plain JSON-serialisable data."""
        return {
            "fit": "shj",
            "method": self.method,
            "subjects_per_type": self.subjects,
            "seed": self.seed,
            "holdout_seed": self.holdout_seed,
            "target": self.target_name,
            "bounds": {k: list(v) for k, v in self.bounds.items()},
            "maxiter": self.maxiter,
            "popsize": self.popsize,
            "workers": self.workers,
            "dask": self.dask,
            "params": self.params.as_dict(),
            "rmse": round(self.rmse, 6),
            "holdout_rmse": round(self.holdout_rmse, 6),
            "start": self.start.as_dict(),
            "start_rmse": round(self.start_rmse, 6),
            "reference_love2004": self.reference.as_dict(),
            "reference_rmse": round(self.reference_rmse, 6),
            "reference_holdout_rmse": round(self.reference_holdout_rmse, 6),
            "evaluations": self.evaluations,
            "iterations": self.iterations,
            "converged": self.converged,
            "message": self.message,
            "seconds": round(self.seconds, 3),
            "types": list(SHJ_TYPES),
            "error_curves": np.round(self.curves, 6).tolist(),
            "target_curves": self.target.tolist(),
        }

    def format_text(self) -> str:
        """A printable summary: the parameters, both RMSEs, the curves."""
        what = "Nosofsky et al. (1994)" if self.target_name == "nosofsky1994" else "a given table"
        steps = "generations" if self.method == "differential-evolution" else "iterations"
        where = (
            "a Dask cluster"
            if self.dask
            else f"{self.workers} process" + ("es" if self.workers > 1 else "")
        )
        lines = [
            f"SUSTAIN fitted to {what} by {self.method}: {self.subjects} simulated subjects "
            f"per type, seed {self.seed}, held out on seed {self.holdout_seed}",
            f"{'':<15}{'r':>9} {'beta':>9} {'d':>9} {'eta':>9}  {'RMSE':>7}  {'held out':>8}",
            f"{'best':<15}{_params_row(self.params)}  {self.rmse:7.4f}  {self.holdout_rmse:8.4f}",
            f"{'Love 2004':<15}{_params_row(self.reference)}  {self.reference_rmse:7.4f}"
            f"  {self.reference_holdout_rmse:8.4f}",
        ]
        if self.start != self.reference:
            lines.append(f"{'start':<15}{_params_row(self.start)}  {self.start_rmse:7.4f}")
        lines.append(
            "bounds: "
            + ", ".join(f"{k} {lo:g}..{hi:g}" for k, (lo, hi) in self.bounds.items())
            + f"; tau {self.params.tau:g} (fixed)"
        )
        lines.append(
            f"{self.evaluations} evaluations in {self.iterations} {steps} on {where}, "
            f"{self.seconds:.1f} s; "
            + ("converged" if self.converged else f"stopped: {self.message}")
        )
        lines.append("error proportion per block of 16 trials (fitted row, then the target)")
        lines.append("type   " + " ".join(f"{i:>5d}" for i in range(1, 17)))
        for t, name in enumerate(SHJ_TYPES):
            lines.append(f"{name:<6} " + " ".join(f"{v:5.3f}" for v in self.curves[t]))
            lines.append("target " + " ".join(f"{v:5.3f}" for v in self.target[t]))
        return "\n".join(lines)


# --------------------------------------------------------------------------- validation


def _check_bounds(bounds: Any) -> _LogBox:
    """Default bounds, overridden by ``bounds`` (a mapping of some fitted names to (lo, hi))."""
    merged = dict(DEFAULT_BOUNDS)
    if bounds is not None:
        if not isinstance(bounds, Mapping):
            raise ValidationError(
                must(
                    "bounds", _OWNER, "a mapping of 'r', 'beta', 'd', 'eta' to (low, high)", bounds
                )
            )
        for key, pair in bounds.items():
            check_in(key, "bounds", _OWNER, list(FITTED_PARAMETERS))
            merged[key] = _check_pair(key, pair)
    return _LogBox(
        low=tuple(merged[k][0] for k in FITTED_PARAMETERS),
        high=tuple(merged[k][1] for k in FITTED_PARAMETERS),
        start=SustainParams(),
    )


def _check_pair(key: str, pair: Any) -> tuple[float, float]:
    name = f"bounds[{key!r}]"
    top = 1.0 if key == "eta" else math.inf
    rule = "a pair (low, high) of finite numbers with 0 < low < high" + (
        " <= 1" if key == "eta" else ""
    )
    if isinstance(pair, (str, bytes)) or not isinstance(pair, Sequence) or len(pair) != 2:
        raise ValidationError(must(name, _OWNER, rule, pair))
    lo, hi = pair
    numbers = all(
        isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool)
        for v in (lo, hi)
    )
    if not numbers or not all(math.isfinite(float(v)) for v in (lo, hi)):
        raise ValidationError(must(name, _OWNER, rule, pair))
    lo_f, hi_f = float(lo), float(hi)
    if not (0.0 < lo_f < hi_f <= top):
        raise ValidationError(must(name, _OWNER, rule, pair))
    return lo_f, hi_f


def _check_start(start: Any, box: _LogBox) -> SustainParams:
    p = SustainParams() if start is None else start
    if not isinstance(p, SustainParams):
        raise ValidationError(must("start", _OWNER, "a SustainParams or None", start))
    for k, lo, hi in zip(FITTED_PARAMETERS, box.low, box.high, strict=True):
        v = getattr(p, k)
        if not lo <= v <= hi:
            raise ValidationError(
                must("start", _OWNER, f"inside the bounds ({k} in [{lo:g}, {hi:g}])", start)
                + f" ({k} = {v:g})"
            )
    return p


def _check_dask(dask: Any) -> Any:
    if dask is None:
        return None
    if isinstance(dask, str):
        if not dask.strip():
            raise ValidationError(
                must("dask", _OWNER, "a scheduler address like 'tcp://host:8786'", dask)
            )
        return dask.strip()
    if not callable(getattr(dask, "submit", None)):
        raise ValidationError(
            must("dask", _OWNER, "a scheduler address, a distributed.Client or None", dask)
        )
    return dask


def _connect(address: str) -> Any:
    return connect_dask(address, owner=_OWNER)


# --------------------------------------------------------------------------- the fit


def fit_shj(
    *,
    method: str = "differential-evolution",
    subjects: int = DEFAULT_SUBJECTS,
    seed: int = 0,
    maxiter: int | None = None,
    popsize: int = DEFAULT_POPSIZE,
    bounds: Mapping[str, tuple[float, float]] | None = None,
    start: SustainParams | None = None,
    target: Any = None,
    holdout_seed: int | None = None,
    workers: int = 1,
    dask: str | Any | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> ShjFit:
    """Fit SUSTAIN's r, β, d and η to the SHJ error curves.

    Parameters
    ----------
    method : {"differential-evolution", "nelder-mead"}
        The search (see the module's text): a global, population-based one whose
        generations run in parallel, or a local simplex from ``start``.
    subjects : int, default ``DEFAULT_SUBJECTS``
        Simulated subjects per problem type in every evaluation (1 to ``MAX_SUBJECTS``).
        More subjects: less sampling noise in the objective, slower evaluations.
    seed : int, default 0
        Seed of the fitting plan and of differential evolution's draws (≥ 0).
        The same arguments give the same fit, whatever ``workers`` or ``dask``.
    maxiter : int, optional
        Generations (differential evolution) or iterations (Nelder–Mead), 1 to
        ``MAX_MAXITER``; default ``DEFAULT_MAXITER[method]``.
    popsize : int, default ``DEFAULT_POPSIZE``
        Differential evolution's population per parameter, 2 to ``MAX_POPSIZE``:
        each generation evaluates ``4 * popsize`` candidates. Nelder–Mead ignores it.
    bounds : mapping, optional
        ``{"r": (low, high), ...}`` for some of r, beta, d, eta; the others keep
        ``DEFAULT_BOUNDS``. Every bound is positive (the search is on log scales)
        and η's high bound is at most 1.
    start : SustainParams, optional
        Where Nelder–Mead starts and a member of differential evolution's first
        generation; default Love et al.'s ``SustainParams()``. Must lie within the
        bounds; its τ is kept fixed.
    target : array-like of shape (6, 16), optional
        The error proportions to fit (rows I … VI, blocks of 16 trials); default the
        human table of Nosofsky et al. (1994). Curves simulated with known parameters
        (``run_shj(n, seed, params).curves``) make a parameter-recovery check.
    holdout_seed : int, optional
        Seed of the fresh plan the winner is scored on; default ``seed + 1``. Must
        differ from ``seed``.
    workers : int, default 1
        Local processes that evaluate a generation (1 to ``MAX_WORKERS``; 1 runs
        here). Differential evolution only; not used when ``dask`` is given.
    dask : str or distributed.Client, optional
        A scheduler address (connected to for this fit, then closed) or a client, to
        evaluate the generations on a Dask cluster instead. Differential evolution only.
    progress : callable, optional
        ``progress(iterations_done, maxiter)`` after each generation or iteration.

    Returns
    -------
    ShjFit
        The best parameters, their in-sample and held-out RMSE beside Love et al.'s,
        the curves, the budget spent.

    Raises
    ------
    ValidationError
        An argument outside its range (the message names it and the value), parallel
        settings with Nelder–Mead, or a Dask address that does not answer. Nothing
        runs before every argument has been checked.
    ShapeError
        ``target`` is not of shape (6, 16).
    MissingDependencyError
        ``dask`` is given and the ``dask`` extra is not installed.

    Examples
    --------
    >>> fit = fit_shj(subjects=5, maxiter=1, popsize=2)
    >>> fit.evaluations, fit.rmse <= fit.start_rmse
    (16, True)
    """
    m = check_in(method, "method", _OWNER, list(FIT_METHODS))
    n = check_int(subjects, "subjects", _OWNER, low=1, high=MAX_SUBJECTS)
    sd = check_int(seed, "seed", _OWNER, low=0)
    iters = DEFAULT_MAXITER[m] if maxiter is None else maxiter
    iters = check_int(iters, "maxiter", _OWNER, low=1, high=MAX_MAXITER)
    pop = check_int(popsize, "popsize", _OWNER, low=2, high=MAX_POPSIZE)
    box = _check_bounds(bounds)
    p0 = _check_start(start, box)
    box = _LogBox(box.low, box.high, p0)
    table = _check_target(target, _OWNER)
    hold = sd + 1 if holdout_seed is None else holdout_seed
    hold = check_int(hold, "holdout_seed", _OWNER, low=0)
    if hold == sd:
        raise ValidationError(must("holdout_seed", _OWNER, f"a seed other than {sd}", hold))
    n_workers = check_int(workers, "workers", _OWNER, low=1, high=MAX_WORKERS)
    cluster = _check_dask(dask)
    if progress is not None and not callable(progress):
        raise ValidationError(must("progress", _OWNER, "a callable or None", progress))
    if m == "nelder-mead" and (n_workers != 1 or cluster is not None):
        name, value, wanted = (
            ("workers", workers, "1") if n_workers != 1 else ("dask", dask, "None")
        )
        rule = f"{wanted} with method='nelder-mead', which evaluates one candidate at a time"
        raise ValidationError(must(name, _OWNER, rule, value))

    objective = ShjObjective(n, sd, table)
    unit = _UnitObjective(objective, box)
    start_time = time.perf_counter()
    if m == "differential-evolution":
        client = _connect(cluster) if isinstance(cluster, str) else cluster
        try:
            res = _run_differential_evolution(
                unit, box.to_unit(p0), iters, pop, sd, _TaskMap(n_workers, client), progress
            )
        finally:
            if isinstance(cluster, str):
                client.close()
    else:
        res = _run_nelder_mead(unit, box.to_unit(p0), iters, progress)
    seconds = time.perf_counter() - start_time

    best = box.to_params(res.x)
    reference = SustainParams()
    held_out = ShjObjective(n, hold, table)
    reference_rmse = objective(reference)
    start_rmse = reference_rmse if p0 == reference else objective(p0)
    return ShjFit(
        params=best,
        rmse=float(res.fun),
        holdout_rmse=held_out(best),
        start=p0,
        start_rmse=start_rmse,
        reference=reference,
        reference_rmse=reference_rmse,
        reference_holdout_rmse=held_out(reference),
        curves=objective.curves(best),
        target=table,
        target_name="nosofsky1994" if target is None else "given",
        method=m,
        subjects=n,
        seed=sd,
        holdout_seed=hold,
        bounds=dict(zip(FITTED_PARAMETERS, zip(box.low, box.high, strict=True), strict=True)),
        maxiter=iters,
        popsize=pop if m == "differential-evolution" else None,
        workers=n_workers,
        dask=cluster is not None,
        evaluations=int(res.nfev),
        iterations=int(res.nit),
        converged=bool(res.success),
        message=str(res.message),
        seconds=seconds,
    )


def _counter(progress: Callable[[int, int], None] | None, total: int) -> Callable[..., None]:
    done = 0

    def step(*_args: Any, **_kwargs: Any) -> None:  # scipy's callback, in its oldest form
        nonlocal done
        done += 1
        if progress is not None:
            progress(min(done, total), total)

    return step


def _run_differential_evolution(
    unit: _UnitObjective,
    u0: FloatArray,
    maxiter: int,
    popsize: int,
    seed: int,
    mapper: _TaskMap,
    progress: Callable[[int, int], None] | None,
) -> Any:
    from scipy.optimize import differential_evolution

    # scipy 1.15 names the generator ``rng``; older releases take ``seed``
    names = inspect.signature(differential_evolution).parameters
    draws = {"rng": np.random.default_rng(seed)} if "rng" in names else {"seed": seed}
    return differential_evolution(
        unit,
        [(0.0, 1.0)] * len(FITTED_PARAMETERS),
        maxiter=maxiter,
        popsize=popsize,
        init="latinhypercube",
        x0=u0,
        polish=False,  # a gradient polish sees only the sampled objective's flat steps
        updating="deferred",  # a generation is one batch of independent evaluations
        workers=mapper,
        callback=_counter(progress, maxiter),
        **draws,
    )


def _run_nelder_mead(
    unit: _UnitObjective,
    u0: FloatArray,
    maxiter: int,
    progress: Callable[[int, int], None] | None,
) -> Any:
    from scipy.optimize import minimize

    # the first simplex: the start and one step of 0.1 (in the log box) along each axis,
    # towards the box's inside, so no vertex starts clipped onto a face
    k = u0.shape[0]
    steps = np.where(u0 + 0.1 <= 1.0, 0.1, -0.1)
    simplex = np.vstack([u0, u0 + np.diag(steps)])
    return minimize(
        unit,
        u0,
        method="Nelder-Mead",
        bounds=[(0.0, 1.0)] * k,  # scipy clips every vertex onto the box
        callback=_counter(progress, maxiter),
        options={"maxiter": maxiter, "initial_simplex": simplex, "xatol": 1e-4, "fatol": 1e-6},
    )
