"""Speed of the SHJ benchmark: vectorised batch engine against the per-trial Sustain loop.

Run from the repository root::

    .venv/bin/python benchmarks/bench_shj.py            # 1000 subjects per type
    .venv/bin/python benchmarks/bench_shj.py --subjects 200 --loop-subjects 20

Both engines run the same plan (block orders and response draws); the loop is
timed on the first ``--loop-subjects`` subjects of each type and scaled to the
full count (its cost is linear in subjects). Prints medians over ``--repeats``.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
from _machine import machine

from ctxmem.bench import make_shj_plan, simulate_shj_batch, simulate_shj_loop


def _median_seconds(fn: object, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()  # type: ignore[operator]
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--subjects", type=int, default=1000, help="subjects per type")
    ap.add_argument("--loop-subjects", type=int, default=50, help="per type, for the loop")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()

    plan = make_shj_plan(args.subjects, args.seed)
    n_total = plan.n_subjects
    rows = np.concatenate(
        [np.arange(t * args.subjects, t * args.subjects + args.loop_subjects) for t in range(6)]
    )
    small = plan.subset(rows)

    batch_s = _median_seconds(lambda: simulate_shj_batch(plan), args.repeats)
    loop_s = _median_seconds(lambda: simulate_shj_loop(small), max(1, args.repeats // 2))
    loop_full = loop_s * n_total / small.n_subjects
    # same responses on the subjects both engines ran
    same = np.array_equal(simulate_shj_batch(small).errors, simulate_shj_loop(small).errors)

    print(f"machine: {machine()}")
    print(f"plan: {args.subjects} subjects x 6 types = {n_total} subjects, seed {args.seed}")
    print(f"batch engine, {n_total} subjects: median {batch_s:.3f} s over {args.repeats} runs")
    print(
        f"per-trial Sustain loop, {small.n_subjects} subjects: median {loop_s:.3f} s "
        f"-> {loop_full:.1f} s for {n_total} (scaled)"
    )
    print(f"speed-up: {loop_full / batch_s:.0f}x; identical sampled errors: {same}")


if __name__ == "__main__":
    main()
