"""``ctxmem bench shj`` and ``ctxmem fit shj``: SUSTAIN on the Shepard, Hovland & Jenkins
(1961) problems, and its parameters fitted to the human learning curves.

The work is :func:`ctxmem.bench.run_shj` and :func:`ctxmem.fit.fit_shj`; this module
reads their command lines and prints what they return.
"""

from __future__ import annotations

import argparse
import json
import math
from typing import Any

from ctxmem.bench import MAX_SUBJECTS, run_shj
from ctxmem.cli.options import BadValue, add_choice, add_command, add_command_group, add_int
from ctxmem.fit import (
    DEFAULT_BOUNDS,
    DEFAULT_MAXITER,
    DEFAULT_POPSIZE,
    DEFAULT_SUBJECTS,
    FIT_METHODS,
    FITTED_PARAMETERS,
    MAX_MAXITER,
    MAX_POPSIZE,
    MAX_WORKERS,
    fit_shj,
)
from ctxmem.sim.report import ProgressBar
from ctxmem.sustain import SustainParams

__all__ = ["register"]


def register(subparsers: Any) -> None:
    """Add ``ctxmem bench`` and ``ctxmem fit`` (each with its ``shj`` sub-command)."""
    _register_bench(subparsers)
    _register_fit(subparsers)


def _cmd_shj(args: argparse.Namespace) -> int:
    """SUSTAIN on the six Shepard, Hovland & Jenkins (1961) problems.

    Simulate SUSTAIN subjects on the six SHJ problems (Nosofsky et al. 1994 procedure) and compare
    their error curves with the human data.
    """
    report = run_shj(args.subjects, args.seed, engine=args.engine)
    if args.json:
        print(json.dumps(report.as_dict(), indent=2))
    else:
        print(report.format_text())
    return 0


def _register_bench(subparsers: Any) -> None:
    """Add ``ctxmem bench`` (with its ``shj`` sub-command) to the ``ctxmem`` parser."""
    sub = add_command_group(
        subparsers, "bench", "model benchmarks", "Benchmarks of ctxmem's models.", "a benchmark"
    )
    shj = add_command(sub, "shj", _cmd_shj)
    add_int(
        shj,
        "--subjects",
        1,
        MAX_SUBJECTS,
        default=1000,
        help=f"subjects per type, 1 to {MAX_SUBJECTS:,} (default 1000)",
    )
    add_int(shj, "--seed", 0, 2**63 - 1, default=0, help="random seed (0)")
    add_choice(
        shj,
        "--engine",
        ("batch", "loop"),
        default="batch",
        help="vectorised batch (default) or the per-trial Sustain loop",
    )
    shj.add_argument("--json", action="store_true", help="print the report as JSON")


def _start_option(text: str) -> SustainParams:
    rule = "four positive numbers r,beta,d,eta (eta at most 1), like 9,1.25,17,0.09"
    parts = text.split(",")
    try:
        values = [float(v) for v in parts]
    except ValueError:
        raise BadValue(rule, text) from None
    if len(values) != 4 or not all(math.isfinite(v) and v > 0 for v in values):
        raise BadValue(rule, text)
    if values[3] > 1:
        raise BadValue(rule, text)
    return SustainParams(*values)


def _bounds_option(text: str) -> dict[str, tuple[float, float]]:
    rule = (
        "NAME=LOW:HIGH items separated by commas, NAME one of r, beta, d, eta and "
        "0 < LOW < HIGH (eta's HIGH at most 1), like r=1:20,eta=0.01:0.3"
    )
    out: dict[str, tuple[float, float]] = {}
    for item in text.split(","):
        name, eq, span = item.strip().partition("=")
        low, colon, high = span.partition(":")
        if not eq or not colon or name not in FITTED_PARAMETERS or name in out:
            raise BadValue(rule, text)
        try:
            pair = (float(low), float(high))
        except ValueError:
            raise BadValue(rule, text) from None
        top = 1.0 if name == "eta" else math.inf
        if not all(math.isfinite(v) for v in pair) or not 0 < pair[0] < pair[1] <= top:
            raise BadValue(rule, text)
        out[name] = pair
    return out


def _address(text: str) -> str:
    if not text.strip():
        raise BadValue("a scheduler address like tcp://host:8786", text)
    return text.strip()


def _cmd_fit_shj(args: argparse.Namespace) -> int:
    """SUSTAIN's r, beta, d, eta to the Nosofsky et al. (1994) SHJ learning curves.

    Search SUSTAIN's r, beta, d and eta for the SHJ error curves closest (RMSE over 6 types x 16
    blocks) to Nosofsky et al.'s (1994) human data, every candidate on the same simulated subjects;
    then score the winner and Love et al.'s (2004) parameters on fresh subjects (seed + 1).
    """
    method = args.method
    fit = fit_shj(
        method=method,
        subjects=args.subjects,
        seed=args.seed,
        maxiter=args.maxiter,
        popsize=args.popsize,
        bounds=args.bounds,
        start=args.start,
        workers=args.workers,
        dask=args.dask,
        progress=ProgressBar(f"fit shj ({method})"),
    )
    if args.json:
        print(json.dumps(fit.as_dict(), indent=2))
    else:
        print(fit.format_text())
    return 0


def _register_fit(subparsers: Any) -> None:
    """Add ``ctxmem fit`` (with its ``shj`` sub-command) to the ``ctxmem`` parser."""
    sub = add_command_group(
        subparsers,
        "fit",
        "fit model parameters to human data",
        "Fit a model's parameters to human data.",
        "a benchmark to fit",
    )
    shj = add_command(sub, "shj", _cmd_fit_shj)
    add_int(
        shj,
        "--subjects",
        1,
        MAX_SUBJECTS,
        default=DEFAULT_SUBJECTS,
        help=f"simulated subjects per type, 1 to {MAX_SUBJECTS:,} (default {DEFAULT_SUBJECTS})",
    )
    add_int(shj, "--seed", 0, 2**63 - 2, default=0, help="random seed (0)")
    add_choice(
        shj,
        "--method",
        FIT_METHODS,
        default="differential-evolution",
        help="global differential evolution (default) or a Nelder-Mead simplex from --start",
    )
    de, nm = (DEFAULT_MAXITER[k] for k in FIT_METHODS)
    add_int(
        shj,
        "--maxiter",
        1,
        MAX_MAXITER,
        default=None,
        help=f"generations (differential evolution, default {de}) or iterations "
        f"(Nelder-Mead, default {nm}), 1 to {MAX_MAXITER:,}",
    )
    add_int(
        shj,
        "--popsize",
        2,
        MAX_POPSIZE,
        default=DEFAULT_POPSIZE,
        help=f"differential evolution's population per parameter, 2 to {MAX_POPSIZE} "
        f"(default {DEFAULT_POPSIZE}: {4 * DEFAULT_POPSIZE} candidates a generation)",
    )
    add_int(
        shj,
        "--workers",
        1,
        MAX_WORKERS,
        default=1,
        help=f"local processes for differential evolution, 1 to {MAX_WORKERS} (default 1)",
    )
    shj.add_argument(
        "--dask",
        type=_address,
        metavar="ADDRESS",
        help="evaluate differential evolution's generations on a Dask cluster",
    )
    shj.add_argument(
        "--start",
        type=_start_option,
        default=None,
        metavar="R,BETA,D,ETA",
        help="start point (default Love et al.'s 9.01245,1.252233,16.924073,0.092327)",
    )
    shj.add_argument(
        "--bounds",
        type=_bounds_option,
        default=None,
        metavar="NAME=LOW:HIGH,...",
        help="search bounds of some parameters, e.g. r=1:20,eta=0.01:0.3 (default "
        + ", ".join(f"{k}={lo:g}:{hi:g}" for k, (lo, hi) in DEFAULT_BOUNDS.items())
        + ")",
    )
    shj.add_argument("--json", action="store_true", help="print the fit as JSON")
