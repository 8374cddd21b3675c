"""How the probabilistic reasoner's report rules compare on the paper's three experiments.

For each experiment and each rule (``BeliefParams.decision``: the threshold at 0.45 and at
0.5, the set of highest expected F1, the set of least expected cost with equal costs), the
mean over seeds of recall, precision, F1 and false alarms per week. Run from the
repository root::

    python benchmarks/decision_rules.py [--seeds 1000:1060] [--patrol active|random]

The default seeds are tuning seeds, disjoint from the seeds 0-99 the docs report on.
"""

from __future__ import annotations

import argparse
from typing import Any

from threshold_sweep import mean_figures, row

from ctxmem.predict import REASONERS, BeliefParams, ProbabilisticReasoner

RULES: dict[str, dict[str, Any]] = {
    "threshold 0.45": {},
    "threshold 0.5": {"threshold": 0.5},
    "expected F1": {"decision": "expected-f1"},
    "cost 1:1": {"decision": "cost"},
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="1000:1060")
    ap.add_argument("--patrol", default="active")
    args = ap.parse_args()
    lo, hi = (int(v) for v in args.seeds.split(":"))
    print(f"seeds {lo}..{hi - 1}, patrol {args.patrol}; means over seeds")
    print("exp | rule           | recall | precision | F1    | false alarms/week")
    for exp in (1, 2, 3):
        for rule, kw in RULES.items():
            name = f"probabilistic[{rule}]"
            REASONERS[name] = lambda kw=kw: ProbabilisticReasoner(BeliefParams(**kw))  # type: ignore[misc]
            print(row(exp, f"{rule:<14}", mean_figures(exp, range(lo, hi), name, args.patrol)))


if __name__ == "__main__":
    main()
