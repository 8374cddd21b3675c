"""Cost of patrolling a large home with the probabilistic reasoner, and of the active patrol.

Run from the repository root (BLAS threads as the environment sets them, then one)::

    .venv/bin/python benchmarks/bench_scale_patrol.py
    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/bench_scale_patrol.py
    .venv/bin/python benchmarks/bench_scale_patrol.py --contexts 20 50 --repeats 3

For each home of C contexts x 50 objects, drawn from a 2,000-object vocabulary, it
prints medians over ``--repeats`` of:

* one patrol view (``GroceryReminder.observe`` with the probabilistic reasoner), the
  day's ``end_day`` and a report every 2 days included, over 6 days of 3 views;
* one choice of the active patrol (``ActivePatrol.next_context``, 3 visits left);

and finally one seed of a simulated 30-context x 50-object scenario (3 weeks of 6 days,
3 visits a day, active patrol), split into SUSTAIN's learning and the rest (teaching,
patrol views, reports, the active patrol's choices and the simulated world).

The homes are taught with ``--views`` views per context and learned with ``--epochs``
epochs (1 and 1 by default, so that a 200-context home learns in seconds whatever
SUSTAIN's speed): what is timed here starts after learning.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from _machine import machine

from ctxmem.encoding import Detection
from ctxmem.ltcm import LongTermMemory
from ctxmem.reasoning.patrol import ActivePatrol
from ctxmem.runtime import GroceryReminder
from ctxmem.sim import scenario as scenario_module
from ctxmem.sim.runner import run_scenario
from ctxmem.sim.scenario import Scenario, scenario_from_dict

VOCABULARY = 2000
PER_CONTEXT = 50


def home(contexts: int, views: int, epochs: int, seed: int = 0) -> tuple[GroceryReminder, Any]:
    """A learned home of ``contexts`` x 50 objects and what each context holds."""
    rng = np.random.default_rng(seed)
    holds = [rng.choice(VOCABULARY, PER_CONTEXT, replace=False) for _ in range(contexts)]
    r = GroceryReminder(reasoner="probabilistic", storage=(), epochs=epochs, seed=seed)
    for c, items in enumerate(holds):
        for _ in range(views):
            shown = [Detection(f"item{j}") for j in items if rng.random() < 0.9]
            r.teach(f"place{c}", shown, allow_empty=True)
    r.learn_contexts()
    return r, holds


def patrol_view_cost(r: GroceryReminder, holds: Any, first_day: int, seed: int) -> float:
    """Seconds per view over 6 days of 3 views (end_day and reports included)."""
    rng = np.random.default_rng(seed)
    contexts = r.patrolled_contexts
    n = 0
    t0 = time.perf_counter()
    for day in range(first_day, first_day + 6):
        for _ in range(3):
            c = int(rng.integers(len(contexts)))
            seen = [Detection(f"item{j}") for j in holds[c] if rng.random() < 0.8]
            r.observe(seen, contexts[c], day)
            n += 1
        r.end_day(day)
    return (time.perf_counter() - t0) / n


def median(fn: Callable[[int], float], repeats: int) -> float:
    return statistics.median(fn(k) for k in range(repeats))


def scenario(contexts: int = 30, seed: int = 0) -> Scenario:
    """A simulated home of ``contexts`` x 50 objects with a few removals a week."""
    rng = np.random.default_rng(seed)
    holds = {
        f"place{c}": [f"item{j}" for j in rng.choice(VOCABULARY, PER_CONTEXT, replace=False)]
        for c in range(contexts)
    }
    events = []
    for week in (1, 2, 3):
        for day in (2, 4):
            place = f"place{int(rng.integers(contexts))}"
            events.append({"week": week, "day": day, "remove": holds[place][week + day]})
    # Scenario files refuse homes estimated to take over ~100 s with today's SUSTAIN;
    # this one is what is being timed, so lift that guard while it is built.
    limit = scenario_module.MAX_WORK_PER_RUN
    scenario_module.MAX_WORK_PER_RUN = 10**9
    try:
        return _scenario(holds, events)
    finally:
        scenario_module.MAX_WORK_PER_RUN = limit


def _scenario(holds: dict[str, list[str]], events: list[dict[str, Any]]) -> Scenario:
    return scenario_from_dict(
        {
            "name": f"home-{len(holds)}x{PER_CONTEXT}",
            "contexts": holds,
            "storage": {},
            "weeks": 3,
            "days_per_week": 6,
            "visits_per_day": 3,
            "stcm_days": 2,
            "views_per_context": 5,
            "reasoner": "probabilistic",
            "patrol": "active",
            "events": events,
        }
    )


def simulate_split(s: Scenario, seed: int) -> tuple[float, float]:
    """(total, of which SUSTAIN learning) seconds of one simulated seed."""
    spent = [0.0]
    learn = LongTermMemory.learn

    def timed(self: LongTermMemory) -> Any:
        t = time.perf_counter()
        try:
            return learn(self)
        finally:
            spent[0] += time.perf_counter() - t

    LongTermMemory.learn = timed  # type: ignore[method-assign]
    try:
        t0 = time.perf_counter()
        run_scenario(s, seed)
        return time.perf_counter() - t0, spent[0]
    finally:
        LongTermMemory.learn = learn  # type: ignore[method-assign]


def measure(contexts: int, views: int, epochs: int, repeats: int) -> tuple[float, float, float]:
    """(learning, one patrol view, one active choice) seconds for a home of ``contexts``."""
    t0 = time.perf_counter()
    r, holds = home(contexts, views, epochs)
    learn = time.perf_counter() - t0
    per_view = median(lambda k: patrol_view_cost(r, holds, 1 + 6 * k, k), repeats)
    policy = ActivePatrol(explore=0.0, max_gap_days=10**6)
    day = 1 + 6 * repeats
    rng = np.random.default_rng(0)

    def choice(k: int) -> float:
        t = time.perf_counter()
        policy.next_context(r, day, 3, rng)
        return time.perf_counter() - t

    return learn, per_view, median(choice, repeats)


def main() -> None:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--contexts", type=int, nargs="+", default=[20, 50, 200])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--views", type=int, default=1)
    ap.add_argument("--epochs", type=int, default=1)
    ap.add_argument("--scenario-seeds", type=int, default=1)
    args = ap.parse_args()
    print(f"{machine()}; medians of {args.repeats} repeats")
    print(f"{'contexts':>8} {'learn (s)':>10} {'per view (ms)':>14} {'active choice (ms)':>19}")
    for contexts in args.contexts:
        learn, per_view, active = measure(contexts, args.views, args.epochs, args.repeats)
        print(f"{contexts:>8} {learn:>10.2f} {per_view * 1e3:>14.2f} {active * 1e3:>19.2f}")
    s = scenario(30)
    runs = [simulate_split(s, seed) for seed in range(args.scenario_seeds)]
    total = statistics.median(t for t, _ in runs)
    learning = statistics.median(lr for _, lr in runs)
    print(
        f"\n{s.name} scenario, one seed (median of {args.scenario_seeds}): {total:.2f} s, "
        f"of which SUSTAIN learning {learning:.2f} s, the rest {total - learning:.2f} s"
    )


if __name__ == "__main__":
    main()
