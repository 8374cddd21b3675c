"""Which losses each system misses: those of the week's last two days against the earlier ones.

For every scenario where items go missing, the paper's system (product rule, random patrol)
and ctxmem's defaults (probabilistic reasoner, active patrol) run on the same seeds, and each
item truly to buy in a weekly list is sorted by the day of that week's last removal of it:
late (the week's last two days) or earlier. Printed: how many of each were missed (left off
the list handed over). Run from the repository root::

    python benchmarks/late_losses.py [--seeds 1000:1040] [--workers 2]
"""

from __future__ import annotations

import argparse

from _machine import machine

from ctxmem.sim.runner import apply_overrides, run_seeds
from ctxmem.sim.scenario import resolve_scenario

SCENARIOS = (
    "paper-exp1",
    "paper-exp2",
    "large-home",
    "noisy-detector",
    "frequent-moves",
    "spare-runs-out",
    "two-places",
)
ARMS = (("product", "random"), ("probabilistic", "active"))


def missed(name: str, seeds: range, reasoner: str, patrol: str, workers: int) -> tuple[int, ...]:
    """(late missed, late, earlier missed, earlier) over the seeds' weekly lists."""
    scenario = resolve_scenario(name)
    last_removal = {}
    for e in scenario.events:
        if e.kind == "remove":
            last_removal[(e.week, e.item)] = e.day
    late_from = scenario.days_per_week - 1
    counts = [0, 0, 0, 0]
    runs = run_seeds(
        apply_overrides(scenario, reasoner=reasoner, patrol=patrol), seeds, workers=workers
    )
    for run in runs:
        for week in run.weeks:
            for item in week.truth_missing:
                k = 0 if last_removal.get((week.week, item), 0) >= late_from else 2
                counts[k + 1] += 1
                counts[k] += item in week.score.fn
    return tuple(counts)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="1000:1040")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    lo, hi = (int(v) for v in args.seeds.split(":"))
    print(f"seeds {lo}..{hi - 1}; {machine()}\n")
    print(
        "| scenario | late losses missed: paper | ctxmem | earlier losses missed: paper | ctxmem |"
    )
    print("|---|---|---|---|---|")
    for name in SCENARIOS:
        paper, ours = (missed(name, range(lo, hi), r, p, args.workers) for r, p in ARMS)
        print(
            f"| {name} | {paper[0]}/{paper[1]} | {ours[0]}/{ours[1]} "
            f"| {paper[2]}/{paper[3]} | {ours[2]}/{ours[3]} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
