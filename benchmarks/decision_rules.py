"""How the probabilistic reasoner's report rules compare on the paper's three experiments.

For each scenario and each rule (``BeliefParams.decision``: the threshold at 0.45 and at
0.5, the set of highest expected F1, the same pooled with the earlier reports, the set of
least expected cost with equal costs), the mean over seeds of recall, precision, F1 and
false alarms per week, then each rule's mean over all the scenarios run. Run from the
repository root::

    python benchmarks/decision_rules.py [--seeds 1000:1060] [--patrol active|random]
                                        [--households] [--workers 2]

``--households`` runs the six shipped households (``docs/households.md``) after the paper's
experiments. The default seeds are tuning seeds, disjoint from the seeds 0-99 the docs
report on.
"""

from __future__ import annotations

import argparse
import statistics
import time
from typing import Any

from _machine import machine
from threshold_sweep import FIGURES, mean_figures, row

from ctxmem.reasoning import REASONERS, BeliefParams, ProbabilisticReasoner
from ctxmem.sim.scenario import HOUSEHOLD_SCENARIOS

RULES: dict[str, dict[str, Any]] = {
    "threshold 0.45": {"threshold": 0.45},
    "threshold 0.5": {"threshold": 0.5},
    "expected F1": {"decision": "expected-f1"},
    "pooled F1": {"decision": "pooled-f1"},
    "cost 1:1": {"decision": "cost"},
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="1000:1060")
    ap.add_argument("--patrol", default="active")
    ap.add_argument("--households", action="store_true", help="also the six shipped households")
    ap.add_argument("--workers", type=int, default=None, help="worker processes (all cores)")
    args = ap.parse_args()
    lo, hi = (int(v) for v in args.seeds.split(":"))
    scenarios: list[int | str] = [1, 2, 3]
    if args.households:
        scenarios += list(HOUSEHOLD_SCENARIOS)
    print(f"seeds {lo}..{hi - 1}, patrol {args.patrol}; means over seeds; {machine()}")
    print("scenario        | rule           | recall | precision | F1    | false alarms/week")
    start = time.perf_counter()
    per_rule: dict[str, list[dict[str, float]]] = {rule: [] for rule in RULES}
    for scenario in scenarios:
        for rule, kw in RULES.items():
            name = f"probabilistic[{rule}]"
            REASONERS[name] = lambda kw=kw: ProbabilisticReasoner(BeliefParams(**kw))  # type: ignore[misc]
            fig = mean_figures(scenario, range(lo, hi), name, args.patrol, workers=args.workers)
            per_rule[rule].append(fig)
            print(row(scenario, f"{rule:<14}", fig), flush=True)
    print(f"\nmean over the {len(scenarios)} scenarios")
    for rule, figs in per_rule.items():
        mean = {k: statistics.fmean(f[k] for f in figs) for k in FIGURES}
        print(row("all", f"{rule:<14}", mean))
    print(f"\n{time.perf_counter() - start:.0f} s")


if __name__ == "__main__":
    main()
