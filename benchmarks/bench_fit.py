"""Fitting SUSTAIN to the SHJ curves: ``fit_shj``'s defaults, their figures and wall times.

Run from the repository root::

    .venv/bin/python benchmarks/bench_fit.py                   # the defaults (minutes)
    .venv/bin/python benchmarks/bench_fit.py --subjects 20 --maxiter 2   # a quick look

Each BLAS setting (OpenBLAS's default threads, then ``OPENBLAS_NUM_THREADS=1``) runs in a
child process: the baseline first (one objective evaluation at Love et al.'s parameters,
median of 5), then differential evolution on 1 and on 2 worker processes (same seed: the
same fit, only the wall time differs), then Nelder-Mead from Love et al.'s parameters.
Prints a markdown table: best parameters, in-sample and held-out RMSE beside Love et
al.'s, evaluations, wall time of the search, and CPU time of the whole call (search and scoring,
this process and its worker processes: on a shared machine wall time also counts other work).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from _machine import machine

HERE = Path(__file__).resolve()


def _child(args: argparse.Namespace) -> None:
    from ctxmem.fit import DEFAULT_SUBJECTS, ShjObjective, fit_shj
    from ctxmem.sustain import SustainParams

    subjects = args.subjects or DEFAULT_SUBJECTS
    objective = ShjObjective(subjects, args.seed)
    objective(SustainParams())  # draws the plan
    times = []
    for _ in range(5):
        start = time.perf_counter()
        objective(SustainParams())
        times.append(time.perf_counter() - start)
    rows: list[dict[str, Any]] = []
    runs: list[tuple[str, dict[str, Any]]] = [
        ("differential-evolution", {"workers": 1}),
        ("differential-evolution", {"workers": 2}),
        ("nelder-mead", {}),
    ]
    for method, extra in runs:
        kwargs: dict[str, Any] = {"method": method, "subjects": subjects, "seed": args.seed}
        if args.maxiter is not None:
            kwargs["maxiter"] = args.maxiter
        before = os.times()
        fit = fit_shj(**kwargs, **extra)
        after = os.times()
        row = fit.as_dict()
        # CPU of this process and of the worker processes it ended (the pool's)
        row["cpu_s"] = sum(after[i] - before[i] for i in range(4))
        rows.append(row)
    print(json.dumps({"evaluation_s": statistics.median(times), "fits": rows}))


def _run_child(args: argparse.Namespace, env_threads: str | None) -> dict[str, Any]:
    env = dict(os.environ)
    env.pop("OPENBLAS_NUM_THREADS", None)
    if env_threads is not None:
        env["OPENBLAS_NUM_THREADS"] = env_threads
    argv = [sys.executable, str(HERE), "--child", "--seed", str(args.seed)]
    if args.subjects is not None:
        argv += ["--subjects", str(args.subjects)]
    if args.maxiter is not None:
        argv += ["--maxiter", str(args.maxiter)]
    out = subprocess.run(argv, env=env, capture_output=True, text=True, check=True)
    result: dict[str, Any] = json.loads(out.stdout)
    return result


def _p(d: dict[str, float]) -> str:
    return f"{d['r']:.3g} / {d['beta']:.3g} / {d['d']:.3g} / {d['eta']:.3g}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--subjects", type=int, default=None, help="per type (default fit_shj's)")
    ap.add_argument("--maxiter", type=int, default=None, help="default fit_shj's per method")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        _child(args)
        return

    print(f"machine: {machine()}")
    commit = subprocess.run(
        ["git", "-C", str(HERE.parent), "rev-parse", "--short", "HEAD"],
        capture_output=True,
        text=True,
    ).stdout.strip()
    engine = [
        "src/ctxmem/bench.py",
        "src/ctxmem/sustain.py",
        "src/ctxmem/_sustain_equations.py",
        "src/ctxmem/_sustain_sparse.py",
        "src/ctxmem/fit.py",
    ]
    dirty = subprocess.run(
        ["git", "-C", str(HERE.parents[1]), "status", "--porcelain", "--", *engine],
        capture_output=True,
        text=True,
    ).stdout.split()[1::2]
    changed = f" (uncommitted changes in {', '.join(dirty)})" if dirty else ""
    print(f"commit: {commit or 'unknown'}{changed}")
    header = (
        "| BLAS threads | method | workers | r / beta / d / eta | RMSE in sample "
        "| RMSE held out | Love 2004 in sample | Love 2004 held out | evaluations | wall | CPU |"
    )
    print()
    print(header)
    print("|" + "---|" * 11)
    notes = []
    for label, threads in (("default", None), ("1", "1")):
        result = _run_child(args, threads)
        for f in result["fits"]:
            print(
                f"| {label} | {f['method']} | {f['workers']} | {_p(f['params'])} "
                f"| {f['rmse']:.4f} | {f['holdout_rmse']:.4f} | {f['reference_rmse']:.4f} "
                f"| {f['reference_holdout_rmse']:.4f} | {f['evaluations']} "
                f"| {f['seconds']:.1f} s | {f['cpu_s']:.1f} s |"
            )
        f0 = result["fits"][0]
        notes.append(
            f"BLAS threads {label}: one evaluation {result['evaluation_s']:.3f} s (median of 5); "
            f"{f0['subjects_per_type']} subjects per type, seed {f0['seed']}, "
            f"held out on seed {f0['holdout_seed']}"
        )
    print()
    for line in notes:
        print(line)


if __name__ == "__main__":
    main()
