"""Cost of the reasoners and of the active patrol, against the paper's system in the same run.

    python benchmarks/bench_reasoner.py [--repeats 5]

Prints medians over repeats of:
* one ``ProbabilisticReasoner.observe`` (Bayes' rule for all items of Exp. 1's household),
  one ``visit_values`` call (what the active patrol asks before each visit), and one
  ``ProductReasoner.report`` over a two-day window of six views;
* a whole simulated Exp. 1 run (3 weeks, teaching included) for each reasoner x patrol.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable

import numpy as np
from _machine import machine

from ctxmem.reasoning import ProbabilisticReasoner, ProductReasoner
from ctxmem.runtime import GroceryReminder
from ctxmem.sim.runner import run_experiment, run_scenario
from ctxmem.sim.scenario import resolve_scenario
from ctxmem.stcm import Observation, ShortTermMemory


def median_seconds(fn: Callable[[], object], number: int, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        times.append((time.perf_counter() - t0) / number)
    return statistics.median(times)


def runs(reasoner: str, patrol: str) -> Callable[[], object]:
    """One whole Exp. 1 run per call, a new seed each time."""
    seeds = iter(range(10**6))
    return lambda: run_experiment(1, next(seeds), reasoner=reasoner, patrol=patrol)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    print(f"{machine()}; medians of {args.repeats} repeats")

    reminder = GroceryReminder(reasoner="probabilistic")
    run_scenario(resolve_scenario(1), 0, reminder=reminder)  # a learned household
    ltcm = reminder.ltcm
    d = len(reminder.vocabulary)
    rng = np.random.default_rng(0)
    prob = ProbabilisticReasoner()
    prob.bind(ltcm)
    views = [
        Observation((rng.random(d) < 0.4).astype(float), c, 1) for c in ltcm.patrolled_contexts * 2
    ]
    it = iter(range(10**9))

    def observe() -> None:
        prob.observe(views[next(it) % len(views)])

    product = ProductReasoner()
    product.bind(ltcm)
    stcm = ShortTermMemory(2)
    stcm.extend(views)
    rows = [
        ("ProbabilisticReasoner.observe", median_seconds(observe, 2000, args.repeats)),
        (
            "ProbabilisticReasoner.visit_values (3 visits)",
            median_seconds(
                lambda: prob.visit_values(1, decision=True, visits=3), 500, args.repeats
            ),
        ),
        (
            "ProductReasoner.report (6 views)",
            median_seconds(lambda: product.report(stcm, 2), 2000, args.repeats),
        ),
    ]
    for reasoner, patrol in (
        ("product", "random"),
        ("probabilistic", "random"),
        ("probabilistic", "active"),
    ):
        rows.append(
            (
                f"Exp. 1 run, {reasoner} + {patrol}",
                median_seconds(runs(reasoner, patrol), 20, args.repeats),
            )
        )
    for name, s in rows:
        print(f"{name:<48} {s * 1e3:9.3f} ms")


if __name__ == "__main__":
    main()
