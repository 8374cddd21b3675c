"""Speed of the simulator: one seeded run of each experiment, where the time goes, 100 seeds.

Run from the repository root::

    .venv/bin/python benchmarks/bench_simulate.py               # defaults: 30 repeats, 100 seeds
    .venv/bin/python benchmarks/bench_simulate.py --repeats 10 --seeds 50

Prints medians over ``--repeats``. The baseline, timed in the same run, is the
simulator alone (world, events and perception noise for every view, no robot
runtime): the rest of a run's time is the lead's core (teaching, SUSTAIN
learning, observing, the product rule). Phases of a run are timed separately
so the bottleneck is visible. Finally ``run_seeds`` over ``--seeds`` seeds of
Exp. 1, serial and on all cores.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from collections.abc import Callable

import numpy as np
from _machine import machine

from ctxmem.runtime import GroceryReminder
from ctxmem.sim import builtin_scenario, run_scenario, run_seeds
from ctxmem.sim.noise import NoiseModel
from ctxmem.sim.scenario import Scenario
from ctxmem.sim.world import World


def _median(fn: Callable[[int], object], repeats: int) -> float:
    times = []
    for k in range(repeats):
        start = time.perf_counter()
        fn(k)
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def world_and_noise_only(s: Scenario, seed: int) -> None:
    """The baseline: every view the robot would take, without the robot."""
    rng = np.random.default_rng(seed)
    noise = NoiseModel(s.perception, s.labels, rng)
    world = World(s)
    for c in s.all_contexts:
        for _ in range(s.views_per_context):
            noise.view(world.objects(c))
    for week in range(1, s.weeks + 1):
        world.start_week()
        for day in range(1, s.days_per_week + 1):
            world.start_day(week, day)
            for _ in range(s.visits_per_day):
                noise.view(world.objects(s.patrolled[int(rng.integers(len(s.patrolled)))]))
            world.truth()


def phases(s: Scenario, seed: int) -> dict[str, float]:
    """Time teaching, learning, patrol+reports of one run by hand (same calls as the robot)."""
    rng = np.random.default_rng(seed)
    noise = NoiseModel(s.perception, s.labels, rng)
    world = World(s)
    t0 = time.perf_counter()
    r = GroceryReminder(
        stcm_days=s.stcm_days, reasoner=s.reasoner, storage=s.storage_contexts, seed=seed
    )
    for c in s.all_contexts:
        for _ in range(s.views_per_context):
            r.teach(c, noise.view(world.objects(c)), allow_empty=True)  # as the simulator
    t1 = time.perf_counter()
    r.learn_contexts()
    t2 = time.perf_counter()

    def look(c: str) -> list[object]:
        return noise.view(world.objects(c))  # type: ignore[return-value]

    day0 = 0
    for week in range(1, s.weeks + 1):
        world.start_week()
        for day in range(1, s.days_per_week + 1):
            world.start_day(week, day)
            for _ in range(s.visits_per_day):
                c = s.patrolled[int(rng.integers(len(s.patrolled)))]
                r.observe(noise.view(world.objects(c)), c, day0 + day)
            r.end_day(day0 + day, look=look if s.storage else None)  # type: ignore[arg-type]
        r.reset()
        day0 += s.days_per_week
    t3 = time.perf_counter()
    return {"teach": t1 - t0, "learn (SUSTAIN)": t2 - t1, "patrol + reports": t3 - t2}


def main() -> None:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--repeats", type=int, default=30)
    ap.add_argument("--seeds", type=int, default=100)
    args = ap.parse_args()
    print(f"CPU: {machine()}")
    print(f"medians over {args.repeats} repeats (a different seed each repeat)\n")
    print(
        f"{'experiment':<12} {'weeks':>5} {'baseline: world+noise':>22} {'full run':>10} "
        f"{'per week':>10} {'x baseline':>10}"
    )
    for n in (1, 2, 3):
        s = builtin_scenario(n)
        base = _median(lambda k, s=s: world_and_noise_only(s, k), args.repeats)
        full = _median(lambda k, s=s: run_scenario(s, k), args.repeats)
        print(
            f"{s.name:<12} {s.weeks:>5} {base * 1e3:>19.2f} ms {full * 1e3:>7.2f} ms "
            f"{full / s.weeks * 1e3:>7.2f} ms {full / base:>10.1f}"
        )
    s = builtin_scenario(1)
    ph: dict[str, list[float]] = {}
    for k in range(args.repeats):
        for name, t in phases(s, k).items():
            ph.setdefault(name, []).append(t)
    total = sum(statistics.median(v) for v in ph.values())
    print("\nwhere a run of paper-exp1 spends its time (medians):")
    for name, v in ph.items():
        m = statistics.median(v)
        print(f"  {name:<18} {m * 1e3:7.2f} ms  {100 * m / total:5.1f}%")
    seeds = range(args.seeds)
    for workers in (1, os.cpu_count() or 1):
        t = _median(lambda k, w=workers: run_seeds(1, seeds, workers=w), 3)
        print(
            f"\nrun_seeds(paper-exp1, {args.seeds} seeds, workers={workers}): {t:.2f} s "
            f"(median of 3)",
            end="",
        )
    print()


if __name__ == "__main__":
    main()
