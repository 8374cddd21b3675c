"""Learning time of the long-term memory as the household grows.

Run from the repository root::

    .venv/bin/python benchmarks/bench_scale.py                      # every size, 3 repeats
    .venv/bin/python benchmarks/bench_scale.py --sizes 200x50 --repeats 5

A household of C contexts × N objects draws each context's N objects from a
vocabulary of 2,000 (fewer for small homes: the vocabulary is what the views
hold), teaches each context with 5 views (each view misses an object with
probability 0.1) and times ``GroceryReminder.learn_contexts()`` (10 epochs).
"new" is the sparse engine continuous SUSTAIN learns with; "old" is the dense
trial with eq. 4 as the product with the unit-to-dimension matrix, as
``learn_contexts`` computed it before (run only up to ``--old-max`` contexts:
100 × 50 took 15 minutes). Each size runs twice, in child processes: with
OpenBLAS's default threads and with ``OPENBLAS_NUM_THREADS=1``. Prints medians
of CPU and wall seconds over ``--repeats``.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from typing import Any

import numpy as np
from _machine import machine

from ctxmem.encoding import Detection
from ctxmem.runtime import GroceryReminder
from ctxmem.sustain import (
    Sustain,
    cluster_activations,
    competition_outputs,
    dimension_distances,
)

VOCABULARY = 2000
VIEWS = 5


def household(n_ctx: int, n_obj: int, seed: int = 0) -> GroceryReminder:
    """A reminder taught ``n_ctx`` contexts of ``n_obj`` objects, ``VIEWS`` views each."""
    rng = np.random.default_rng(seed)
    r = GroceryReminder(storage=(), reasoner="product")  # what the figures measured
    names = [f"object{i}" for i in range(VOCABULARY)]
    for c in range(n_ctx):
        objs = rng.choice(VOCABULARY, size=n_obj, replace=False)
        for _ in range(VIEWS):
            shown = [Detection(names[o]) for o in objs if rng.random() > 0.1]
            r.teach(f"context{c}", shown, allow_empty=True)
    return r


def _old_forward(self: Sustain, xf: Any, known: Any, positions: Any) -> tuple[Any, Any, Any]:
    mu = dimension_distances(xf, positions, self.layout.membership)
    act = cluster_activations(mu, self.lambdas_, self.params.r, known)
    return mu, act, competition_outputs(act, self.params.beta)


def _old_engine() -> None:
    """Make every new Sustain learn as before: dense trial, eq. 4 as a matrix product."""
    init = Sustain.__init__

    def dense_init(self: Sustain, *args: Any, **kwargs: Any) -> None:
        init(self, *args, **kwargs)
        self._dense_reference = True

    Sustain.__init__ = dense_init  # type: ignore[method-assign]
    Sustain._forward = _old_forward  # type: ignore[method-assign]


def child(n_ctx: int, n_obj: int, engine: str, repeats: int) -> dict[str, Any]:
    """Time ``learn_contexts`` in this process (called in a child)."""
    if engine == "old":
        _old_engine()
    cpu, wall = [], []
    clusters = 0
    for k in range(repeats):
        r = household(n_ctx, n_obj, seed=k)
        c0, w0 = time.process_time(), time.perf_counter()
        r.learn_contexts()
        cpu.append(time.process_time() - c0)
        wall.append(time.perf_counter() - w0)
        clusters = r.ltcm.model_.n_clusters_
    return {
        "cpu": statistics.median(cpu),
        "wall": statistics.median(wall),
        "clusters": clusters,
        "vocabulary": len(household(n_ctx, n_obj).vocabulary),
    }


def run_child(n_ctx: int, n_obj: int, engine: str, repeats: int, one: bool) -> dict[str, Any]:
    env = dict(os.environ)
    env.pop("OPENBLAS_NUM_THREADS", None)
    if one:
        env["OPENBLAS_NUM_THREADS"] = "1"
    cmd = [sys.executable, __file__, "--child", f"{n_ctx}x{n_obj}", engine, str(repeats)]
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True)
    result: dict[str, Any] = json.loads(out.stdout.strip().splitlines()[-1])
    return result


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", nargs="+", default=["15x15", "30x50", "100x50", "200x50", "1000x50"])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--old-max", type=int, default=30, help="most contexts timed with old")
    ap.add_argument("--child", nargs=3, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        size, engine, repeats = args.child
        n_ctx, n_obj = (int(v) for v in size.split("x"))
        print(json.dumps(child(n_ctx, n_obj, engine, int(repeats))))
        return
    print(machine())
    print(f"learn_contexts(), 10 epochs, {VIEWS} views per context; medians of {args.repeats}")
    print(
        f"{'size':>8} {'vocab':>6} {'clusters':>8} {'engine':>6} "
        f"{'CPU 1 thr':>10} {'wall 1 thr':>10} {'CPU dflt':>10} {'wall dflt':>10}"
    )
    for size in args.sizes:
        n_ctx, n_obj = (int(v) for v in size.split("x"))
        engines = ["old", "new"] if n_ctx <= args.old_max else ["new"]
        repeats = args.repeats if n_ctx <= 200 else 1
        for engine in engines:
            one = run_child(n_ctx, n_obj, engine, repeats, one=True)
            dflt = run_child(n_ctx, n_obj, engine, repeats, one=False)
            print(
                f"{size:>8} {one['vocabulary']:>6} {one['clusters']:>8} {engine:>6} "
                f"{one['cpu']:>10.2f} {one['wall']:>10.2f} {dflt['cpu']:>10.2f} "
                f"{dflt['wall']:>10.2f}",
                flush=True,
            )


if __name__ == "__main__":
    main()
